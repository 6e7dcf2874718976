"""``minirotor campaign run SPEC.toml --out DIR [...]`` and ``minirotor campaign replay DIR RUN_ID``."""
from __future__ import annotations

import argparse
import sys

EXIT_OK, EXIT_DIFFERENT, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def build_parser(prog: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="many seeded flights on Dask (docs/campaigns.md)")
    sub = p.add_subparsers(dest="verb", metavar="VERB", required=True)
    r = sub.add_parser("run", help="fly every run of a spec", description="fly every run of SPEC.toml on Dask")
    r.add_argument("spec", metavar="SPEC.toml")
    r.add_argument("--out", required=True, metavar="DIR", help="runs.csv, summary.md, figures/, runs/NNNN/")
    r.add_argument("--workers", type=int, default=None, metavar="N",
                   help="LocalCluster worker processes (default: one per core)")
    r.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler (tcp://HOST:PORT) instead of a LocalCluster")
    r.add_argument("--mode", choices=("inprocess", "processes"), default="inprocess",
                   help="inprocess: plant and autopilot in the worker; processes: the real minirotor sitl pair")
    r.add_argument("--resume", action="store_true", help="skip the runs already in DIR/runs.csv")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    rp = sub.add_parser("replay", help="fly one run again and compare it with its row",
                        description="fly one run again, alone; exit 0 only if its metrics and truth hash "
                                    "equal the table's row")
    rp.add_argument("dir", metavar="DIR")
    rp.add_argument("run_id", type=int, metavar="RUN_ID")
    rp.add_argument("--mode", choices=("inprocess", "processes"), default=None,
                    help="default: the campaign's mode")
    return p


def main(argv=None, prog: str = "minirotor campaign") -> int:
    from .driver import CampaignError, replay, run
    from .spec import SpecError
    try:
        a = build_parser(prog).parse_args(argv)
    except SystemExit as e:
        return int(e.code or 0)
    if a.verb == "run" and a.workers is not None and a.workers < 1:
        print(f"{prog}: --workers must be >= 1", file=sys.stderr)
        return EXIT_USAGE
    try:
        if a.verb == "run":
            return run(a.spec, a.out, a.workers, a.scheduler, a.mode, a.resume, progress=not a.no_progress)
        return replay(a.dir, a.run_id, a.mode)
    except SpecError as e:
        print(f"{prog}: bad spec: {e}", file=sys.stderr)
        return EXIT_USAGE
    except (CampaignError, FileNotFoundError) as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
