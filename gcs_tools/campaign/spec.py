"""SPEC.toml: what a campaign flies (interfaces.md section 9), checked whole before any flight.

::

    [campaign]
    mission = "report-flight"      # a built-in, or: script = "box.py" (what `minirotor gcs fly` takes)
    runs = 40                      # samples drawn from [vary]
    seed = 2008                    # root; run i gets its own seed (numpy SeedSequence.spawn)
    hover_s = 60                   # report-flight only: the measured hover (default 60)
    step_s = 0.1                   # the script lockstep's step (default 0.1)

    [vary]                         # a list cycles, a table is a distribution
    sensors = ["typical", "report"]
    wind_m_s = {uniform = [0.0, 6.0]}
    "params.POS_KP" = [0.10, 0.14, 0.18]

    [fixed]                        # optional: the same keys, one value for every run

Keys of [vary] / [fixed]: the ``minirotor sitl`` options that shape a flight
(``sensors``, ``wind``, ``home``, ``rate``, ``seed``), the parts of ``--wind``
(``wind_m_s``, ``wind_from_deg``, ``gust_m_s``) and ``"params.NAME"`` for any
parameter of autopilot/params.py.  Distributions: ``uniform = [lo, hi]``,
``loguniform = [lo, hi]``, ``normal = [mean, sd]``, ``choice = [a, b, ...]``.
Any error is a :class:`SpecError` naming the key.
"""
from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

BUILTIN_MISSIONS = ("report-flight",)
CAMPAIGN_KEYS = {"mission", "script", "runs", "seed", "hover_s", "step_s"}
SENSORS = ("ideal", "typical", "report")
WIND_PARTS = ("wind_m_s", "wind_from_deg", "gust_m_s")
# sitl options that do not shape a flight, and why they cannot be varied
NOT_VARIABLE = {
    "instance": "ports are picked free per run", "plant_port": "ports are picked free per run",
    "gcs": "the campaign is the ground station", "no_default_links": "the campaign is the ground station",
    "tcp": "the campaign is the ground station", "workdir": "each run has its own folder",
    "speedup": "campaigns run in lockstep as fast as the machine allows",
    "free_running": "a free-running flight is not repeatable", "exit_after": "the mission decides when a run ends",
    "quiet": "no console", "gcs_lockstep": "always on in a campaign",
}
NUMERIC = {"rate": (1.0, 1000.0), "wind_m_s": (0.0, 60.0), "wind_from_deg": (-360.0, 720.0),
           "gust_m_s": (0.0, 30.0), "seed": (0, 2**32 - 1)}
DISTRIBUTIONS = ("uniform", "loguniform", "normal", "choice")


class SpecError(ValueError):
    """A bad spec; the message names the key."""


@dataclass(frozen=True)
class Run:
    run_id: int
    seed: int
    values: dict          # varied key -> value, in the spec's order


@dataclass
class Spec:
    mission: str | None
    script: Path | None
    runs: int
    seed: int
    hover_s: float
    step_s: float
    vary: dict = field(default_factory=dict)
    fixed: dict = field(default_factory=dict)
    text: str = ""

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()

    @property
    def mission_name(self) -> str:
        return self.mission or f"script {self.script.name}"

    def draw(self) -> list[Run]:
        """Every run: its seed and values (run i from SeedSequence(seed).spawn(runs)[i], whatever the order)."""
        out = []
        for i, child in enumerate(np.random.SeedSequence(self.seed).spawn(self.runs)):
            seed = int(child.generate_state(1)[0])
            rng = np.random.default_rng(child.spawn(1)[0])
            values = {}
            for key, v in self.vary.items():
                values[key] = v[i % len(v)] if isinstance(v, list) else _sample(v, rng)
            if "seed" in values:
                seed = int(values.pop("seed"))
            out.append(Run(i, seed, values))
        return out


def _sample(dist: dict, rng):
    (kind, args), = dist.items()
    if kind == "uniform":
        return float(rng.uniform(args[0], args[1]))
    if kind == "loguniform":
        return float(math.exp(rng.uniform(math.log(args[0]), math.log(args[1]))))
    if kind == "normal":
        return float(rng.normal(args[0], args[1]))
    return args[int(rng.integers(len(args)))]


def load(path: str | Path) -> Spec:
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise SpecError(f"{p}: {e.strerror}") from None
    return parse(text, base=p.parent)


