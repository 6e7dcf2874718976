"""A page that falls behind skips frames, never an event (the parameter list once vanished behind 100 echoes)."""
import asyncio

from gcs_tools.gui.server import Hub, PageQueue


def test_a_burst_of_events_and_frames_keeps_every_event_in_order_and_the_newest_frame():
    async def run():
        hub, q = Hub(), PageQueue()
        hub.clients.add(q)
        hub.publish({"type": "params_state", "state": "loading"})
        hub.publish({"type": "params", "values": {"ATT_KP": 2.5}})
        for k in range(150):
            hub.publish({"type": "param", "name": f"P{k}", "value": k})
            hub.publish({"type": "frame", "n": k})
        got = [await asyncio.wait_for(q.get(), 1.0) for _ in range(153)]
        assert got[0].startswith('{"type":"params_state"') and got[1].startswith('{"type":"params"')
        assert [g for g in got if '"param"' in g] == [f'{{"type":"param","name":"P{k}","value":{k}}}'
                                                       for k in range(150)]
        assert got[-1] == '{"type":"frame","n":149}'          # only the newest frame, after the events
        waiter = asyncio.ensure_future(q.get())               # nothing left: the next get waits for a message
        await asyncio.sleep(0.01)
        assert not waiter.done()
        hub.publish({"type": "frame", "n": 150})
        assert await asyncio.wait_for(waiter, 1.0) == '{"type":"frame","n":150}'
    asyncio.run(run())
