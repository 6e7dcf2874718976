"""One rate table, driven by the plant's sensor time (integer microseconds); no clock of its own.

The base rate is the sensor rate (120 Hz, ``link.hil.DEFAULT_RATE_HZ``): every
HIL_SENSOR is one tick.  A task at ``rate_hz`` runs every ``base / rate`` ticks;
a rate that does not divide the base rate is refused.  Deadlines come from the
tick index (``k = round(t_us * base / 1e6)``, the inverse of
``link.hil.sample_time_us``), never from an accumulated period, so 1/12 s (not a
whole number of microseconds) cannot drift.

Counted per task:

* ``runs``     the task was due and handed out;
* ``slips``    deadlines that passed without a sample (a gap in sensor time): the task
               runs once at the next sample, late, and each skipped deadline is a slip;
* ``overruns`` runs whose compute time (measured with a caller-supplied timer, e.g.
               ``time.perf_counter_ns``, so the scheduler itself reads no clock) exceeded
               the task's budget.

A repeated sample (``t_us`` not after the last one) runs nothing (``stale`` counts it):
the autopilot answers a re-sent HIL_SENSOR with its previous reply.

Usage::

    sched = Scheduler(DEFAULT_RATE_TABLE)
    for name in sched.due(sample.t_us):          # in priority order
        t0 = timer(); run(name); sched.record(name, timer() - t0)
    # or: sched.run(t_us, {"estimator": f, ...}, timer_ns=time.perf_counter_ns)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterable, Mapping

from link.hil import DEFAULT_RATE_HZ


@dataclass(frozen=True, slots=True)
class Task:
    name: str
    rate_hz: int          # must divide the base rate
    priority: int         # lower runs first within a tick
    budget_us: int        # compute-time budget per run; longer is an overrun


# The report's loops (Sec. VI): the estimator on every sample, the 4 Hz position/velocity filter
# (Fig. 15) before the 12 Hz swash plate and heading lock (Figs. 16-17, one FlightController.run_12hz
# so the mixer sees both) at the same tick; then the ground-station services' tick, which paces every
# telemetry stream (at most 60 Hz of simulated time; the process runs it, so it has no budget here).
TELEMETRY_MAX_HZ = 60
DEFAULT_RATE_TABLE: tuple[Task, ...] = (
    Task("estimator", 120, 0, 1500),
    Task("position_filter", 4, 1, 1000),
    Task("control", 12, 2, 2000),
    Task("streams", TELEMETRY_MAX_HZ, 3, 10_000),
)


@dataclass(slots=True)
class TaskStats:
    runs: int = 0
    slips: int = 0
    overruns: int = 0
    last_us: int = 0          # last measured compute time
    max_us: int = 0


def rate_table(pos_hz: int = 4, att_hz: int = 12, est_hz: int = DEFAULT_RATE_HZ) -> tuple[Task, ...]:
    """The default table with the rates of the parameters CTL_POS_HZ / CTL_ATT_HZ; telemetry at the fastest
    rate up to TELEMETRY_MAX_HZ that divides the sensor rate."""
    tlm = max(r for r in range(1, min(TELEMETRY_MAX_HZ, int(est_hz)) + 1) if int(est_hz) % r == 0)
    rates = {"estimator": est_hz, "position_filter": pos_hz, "control": att_hz, "streams": tlm}
    return tuple(Task(t.name, int(rates[t.name]), t.priority, t.budget_us) for t in DEFAULT_RATE_TABLE)


class Scheduler:
    def __init__(self, tasks: Iterable[Task] = DEFAULT_RATE_TABLE, base_rate_hz: int = DEFAULT_RATE_HZ):
        tasks = tuple(tasks)
        if base_rate_hz <= 0 or int(base_rate_hz) != base_rate_hz:
            raise ValueError(f"base rate must be a positive integer, got {base_rate_hz}")
        names = [t.name for t in tasks]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate task names in {names}")
        for t in tasks:
            if t.rate_hz <= 0 or int(t.rate_hz) != t.rate_hz or base_rate_hz % t.rate_hz:
                raise ValueError(f"task {t.name!r}: rate {t.rate_hz} Hz does not divide the base rate "
                                 f"{base_rate_hz} Hz")
        self.base_rate_hz = int(base_rate_hz)
        self.tasks = tuple(sorted(tasks, key=lambda t: (t.priority, t.name)))
        self._budget_us = {t.name: t.budget_us for t in self.tasks}
        self._every = {t.name: self.base_rate_hz // int(t.rate_hz) for t in self.tasks}
        self._next = {t.name: None for t in self.tasks}    # tick index of the next deadline
        self.stats = {t.name: TaskStats() for t in self.tasks}
        self.last_tick: int | None = None
        self.stale = 0
        self._in_step = False       # every deadline is the next multiple of its period after last_tick

    @property
    def stats(self) -> dict[str, TaskStats]:
        return self._stats

    @stats.setter
    def stats(self, stats: dict[str, TaskStats]) -> None:
        """The counts (a new rate table carries the old counts on): the per-sample table follows them."""
        self._stats = stats
        # per task, in priority order: (name, every n ticks, its stats), so that due() reads no dict but _next
        self._plan = tuple((t.name, self._every[t.name], stats[t.name]) for t in self.tasks)
        # in step, the tasks due at tick k are those whose period divides k: one row per k mod the
        # periods' least common multiple, (names, plan entries)
        period = math.lcm(*self._every.values()) if self._every else 1
        rows = [tuple(e for e in self._plan if k % e[1] == 0) for k in range(period)]
        self._rows = tuple((tuple(e[0] for e in row), row) for row in rows)

    def tick_index(self, t_us: int) -> int:
        """Sample index of sensor time ``t_us`` (inverse of ``link.hil.sample_time_us``)."""
        return (int(t_us) * self.base_rate_hz + 500_000) // 1_000_000

    def deadline_us(self, name: str, j: int) -> int:
        """Sensor time of the task's ``j``-th deadline, from the index (no accumulated period)."""
        k = j * self._every[name]
        return (k * 1_000_000 + self.base_rate_hz // 2) // self.base_rate_hz

    def due(self, t_us: int) -> list[str]:
        """Names of the tasks to run for the sample at ``t_us``, in priority order."""
        k = (int(t_us) * self.base_rate_hz + 500_000) // 1_000_000     # tick_index, inline (every sample)
        if self._in_step and k == self.last_tick + 1:
            # the next sample, nothing slipped: the deadlines at k are the multiples of their period
            self.last_tick = k
            names, row = self._rows[k % len(self._rows)]
            nexts = self._next
            for name, n, st in row:
                st.runs += 1
                nexts[name] = k + n
            return list(names)
        if self.last_tick is not None and k <= self.last_tick:
            self.stale += 1
            return []
        self.last_tick = k
        out = []
        nexts = self._next
        for name, n, st in self._plan:
            nxt = nexts[name]
            if nxt is None:                          # first sample: the first deadline at or after it
                nxt = -(-k // n) * n
            if k >= nxt:
                st.runs += 1
                st.slips += (k - nxt) // n           # deadlines passed without a sample
                out.append(name)
                nxt = (k // n + 1) * n
            nexts[name] = nxt
        self._in_step = True
        return out

    def record(self, name: str, elapsed_us: float) -> bool:
        """Report a run's measured compute time; returns True if it overran its budget."""
        st = self._stats[name]
        last = st.last_us = int(elapsed_us)
        if last > st.max_us:
            st.max_us = last
        if elapsed_us > self._budget_us[name]:
            st.overruns += 1
            return True
        return False

    def run(self, t_us: int, handlers: Mapping[str, Callable[[int], object]],
            timer_ns: Callable[[], int] | None = None) -> list[str]:
        """Run the due tasks' handlers ``f(t_us)``; time them with ``timer_ns`` when given."""
        names = self.due(t_us)
        for name in names:
            f = handlers.get(name)
            if f is None:
                continue
            if timer_ns is None:
                f(t_us)
            else:
                t0 = timer_ns()
                f(t_us)
                self.record(name, (timer_ns() - t0) / 1000.0)
        return names

    def summary(self) -> dict[str, dict[str, int]]:
        """Per task: runs, slips, overruns, max_us (for STATUSTEXT / the status line)."""
        return {n: {"runs": s.runs, "slips": s.slips, "overruns": s.overruns, "max_us": s.max_us}
                for n, s in self.stats.items()}
