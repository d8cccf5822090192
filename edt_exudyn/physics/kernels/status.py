"""Status codes of every run, compiled or on exudyn (edt_exudyn/engine/status.py holds their messages).

Non-negative codes end a run as asked (success); negative codes are failures that keep the
rows computed so far.
"""
STATUS_DONE = 0             # reached the end of simulation.duration_days
STATUS_ALTITUDE = 1         # fell below simulation.stop_altitude_km (the deorbit event)
STATUS_INTERRUPTED = 2      # SIGINT / SIGTERM; the rows so far are kept
STATUS_TUMBLED = 3          # a rigid bar passed the horizontal (simulation.stop_on_tumble; integrators.stop_status)
STATUS_PAUSED = 100         # not a run's end: a chunk took its steps before its end time (run_driver.py)
STATUS_STEP_TOO_SMALL = -1  # the adaptive step collapsed
STATUS_NOT_FINITE = -2      # non-finite state
STATUS_ERROR = -3           # a solver error (exudyn), with its own message
STATUS_IMPACT = -4          # below the Earth's surface or the atmosphere model's floor
STATUS_OML_FAILED = -5      # the electrical (OML) solve did not converge
STATUS_UNPHYSICAL = -6      # a flexible tether out of physical bounds (stretch, tension, energy)
STATUS_NOT_FINITE_FORCE = -7  # a non-finite force (derivative) at an accepted state
STATUS_INCONSISTENT = -8    # a flexible tether's centre of mass left its point-mass orbit (physics/tether/consistency.py)
