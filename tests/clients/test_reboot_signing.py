"""PREFLIGHT_REBOOT_SHUTDOWN under ``minirotor sitl`` (a new autopilot process, parameters re-read, the
links still answering) and the SETUP_SIGNING key kept across that restart, with pymavlink clients."""
from __future__ import annotations

import json
import time

import pytest

from gcs_tools.errors import ParamError
from gcs_tools.testing import sitl
from link.mavlink import mavlink as M, mavutil

from .clientutil import free_tcp_port

KEY = bytes(range(1, 33))


def _tcp(port: int, key: bytes | None = None):
    c = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=254, source_component=190,
                                   autoreconnect=True)
    if key is not None:
        c.setup_signing(key, sign_outgoing=True)
    return c


def _recv(c, kind, timeout_s, pred=lambda m: True, send=None):
    deadline = time.monotonic() + timeout_s
    next_send = 0.0
    while time.monotonic() < deadline:
        if send is not None and time.monotonic() >= next_send:
            send()
            next_send = time.monotonic() + 0.5
        m = c.recv_match(type=kind, blocking=True, timeout=0.1)
        if m is not None and m.get_srcSystem() == 1 and pred(m):
            return m
    return None


def _param(c, name, timeout_s=10.0):
    m = _recv(c, "PARAM_VALUE", timeout_s, lambda m: m.param_id == name,
              send=lambda: c.mav.param_request_read_send(1, 1, name.encode(), -1))
    return None if m is None else m.param_value


def _log(v) -> str:
    return "".join(p.read_text(errors="replace") for p in v.processes.log_paths)


def test_reboot_rereads_parameters_and_keeps_the_signing_key():
    tcp = free_tcp_port()
    with sitl(speedup=0, seed=2, extra_args=["--tcp", str(tcp)]) as v:
        wd = v.processes.workdir
        assert v.param_get("RTL_LAND_DELAY") == 5.0
        c = _tcp(tcp)
        try:
            assert _recv(c, "HEARTBEAT", 10) is not None
            # SETUP_SIGNING on the TCP link: kept in the work directory
            c.mav.setup_signing_send(1, 1, list(KEY), 0)
            assert _recv(c, "STATUSTEXT", 10, lambda m: "signing enabled" in m.text) is not None
            assert json.loads((wd / "signing.json").read_text())["key"] == KEY.hex()
            c.setup_signing(KEY, sign_outgoing=True)
            # a value set before the reboot: the new process can only know it from the parameter file
            c.mav.param_set_send(1, 1, b"RTL_LAND_DELAY", 7.5, M.MAV_PARAM_TYPE_REAL32)
            assert _recv(c, "PARAM_VALUE", 10, lambda m: m.param_id == "RTL_LAND_DELAY" and m.param_value == 7.5)
            assert _log(v).count("autopilot: system id") == 1
            c.mav.command_long_send(1, 1, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0, 1, 0, 0, 0, 0, 0, 0)
            ack = _recv(c, "COMMAND_ACK", 10, lambda m: m.command == M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN)
            assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
            deadline = time.monotonic() + 30
            while "autopilot rebooting" not in _log(v):
                assert time.monotonic() < deadline, _log(v)[-2000:]
                time.sleep(0.1)
            # the new process: signed clients are served, the value on disk was read, the key still holds
            assert _param(c, "RTL_LAND_DELAY", 20) == 7.5
            deadline = time.monotonic() + 10          # the supervisor relays the new process's banner line
            while _log(v).count("autopilot: system id") < 2 and time.monotonic() < deadline:
                v.wait_for_update(0.1)
            assert _log(v).count("autopilot: system id") == 2
            assert v.processes.alive()
            with pytest.raises(ParamError):
                v.param_get("RTL_LAND_DELAY", timeout_s=0.5, retries=2)      # unsigned: dropped
            c.mav.setup_signing_send(1, 1, [0] * 32, 0)                        # signing remove
            c.disable_signing()
            assert _recv(c, "STATUSTEXT", 10, lambda m: "signing disabled" in m.text) is not None
            assert not (wd / "signing.json").exists()
            assert v.param_get("RTL_LAND_DELAY") == 7.5
        finally:
            try:
                c.close()
            except AttributeError:          # pymavlink: a reconnecting mavtcp may have no socket
                pass
