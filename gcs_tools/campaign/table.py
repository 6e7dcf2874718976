"""``runs.csv``: one row per finished run, appended as runs finish (flushed and fsynced), read back for --resume."""
from __future__ import annotations

import csv
import math
import os
from pathlib import Path

BASE = ("run_id", "seed")
AFTER = ("status", "error", "sim_s", "wall_s", "cpu_s")
LAST = ("truth_sha256",)
NOT_COMPARED = ("wall_s", "cpu_s", "pid")   # what may differ between two flights of the same run


def columns(vary_keys, metric_names) -> list[str]:
    return [*BASE, *vary_keys, *AFTER, *metric_names, *LAST, "pid"]


def fmt(v) -> str:
    """One cell: floats in full (repr), so a replay compares exactly; NaN as empty."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return "" if v is None else str(v)


class RunsTable:
    """Append-only writer; the header is fixed by the first row's columns (metric names come with it)."""

    def __init__(self, path: Path, vary_keys: list[str], metric_names: list[str] | None = None):
        self.path = Path(path)
        self.vary_keys = list(vary_keys)
        self.header: list[str] | None = None
        self._waiting: list[dict] = []            # rows without metrics, before the header is known
        if self.path.is_file() and self.path.stat().st_size:
            with open(self.path, newline="") as f:
                self.header = next(csv.reader(f), None)
        elif metric_names is not None:
            self._start(list(metric_names))

    def _start(self, metrics: list[str]) -> None:
        self.header = columns(self.vary_keys, metrics)
        self._write([self.header], "w")

    def _metrics(self, row: dict) -> list[str]:
        return [k for k in row if k not in (*BASE, *self.vary_keys, *AFTER, *LAST, "pid")]

    def append(self, row: dict) -> None:
        if self.header is None:
            if not self._metrics(row):
                self._waiting.append(row)       # an error row says nothing about the metric columns yet
                return
            self._start(self._metrics(row))
            waiting, self._waiting = self._waiting, []
            for r in waiting:
                self.append(r)
        extra = [k for k in row if k not in self.header]
        cells = [fmt(row.get(k)) for k in self.header]
        if extra:                                  # a metric the first row did not have: keep it in the error text
            cells[self.header.index("error")] += " | extra: " + ", ".join(f"{k}={fmt(row[k])}" for k in extra)
        self._write([cells], "a")

    def close(self) -> None:
        """Write rows still waiting for a header (no run had metrics)."""
        if self._waiting and self.header is None:
            self._start([])
            waiting, self._waiting = self._waiting, []
            for r in waiting:
                self.append(r)

    def _write(self, rows, mode: str) -> None:
        with open(self.path, mode, newline="") as f:
            csv.writer(f).writerows(rows)
            f.flush()
            os.fsync(f.fileno())


def read(path: Path) -> list[dict]:
    if not Path(path).is_file():
        return []
    with open(path, newline="") as f:
        return [r for r in csv.DictReader(f) if r.get("run_id", "").strip().isdigit()]


def comparable(row: dict) -> dict:
    """The cells that must be equal when the same run is flown again."""
    return {k: (fmt(v) if not isinstance(v, str) else v) for k, v in row.items() if k not in NOT_COMPARED}
