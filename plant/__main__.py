"""``python -m plant``: the plant process (see plant.process)."""
import sys

from plant.process import exit_now, main

exit_now(main(sys.argv[1:], prog="python -m plant"))
