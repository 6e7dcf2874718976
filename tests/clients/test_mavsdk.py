"""MAVSDK-Python (4.x, the native cmavsdk binding) against the real plant + autopilot.

The autopilot gets an extra ``--gcs udpout`` link to a port MAVSDK listens on
(``udpin://``), the way a MAVSDK app listens on 14540.  A pymavlink
:class:`gcs_tools.vehicle.Vehicle` on the default test link checks the vehicle
side.  Every await is bounded (``asyncio.wait_for``).
"""
from __future__ import annotations

import asyncio
import math

import pytest

mavsdk_asyncio = pytest.importorskip("mavsdk.asyncio", reason="MAVSDK-Python (mavsdk >= 4) is not installed")

from gcs_tools.testing import free_udp_port, sitl  # noqa: E402

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.action import ActionError  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem  # noqa: E402
from mavsdk.plugins.param import ParamError  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode  # noqa: E402


async def first(gen, timeout_s: float = 10.0, pred=lambda x: True):
    """The first item of an async generator that satisfies ``pred``, within ``timeout_s`` wall."""
    async def go():
        async for x in gen:
            if pred(x):
                return x
    try:
        return await asyncio.wait_for(go(), timeout_s)
    finally:
        await gen.aclose()


def raw_items(home_lat: float, home_lon: float, n: int) -> list:
    d = 4e-5
    return [MissionItem(seq=i, frame=6, command=16, current=int(i == 0), autocontinue=1,
                        param1=0.0, param2=1.0, param3=0.0, param4=float("nan"),
                        x=int(round((home_lat + d * (i % 3)) * 1e7)), y=int(round((home_lon + d * (i // 3)) * 1e7)),
                        z=3.0 + 0.5 * i, mission_type=0) for i in range(n)]


async def session(port: int, v) -> dict:
    seen = {}
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://127.0.0.1:{port}")
        s = await m.first_autopilot(timeout_s=10.0)
        assert s is not None, "MAVSDK saw no autopilot"
        tel, par, act, mis = TelemetryAsync(s), ParamAsync(s), ActionAsync(s), MissionRawAsync(s)

        # telemetry: streamed unasked (MAVSDK requests neither ATTITUDE nor GLOBAL_POSITION_INT)
        att = await first(tel.subscribe_attitude_euler())
        assert -180 <= att.yaw_deg <= 180 and abs(att.roll_deg) < 20
        pos = await first(tel.subscribe_position(), pred=lambda p: not math.isnan(p.latitude_deg))
        assert abs(pos.latitude_deg - 34.71) < 0.05 and abs(pos.relative_altitude_m) < 2.0
        assert await first(tel.subscribe_armed()) is False
        seen["mode0"] = await first(tel.subscribe_flight_mode())

        # parameters: integer ones are INT32 (bytewise), the rest REAL32
        seen["est_type_int"] = await asyncio.wait_for(par.get_param_int("EST_TYPE"), 10)
        try:
            seen["est_type_float"] = await asyncio.wait_for(par.get_param_float("EST_TYPE"), 10)
        except ParamError as e:                     # MAVSDK compares wire types
            seen["est_type_float"] = e.result
        await asyncio.wait_for(par.set_param_int("FS_GCS_ACT", 2), 10)          # counts only on an identical echo
        assert await asyncio.wait_for(par.get_param_int("FS_GCS_ACT"), 10) == 2
        assert v.param_get("FS_GCS_ACT") == 2.0                                 # the vehicle holds 2
        await asyncio.wait_for(par.set_param_int("FS_GCS_ACT", 1), 10)
        await asyncio.wait_for(par.set_param_float("FS_GCS_HOVER", 2.5), 10)
        assert await asyncio.wait_for(par.get_param_float("FS_GCS_HOVER"), 10) == 2.5
        allp = await asyncio.wait_for(par.get_all_params(), 20)
        seen["n_params"] = len(allp.float_params) + len(allp.int_params)
        seen["int_params"] = {p.name: p.value for p in allp.int_params}

        # mission upload and download (MISSION_INT)
        home = v.home_or_request(5.0)
        items = raw_items(home.lat_deg, home.lon_deg, 6)
        await asyncio.wait_for(mis.upload_mission(items), 20)
        back = await asyncio.wait_for(mis.download_mission(), 20)
        rel = {3: 3, 6: 3}       # GLOBAL_RELATIVE_ALT_INT comes back as GLOBAL_RELATIVE_ALT (stored frame, PX4 too)
        assert [(b.seq, b.command, rel.get(b.frame), b.x, b.y) for b in back] == \
            [(i.seq, i.command, 3, i.x, i.y) for i in items]
        assert all(math.isclose(b.z, i.z, abs_tol=1e-4) for b, i in zip(back, items))

        # action: arm; MAVSDK's action.takeoff() is refused (see below); a mission start takes off first
        v.wait_armable(timeout_sim_s=60, timeout_wall_s=30)
        health = await first(tel.subscribe_health(), 10, pred=lambda h: h.is_armable and h.is_home_position_ok)
        assert health.is_global_position_ok and health.is_local_position_ok
        home_m = await first(tel.subscribe_home(), 10)
        assert abs(home_m.latitude_deg - home.lat_deg) < 1e-6
        await asyncio.wait_for(act.arm(), 10)
        assert await first(tel.subscribe_armed(), pred=bool)
        # action.takeoff(): MAVSDK's takeoff altitude, above home (items 1 and 2 of issue 14, no special case)
        await asyncio.wait_for(act.set_takeoff_altitude(6.0), 10)
        try:
            await asyncio.wait_for(act.takeoff(), 10)
            seen["takeoff"] = "accepted"
        except ActionError as e:
            seen["takeoff"] = e.result
        await first(tel.subscribe_position(), 60, pred=lambda p: p.relative_altitude_m > 5.5)
        seen["in_air"] = await first(tel.subscribe_in_air(), 20, pred=bool)
        seen["hold_mode"] = await first(tel.subscribe_flight_mode(), 30, pred=lambda fm: fm == FlightMode.HOLD)
        v.wait_until(lambda v: v.sim_time_s is not None, 5)
        t0 = v.sim_time_s
        alts = []
        v.wait_until(lambda v: alts.append(v.altitude_rel_m) or v.sim_time_s > t0 + 5, 20)
        seen["hold_alts"] = [a for a in alts if a is not None]
        await asyncio.wait_for(mis.start_mission(), 10)          # DO_SET_MODE AUTO.MISSION, in the air
        seen["mission_mode"] = await first(tel.subscribe_flight_mode(), 10, pred=lambda fm: fm == FlightMode.MISSION)
    return seen


def test_mavsdk_connect_telemetry_params_mission_takeoff():
    port = free_udp_port()
    with sitl(speedup=10, seed=6, extra_args=["--gcs", f"udpout:127.0.0.1:{port}"]) as v:
        seen = asyncio.run(asyncio.wait_for(session(port, v), 150))
    assert seen["mode0"] == FlightMode.POSCTL                         # the ground default, decoded PX4-style
    # issue 14, MAVSDK rows: takeoff() climbs to set_takeoff_altitude and holds; get_param_int works
    assert seen["takeoff"] == "accepted", seen["takeoff"]
    assert seen["in_air"] and seen["hold_mode"] == FlightMode.HOLD
    assert seen["hold_alts"] and all(5.0 < a < 7.0 for a in seen["hold_alts"]), seen["hold_alts"]
    assert seen["mission_mode"] == FlightMode.MISSION
    assert seen["n_params"] >= 80
    assert seen["est_type_int"] == 5
    assert getattr(seen["est_type_float"], "name", seen["est_type_float"]) == "WRONG_TYPE"
    assert seen["int_params"]["EST_TYPE"] == 5 and seen["int_params"]["FS_GCS_ACT"] == 1
