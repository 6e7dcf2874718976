"""Start a real ``minirotor gui`` process for a test or a benchmark, and end it by PID.

::

    with sitl(speedup=1, extra_args=["--gcs", f"udpout:127.0.0.1:{port}"]) as v, \\
            gui_process(f"udpin:127.0.0.1:{port}") as url:
        ...   # open url in a browser
"""
from __future__ import annotations

import re
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from ..testing import end_processes

ROOT = Path(__file__).resolve().parents[2]
# Chromium for the browser tests and benchmarks/gui.py: headless as root, no GPU; and none of its background
# connections, which this machine's closed network refuses (Playwright passes the first four itself too;
# --disable-quic halves the failed look-ups of accounts.google.com that a start still makes)
CHROMIUM_ARGS = ("--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic")


def start_gui(connect_url: str, *extra: str, timeout_s: float = 20.0) -> tuple[subprocess.Popen, str]:
    """``python -m link.cli gui --connect URL --http 127.0.0.1:0``; returns (process, page URL) once it listens."""
    cmd = [sys.executable, "-u", "-m", "link.cli", "gui", "--connect", connect_url, "--http", "127.0.0.1:0", *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            text=True, cwd=str(ROOT))
    deadline = time.monotonic() + timeout_s
    lines = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()              # the first line comes within a second or two, or EOF
        if not line:
            break
        lines.append(line)
        m = re.search(r"listening on (http://\S+)", line)
        if m:
            return proc, m.group(1)
    end_processes([proc])
    raise RuntimeError("minirotor gui did not start:\n" + "".join(lines))


@contextmanager
def gui_process(connect_url: str, *extra: str) -> Iterator[str]:
    """A running GUI for the ``with`` block; yields its page URL; always ended by PID."""
    proc, url = start_gui(connect_url, *extra)
    try:
        yield url
    finally:
        end_processes([proc])
        if proc.stdout is not None:
            proc.stdout.close()