def parse(text: str, base: Path = Path("."), script_file: Path | None = None) -> Spec:
    """Check a spec; ``script_file`` replaces the script's path (a replay uses the campaign folder's copy)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SpecError(f"not TOML: {e}") from None
    for k in doc:
        if k not in ("campaign", "vary", "fixed"):
            raise SpecError(f"unknown table [{k}] (want [campaign], [vary], [fixed])")
    c = doc.get("campaign")
    if not isinstance(c, dict):
        raise SpecError("[campaign] is missing")
    for k in c:
        if k not in CAMPAIGN_KEYS:
            raise SpecError(f"campaign.{k}: unknown key (known: {', '.join(sorted(CAMPAIGN_KEYS))})")
    mission, script = c.get("mission"), c.get("script")
    if (mission is None) == (script is None):
        raise SpecError("campaign.mission / campaign.script: give exactly one")
    if mission is not None and mission not in BUILTIN_MISSIONS:
        raise SpecError(f"campaign.mission: {mission!r} is not a built-in ({', '.join(BUILTIN_MISSIONS)})")
    if script is not None:
        if not isinstance(script, str):
            raise SpecError("campaign.script: want a file name")
        script = Path(script_file).resolve() if script_file is not None else (base / script).resolve()
        if not script.is_file():
            raise SpecError(f"campaign.script: no such file {script}")
    runs = _int(c.get("runs"), "campaign.runs", 1)
    seed = _int(c.get("seed", 0), "campaign.seed", 0)
    hover_s = _num(c.get("hover_s", 60.0), "campaign.hover_s", 1.0, 3600.0)
    if "hover_s" in c and mission is None:
        raise SpecError("campaign.hover_s: only for mission = \"report-flight\"")
    step_s = _num(c.get("step_s", 0.1), "campaign.step_s", 0.05, 10.0)
    vary = doc.get("vary", {})
    fixed = doc.get("fixed", {})
    for name, table in (("vary", vary), ("fixed", fixed)):
        if not isinstance(table, dict):
            raise SpecError(f"[{name}] must be a table")
    for k, v in vary.items():
        vary[k] = _check_values(k, v, f"vary.{k}")
    for k, v in fixed.items():
        if k in vary:
            raise SpecError(f"fixed.{k}: also in [vary]")
        fixed[k] = _check_value(k, v, f"fixed.{k}")
    return Spec(mission, script, runs, seed, hover_s, step_s, vary, fixed, text)


def _int(v, key: str, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise SpecError(f"{key}: want an integer, got {v!r}")
    if v < lo:
        raise SpecError(f"{key}: want >= {lo}, got {v}")
    return v


def _num(v, key: str, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SpecError(f"{key}: want a number, got {v!r}")
    if not lo <= v <= hi:
        raise SpecError(f"{key}: {v} outside [{lo:g}, {hi:g}]")
    return float(v)


def _check_key(k: str, where: str) -> None:
    if k.startswith("params."):
        from autopilot.params import PARAMS
        if k[7:] not in {p.name for p in PARAMS}:
            raise SpecError(f"{where}: unknown parameter {k[7:]!r} (docs/parameters.md lists them)")
        return
    if k in NOT_VARIABLE:
        raise SpecError(f"{where}: cannot be set per run ({NOT_VARIABLE[k]})")
    if k not in ("sensors", "wind", "home", *NUMERIC):
        raise SpecError(f"{where}: unknown key (a `minirotor sitl` option, {', '.join(WIND_PARTS)} "
                        "or \"params.NAME\")")


def _check_value(k: str, v, where: str):
    """One value of key ``k``: its type and range."""
    _check_key(k, where)
    if k == "sensors":
        if v not in SENSORS:
            raise SpecError(f"{where}: {v!r} is not a sensor profile ({', '.join(SENSORS)})")
        return v
    if k in ("wind", "home"):
        if not isinstance(v, str):
            raise SpecError(f"{where}: want a string like the --{k} option, got {v!r}")
        _check_option(k, v, where)
        return v
    if k.startswith("params."):
        from autopilot.params import check
        v = _num(v, where, -math.inf, math.inf)
        why = check(k[7:], v)
        if why:
            raise SpecError(f"{where}: {why}")
        return v
    lo, hi = NUMERIC[k]
    if k == "seed":
        return _int(v, where, 0)
    return _num(v, where, lo, hi)


def _check_option(k: str, v: str, where: str) -> None:
    from plant import process as pp
    try:
        (pp._wind if k == "wind" else pp._home)(v)
    except Exception as e:
        raise SpecError(f"{where}: {e}") from None


def _check_values(k: str, v, where: str):
    """A list (cycled) or a one-entry distribution table."""
    if isinstance(v, list):
        if not v:
            raise SpecError(f"{where}: empty list")
        return [_check_value(k, x, f"{where}[{i}]") for i, x in enumerate(v)]
    if isinstance(v, dict):
        if len(v) != 1 or next(iter(v)) not in DISTRIBUTIONS:
            raise SpecError(f"{where}: a distribution is one of {', '.join(DISTRIBUTIONS)}, got {list(v)}")
        (kind, args), = v.items()
        if not isinstance(args, list) or not args:
            raise SpecError(f"{where}.{kind}: empty")
        if kind == "choice":
            return {kind: [_check_value(k, x, f"{where}.choice[{i}]") for i, x in enumerate(args)]}
        if len(args) != 2:
            raise SpecError(f"{where}.{kind}: want [a, b], got {args!r}")
        if k in ("sensors", "wind", "home"):
            raise SpecError(f"{where}.{kind}: {k} is not a number (use a list or choice)")
        a, b = (_num(x, f"{where}.{kind}", -math.inf, math.inf) for x in args)
        if kind in ("uniform", "loguniform"):
            if not a < b:
                raise SpecError(f"{where}.{kind}: empty range [{a:g}, {b:g}]")
            if kind == "loguniform" and a <= 0:
                raise SpecError(f"{where}.loguniform: want 0 < a < b")
            _check_value(k, a, f"{where}.{kind}[0]")
            _check_value(k, b, f"{where}.{kind}[1]")
        elif b <= 0:
            raise SpecError(f"{where}.normal: want a standard deviation > 0")
        return {kind: [a, b]}
    return [_check_value(k, v, where)]      # a single value: every run
