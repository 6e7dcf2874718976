"""The layering rules, read from the source (ast), for every import anywhere in a file (also inside
functions):

* pure math (autopilot/estimation, autopilot/control, plant/dynamics): no MAVLink, no sockets, no event
  loops, no plotting;
* the flight core (autopilot/vehicle*.py, guidance, mission executor, scheduler): neither pymavlink (nor
  the project's MAVLink codec) nor autopilot/services: MAVLink's numbers are converted at the services
  edge (autopilot/services/vehicle_edge.py).
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
IO = {"pymavlink", "socket", "asyncio", "selectors", "matplotlib", "link.mavlink"}
CORE_FORBIDDEN = {"pymavlink", "link.mavlink", "autopilot.services"}


def imports(path: Path, pkg: str | None = None) -> list[str]:
    """Every imported module name, relative imports resolved against the file's package."""
    pkg = pkg if pkg is not None else ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = pkg.split(".")[:len(pkg.split(".")) - (node.level - 1)] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            out += [mod] + [f"{mod}.{a.name}" for a in node.names]
    return out


def offending(path: Path, forbidden: set[str], pkg: str | None = None) -> list[str]:
    return [n for n in imports(path, pkg) if any(n == b or n.startswith(b + ".") for b in forbidden)]


PURE = sorted(p for d in ("autopilot/estimation", "autopilot/control", "plant/dynamics")
              for p in (ROOT / d).rglob("*.py")) + [p for p in [ROOT / "plant/dynamics.py"] if p.exists()]
CORE = sorted([*ROOT.glob("autopilot/vehicle*.py"), ROOT / "autopilot/guidance.py",
               ROOT / "autopilot/mission_exec.py", ROOT / "autopilot/scheduler.py"])


@pytest.mark.parametrize("path", PURE, ids=lambda p: str(p.relative_to(ROOT)))
def test_pure_math_imports_no_io(path):
    assert offending(path, IO) == []


@pytest.mark.parametrize("path", CORE, ids=lambda p: str(p.relative_to(ROOT)))
def test_flight_core_imports_neither_mavlink_nor_the_services(path):
    assert offending(path, CORE_FORBIDDEN) == []


def test_the_rules_see_what_they_check(tmp_path):
    assert len(CORE) >= 8 and len(PURE) >= 15
    # the checker itself catches each form of import
    f = tmp_path / "probe.py"
    f.write_text("import os\nfrom .services import modes\n\ndef g():\n    from pymavlink import mavutil\n")
    assert offending(f, CORE_FORBIDDEN, pkg="autopilot") == ["autopilot.services", "autopilot.services.modes",
                                                             "pymavlink", "pymavlink.mavutil"]
