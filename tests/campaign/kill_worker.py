# Campaign test: the worker flying run 0 is killed on its first attempt only; run 1's worker every time.
import os
import pathlib
import signal

run = pathlib.Path(run_dir)
marker = run.parent.parent / f"killed-{run.name}"
vehicle.wait_sim_s(1.0)                     # mid-run: the vehicle is flying its simulated time
if run.name == "0001" or not marker.exists():
    marker.touch()
    os.kill(os.getpid(), signal.SIGKILL)
metrics = {"t_s": vehicle.wait_sim_s(1.0)}
