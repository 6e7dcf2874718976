"""``minirotor``: one command, one sub-command per process or tool (interfaces.md section 1).

Each sub-command is a ``main(argv)`` in its own package, imported only when
used, so ``minirotor gcs ...`` does not pay for the plant's imports.
"""
from __future__ import annotations

import importlib
import sys

COMMANDS = {
    "plant": ("plant.process", "helicopter dynamics and sensors; MAVLink HIL server on UDP"),
    "autopilot": ("autopilot.process", "estimators, 4/12 Hz control, modes, missions, parameters"),
    "sitl": ("link.sitl", "start and supervise one plant and one autopilot"),
    "gcs": ("gcs_tools.cli", "scripted ground station: params, missions, commands, watch, record, plot"),
    "study": ("autopilot.study.cli", "the report's estimator study (Figs. 1-10)"),
    "demo": ("gcs_tools.demo", "headless demonstrations (report-flight)"),
    "campaign": ("gcs_tools.campaign.cli", "many seeded flights on Dask: runs.csv, summary, figures, replay"),
    "gui": ("gcs_tools.gui.cli", "the report's ground-station GUI as a local web page (browser)"),
}


def usage() -> str:
    lines = ["usage: minirotor COMMAND [ARGS...]", "", "commands:"]
    lines += [f"  {name:<10} {text}" for name, (_, text) in COMMANDS.items()]
    lines += ["", "`minirotor COMMAND --help` for a command's options."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"minirotor: unknown command {name!r}\n\n{usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    result = module.main(rest, prog=f"minirotor {name}")
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
