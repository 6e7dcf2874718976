"""The project dialect: generated from its XML by pymavlink's mavgen, checked in current, PROTOCOL_VERSION as upstream."""
from __future__ import annotations

from link.dialects import generate
from link.mavlink import mavlink as M, mavutil, new_codec, parse_datagram


def test_checked_in_dialect_is_what_mavgen_makes_of_the_xml():
    assert generate.OUT.read_text() == generate.generate(), "stale: run python -m link.dialects.generate"


def test_protocol_version_is_the_upstream_message():
    """Id 300 with upstream's fields, so the CRC_EXTRA (217) matches QGroundControl's."""
    cls = M.MAVLink_protocol_version_message
    assert (cls.id, cls.crc_extra) == (300, 217)
    assert cls.fieldnames == ["version", "min_version", "max_version", "spec_version_hash", "library_version_hash"]
    a, b = new_codec(1, 1), new_codec(255, 190)
    msgs, bad = parse_datagram(b, cls(200, 100, 200, [0] * 8, [0] * 8).pack(a))
    assert bad == 0 and [(m.version, m.min_version, m.max_version) for m in msgs] == [(200, 100, 200)]


def test_everything_in_development_is_still_there_and_mavutil_uses_it():
    from pymavlink.dialects.v20 import development
    assert set(development.mavlink_map) <= set(M.mavlink_map)
    for mid, cls in development.mavlink_map.items():
        assert M.mavlink_map[mid].crc_extra == cls.crc_extra
    assert mavutil.mavlink is M
