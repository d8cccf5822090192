"""The out-of-plane pumping of docs/libration-stability.md: PER1 at 60 deg, the rigid bar with
its emitter current capped at 0.1, 0.3 and 1 A, 2 days from the local vertical, simulated by the
package and by the Floquet model's flow with the reference forcing; the largest |phi| (deg) in
each quarter day. About 1 minute."""
import numpy as np

import edt_exudyn as edt
from edt_exudyn.apps import stability as S

QUARTERS = np.arange(0.0, 2.0, 0.25)


def envelope(t_days, phi_deg):
    return [round(float(np.abs(phi_deg)[(t_days >= a) & (t_days < a + 0.25)].max()), 1) for a in QUARTERS]


for cap in (0.1, 0.3, 1.0):
    sets = ["electric.control=current_limit", f"electric.current_limit_A={cap}"]
    forcing = S.reference_forcing("PER1", sets)
    case = edt.load_case("PER1", sets + ["tether.attitude=rigid_bar"])
    n = S.bar_of(case).mean_motion_rad_s
    span = 2 * 86400 * n
    model = S.flow([0.0, 0.0, 0.0, 0.0], forcing, tau_end=span, t_eval=np.linspace(0.0, span, 4000))
    run = edt.run_case(case, ["simulation.duration_days=2", "simulation.output_step_s=30"]).columns
    print(f"{cap:g} A  Floquet model's flow", envelope(model.t / n / 86400, np.degrees(model.y[1])))
    print(f"{cap:g} A  package rigid bar   ", envelope(run["t_s"] / 86400, run["libration_outplane_deg"]))
