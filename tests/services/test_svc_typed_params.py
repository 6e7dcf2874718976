"""Typed parameters: INT32 bytewise on the wire, PARAM_SET in either encoding, the types persisted."""
from __future__ import annotations

import json
import math
import struct

import pytest

from link.mavlink import mavlink as M
from autopilot.services.params import (ParamStore, decode_set_value, encode_wire_value, is_c_cast)


def bytewise(i: int) -> float:
    return struct.unpack("<f", struct.pack("<i", i))[0]


def test_encodings_cannot_be_confused_for_small_integers():
    for i in range(0, 1000):
        assert not is_c_cast(bytewise(i))                     # every small int32 is a subnormal (or 0) as a float
        assert decode_set_value(bytewise(i), M.MAV_PARAM_TYPE_INT32, True) == i
        assert decode_set_value(float(i), M.MAV_PARAM_TYPE_REAL32, True) == i      # MAVProxy: C-cast, REAL32
        assert decode_set_value(float(i), M.MAV_PARAM_TYPE_INT32, True) == i       # C-cast with an INT32 type
    assert decode_set_value(bytewise(-3), M.MAV_PARAM_TYPE_INT32, True) == -3          # a NaN pattern
    assert decode_set_value(bytewise(5), M.MAV_PARAM_TYPE_REAL32, True) == 5           # MAVProxy echoing 7e-45
    assert decode_set_value(2.5, M.MAV_PARAM_TYPE_REAL32, False) == 2.5                # floats untouched
    assert encode_wire_value(5, True) == (bytewise(5), M.MAV_PARAM_TYPE_INT32)
    assert encode_wire_value(0.25, False) == (0.25, M.MAV_PARAM_TYPE_REAL32)


@pytest.mark.parametrize("value,ptype", [(3.0, M.MAV_PARAM_TYPE_REAL32), (bytewise(3), M.MAV_PARAM_TYPE_INT32),
                                         (bytewise(3), M.MAV_PARAM_TYPE_REAL32), (3.0, M.MAV_PARAM_TYPE_INT32)])
def test_set_integer_either_way_echoes_int32_bytewise(net, gs, gcs, value, ptype):
    gcs.send(M.MAVLink_param_set_message(1, 1, b"EST_TYPE", value, ptype))
    echo = gcs.take("PARAM_VALUE")
    assert gs.params["EST_TYPE"] == 3
    assert len(echo) == 1 and echo[0].param_type == M.MAV_PARAM_TYPE_INT32 and echo[0].param_value == bytewise(3)
    assert not gcs.take("STATUSTEXT")


def test_out_of_range_bytewise_integer_is_refused(net, gs, gcs):
    gcs.send(M.MAVLink_param_set_message(1, 1, b"EST_TYPE", bytewise(9), M.MAV_PARAM_TYPE_INT32))
    echo = gcs.take("PARAM_VALUE")
    assert gs.params["EST_TYPE"] == 0 and echo[0].param_value == bytewise(0)
    assert "EST_TYPE" in gcs.take("STATUSTEXT")[0].text


def test_persisted_file_keeps_the_types(tmp_path, defs):
    s = ParamStore(defs, tmp_path / "params.json")
    assert s.set("EST_TYPE", 2)[0].value == "ok" and s.set("HDG_KP", 3.0)[0].value == "ok"
    raw = (tmp_path / "params.json").read_text()
    data = json.loads(raw)
    assert data["version"] == 2 and data["types"]["EST_TYPE"] == "INT32" and data["types"]["HDG_KP"] == "REAL32"
    assert '"EST_TYPE": 2,' in raw and isinstance(data["params"]["EST_TYPE"], int)
    assert isinstance(data["params"]["HDG_KP"], float)
    back = ParamStore.in_work_dir(tmp_path, defs)
    assert back.typed_value("EST_TYPE") == 2 and type(back.typed_value("EST_TYPE")) is int
    assert back["HDG_KP"] == 3.0 and not back.load_warnings
    assert "EST_TYPE         2\n" in back.to_parm()


def test_version1_file_still_loads(tmp_path, defs):
    (tmp_path / "params.json").write_text(json.dumps({"format": "minirotor-params", "version": 1,
                                                      "params": {"EST_TYPE": 3.0, "HDG_KP": 2.0}}))
    s = ParamStore.in_work_dir(tmp_path, defs)
    assert s.typed_value("EST_TYPE") == 3 and s["HDG_KP"] == 2.0 and not s.load_warnings


def test_qgc_rules_list_read_and_set_echo(net, gs, gcs):
    """interfaces.md 4, QGroundControl: the echo carries the same name, type and value; reads carry the type."""
    gcs.send(M.MAVLink_param_request_read_message(1, 1, b"EST_TYPE", -1))
    v = gcs.take("PARAM_VALUE")[0]
    assert v.param_type == M.MAV_PARAM_TYPE_INT32 and v.param_value == bytewise(0) and v.param_index == 0
    gcs.send(M.MAVLink_param_set_message(1, 1, b"EST_TYPE", bytewise(1), M.MAV_PARAM_TYPE_INT32))
    e = gcs.take("PARAM_VALUE")[0]
    assert (e.param_id, e.param_type, e.param_value) == ("EST_TYPE", M.MAV_PARAM_TYPE_INT32, bytewise(1))
    assert not math.isnan(e.param_value)
