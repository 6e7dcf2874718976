"""Regenerate ``minirotor.py`` from ``minirotor.xml`` with pymavlink's mavgen (MAVLink 2, Python).

    python -m link.dialects.generate          # writes link/dialects/minirotor.py
    python -m link.dialects.generate --check  # exit 1 if the checked-in module is stale

mavgen resolves ``<include>`` beside the including file, so the XML is copied
into a temporary directory next to the XML files pymavlink ships (the
``development`` dialect and what it includes).  The output is checked in;
tests/link/test_dialect.py regenerates it and compares.
"""
from __future__ import annotations

import argparse
import pathlib
import shutil
import sys
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
XML = HERE / "minirotor.xml"
OUT = HERE / "minirotor.py"


def generate() -> str:
    """The generated module's text."""
    import pymavlink.dialects.v20 as shipped
    from pymavlink.generator import mavgen, mavparse

    src = pathlib.Path(shipped.__file__).resolve().parent
    with tempfile.TemporaryDirectory() as tmp:
        t = pathlib.Path(tmp)
        for x in src.glob("*.xml"):
            shutil.copy(x, t / x.name)
        shutil.copy(XML, t / XML.name)
        opts = mavgen.Opts(str(t / "minirotor"), wire_protocol=mavparse.PROTOCOL_2_0, language="Python3",
                           validate=False)
        mavgen.mavgen(opts, [str(t / XML.name)])
        return (t / "minirotor.py").read_text()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m link.dialects.generate")
    ap.add_argument("--check", action="store_true", help="compare with the checked-in module, write nothing")
    a = ap.parse_args(argv)
    text = generate()
    if a.check:
        same = OUT.exists() and OUT.read_text() == text
        print("up to date" if same else f"{OUT} is stale: run python -m link.dialects.generate")
        return 0 if same else 1
    OUT.write_text(text)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
