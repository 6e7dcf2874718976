"""The rate table driven by sensor time: counts, deadlines from the tick index, slips, overruns."""
import pytest
from hypothesis import given, settings, strategies as st

from autopilot.scheduler import DEFAULT_RATE_TABLE, Scheduler, Task, rate_table
from link.hil import sample_time_us


def test_three_seconds_of_120_hz_samples():
    s = Scheduler()
    for k in range(1, 361):
        s.due(sample_time_us(k, 120))
    runs = {n: st.runs for n, st in s.stats.items()}
    assert runs == {"estimator": 360, "position_filter": 12, "control": 36, "streams": 180}
    assert all(st.slips == 0 for st in s.stats.values())


def test_each_12_hz_task_is_due_exactly_on_its_deadlines():
    s = Scheduler()
    ticks = {n: [] for n in s.stats}
    for k in range(1, 361):
        for n in s.due(sample_time_us(k, 120)):
            ticks[n].append(k)
    assert ticks["control"] == list(range(10, 361, 10))
    assert ticks["position_filter"] == list(range(30, 361, 30))
    # deadlines from the index: 1/12 s is not whole microseconds, no drift after an hour
    assert s.deadline_us("control", 12 * 3600) == 3600 * 1_000_000
    assert s.deadline_us("control", 1) == 83_333 and s.deadline_us("control", 2) == 166_667


def test_priority_order_within_a_tick():
    s = Scheduler()
    for k in range(1, 30):
        s.due(sample_time_us(k, 120))
    assert s.due(sample_time_us(30, 120)) == ["estimator", "position_filter", "control", "streams"]


def test_refuses_a_rate_that_does_not_divide_the_base():
    with pytest.raises(ValueError, match="does not divide"):
        Scheduler([Task("x", 7, 0, 100)])
    with pytest.raises(ValueError, match="does not divide"):
        Scheduler([Task("x", 50, 0, 100)], base_rate_hz=120)
    Scheduler([Task("x", 50, 0, 100)], base_rate_hz=200)
    with pytest.raises(ValueError, match="duplicate"):
        Scheduler([Task("x", 4, 0, 100), Task("x", 12, 0, 100)])


def test_gap_in_sensor_time_counts_slips_and_runs_once_late():
    s = Scheduler()
    for k in list(range(1, 101)) + list(range(151, 361)):       # 50 samples (0.42 s) missing
        s.due(sample_time_us(k, 120))
    c = s.stats["control"]
    # deadlines 110..150 fell in the gap: 150 is hit, 110..140 are 4 slips; 36 - 4 runs
    assert c.slips == 4 and c.runs == 32
    assert s.stats["estimator"].slips == 50 - 0 and s.stats["estimator"].runs == 310
    p = s.stats["position_filter"]
    assert p.slips == 1 and p.runs == 11                         # 120 missed, 150 run


def test_repeated_sample_runs_nothing():
    s = Scheduler()
    t = sample_time_us(10, 120)
    assert "control" in s.due(t)
    assert s.due(t) == [] and s.stale == 1
    assert s.stats["control"].runs == 1


def test_late_start_counts_no_slips():
    s = Scheduler()
    for k in range(1001, 1361):
        s.due(sample_time_us(k, 120))
    assert all(st.slips == 0 for st in s.stats.values())
    assert s.stats["control"].runs == 36


def test_overruns_with_a_caller_supplied_timer():
    s = Scheduler()
    fake = iter(range(0, 10**12, 1_700_000))      # each reading 1.7 ms after the last
    calls = []
    handlers = {"estimator": calls.append, "control": calls.append}
    for k in range(1, 121):
        s.run(sample_time_us(k, 120), handlers, timer_ns=lambda: next(fake))
    assert s.stats["estimator"].overruns == 120             # 1700 us > 1500 us budget
    assert s.stats["control"].overruns == 0 and s.stats["control"].runs == 12   # 1700 < 2000
    assert s.stats["control"].max_us == 1700
    assert len(calls) == 132
    assert s.summary()["estimator"]["overruns"] == 120


def test_rate_table_from_parameters():
    assert [t.rate_hz for t in rate_table(4, 12)] == [t.rate_hz for t in DEFAULT_RATE_TABLE]
    with pytest.raises(ValueError):
        Scheduler(rate_table(pos_hz=7))


class _NoStep(Scheduler):
    """The general path only: every sample worked out from the deadlines, as before the in-step rows."""

    _in_step = property(lambda self: False, lambda self, v: None)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["next", "gap", "repeat", "back"]), st.integers(1, 40)), max_size=60),
       st.sampled_from([(4, 12), (2, 6), (10, 40)]))
def test_in_step_rows_give_what_the_deadlines_give(steps, rates):
    # runs of consecutive samples, gaps (slips), repeats and steps back (stale), in any order; and a new rate
    # table half-way with the counts carried on, as Vehicle._rates_changed does
    fast, slow = Scheduler(), _NoStep()
    k = 0
    for i, (kind, n) in enumerate(steps):
        if i == len(steps) // 2:
            for old, cls in ((fast, Scheduler), (slow, _NoStep)):
                new = cls(rate_table(*rates))
                new.stats, new.stale, new.last_tick = old.stats, old.stale, old.last_tick
                if old is fast:
                    fast = new
                else:
                    slow = new
        for _ in range(n if kind == "next" else 1):
            k = k + 1 if kind == "next" else k + n if kind == "gap" else k if kind == "repeat" else max(1, k - n)
            t = sample_time_us(k, 120)
            assert fast.due(t) == slow.due(t)
        assert fast.summary() == slow.summary() and fast.stale == slow.stale
