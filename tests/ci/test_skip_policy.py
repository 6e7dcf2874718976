"""The skip policy itself: a pytest run in a subprocess, with and without CI=true."""
from __future__ import annotations

import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]

SKIPPING = '''
import pytest

def test_passes():
    assert 1 + 1 == 2

def test_skips():
    pytest.skip("a missing client")

@pytest.mark.xfail(reason="known", strict=True)
def test_xfails():
    assert False
'''
MODULE_SKIP = '''
import pytest
pytest.importorskip("no_such_module_for_the_policy_test")

def test_never_runs():
    pass
'''


def run(tmp_path, ci: str | None):
    d = tmp_path / "tests"
    d.mkdir(exist_ok=True)
    (d / "conftest.py").write_text((ROOT / "tests" / "conftest.py").read_text())
    (d / "test_sample.py").write_text(SKIPPING)
    (d / "test_module_skip.py").write_text(MODULE_SKIP)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    if ci is not None:
        env["CI"] = ci
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rA", "-p", "no:cacheprovider", "--continue-on-collection-errors", str(d)],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180)
    return p.returncode, p.stdout + p.stderr


def test_skips_pass_locally_and_fail_under_ci(tmp_path):
    """Locally: 1 passed, 2 skipped (one test, one module), 1 xfailed, exit 0.  CI=true: both skips fail."""
    rc, out = run(tmp_path, None)
    assert rc == 0 and "1 passed, 2 skipped, 1 xfailed" in out, out
    rc, out = run(tmp_path, "true")
    assert rc == 1 and "a missing client" in out and "no_such_module_for_the_policy_test" in out, out
    assert "1 passed" in out and "1 xfailed" in out and ("1 failed" in out and "1 error" in out or "2 failed" in out)


def test_no_importorskip_on_the_projects_own_modules():
    """A project module that fails to import is a failure, never a skip."""
    import ast
    own = ("autopilot", "plant", "link", "gcs_tools", "tests", "benchmarks")
    found = []
    for path in (ROOT / "tests").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if (isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "importorskip" and node.args
                    and isinstance(node.args[0], ast.Constant)
                    and str(node.args[0].value).split(".")[0] in own):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.args[0].value}")
    assert found == []


def test_mavsdk_pin_matches_its_test():
    """test_mavsdk.py imports mavsdk.asyncio, which only MAVSDK-Python 4 has: the pin must not allow 3."""
    import re
    pin = re.search(r'"mavsdk([^"]*)"', (ROOT / "pyproject.toml").read_text()).group(1)
    assert ">=4" in pin and "mavsdk.asyncio" in (ROOT / "tests" / "clients" / "test_mavsdk.py").read_text()
