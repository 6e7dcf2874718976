"""The SITL's defaults that the supervisor needs before it starts anything (no numpy, no pymavlink).

``link.geo`` and ``link.hil`` re-export them; ``link.sitl`` imports them from here, so a SITL start
does not pay 0.3 s of imports before either process runs.  :func:`udp_port` checks a port option.
"""
import argparse

# The report's flight-test field: Dublin Park, Madison, AL; nose at -142 deg (Sec. VI.F).
DEFAULT_HOME = (34.7107, -86.7505, 210.0, -142.0)   # lat deg, lon deg, alt m AMSL, heading deg

DEFAULT_RATE_HZ = 120            # HIL_SENSOR rate; the 12 Hz and 4 Hz loops divide it


def udp_port(text: str) -> int:
    """argparse type of a port option: 1-65535.  Port 0 would bind an ephemeral port that the other
    process is never told, and the SITL would wait for ever."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port {port} is outside 1-65535")
    return port
