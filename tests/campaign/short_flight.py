# A short scripted flight for the campaign tests (`minirotor gcs fly` style: `vehicle` is given).
# The world is the real one; only the mission is short: pre-arm checks, arm, take off, 2 s of climb.
vehicle.wait_armable(timeout_sim_s=60)
vehicle.arm()
vehicle.takeoff(3.0)
t_s = vehicle.wait_sim_s(2.0)
truth = vehicle.truth
metrics = {"alt_est_m": vehicle.altitude_rel_m, "alt_true_m": truth.alt_m, "roll_true_rad": truth.roll_rad,
           "t_end_s": t_s}
