"""Libration stability of the rigid bar: the Floquet multipliers of its libration about the
periodic solution that the electrodynamic torque forces on a circular orbit, and from them the
growth rate against inclination and current (``edt-exudyn stability CASE``).

The model is the rigid bar of ``kernels/attitude_rigid_bar.py`` reduced to a periodic system:
- a circular Keplerian orbit of the case's semi-major axis a and inclination i (mean motion n,
  period T = 2 pi / n);
- the field of a centred dipole along the Earth's axis with the strength of the case epoch's IGRF
  dipole, B0 = sqrt(g10^2 + g11^2 + h11^2) R_E^3 / a^3. In the orbital frame (e_r, e_t, e_n) at
  argument of latitude u = n t:  B = B0 (-2 sin i sin u, sin i cos u, cos i). The dipole's tilt
  and the Earth's rotation are left out: they make the forcing quasi-periodic, and the libration
  sees them averaged over a day;
- the electrodynamic forcing held fixed at its orbit average: a mean current I along the
  tether (from the emitter, the direction in which a passive tether's current flows on a prograde
  orbit), acting at its centroid s_I from the emitter. The force I L (u_t x B) has the first
  moment Q = (s_I - s_cm) I L (d x B) about the centre of mass (the deployment's sign cancels),
  and the torque d x Q;
- the gravity-gradient torque of the central field, 3 n^2 J (d . e_r) (d x e_r).

The bar (slender: transverse moment of inertia J, no spin about d) obeys d' = w x d, J w' = M
(Kane & Levinson 1983, ch. 2), written here in the angles of the package (theta in the plane
towards the flight direction, phi out of it towards the orbit normal) relative to the orbital
frame, which turns at n about e_n. Time is scaled by n and the torque by J n^2, so the electro-
dynamic torque enters through one number, epsilon = (s_I - s_cm) I L B0 / (J n^2).

The periodic solution x* = Phi_T(x*) is found by Newton's method on the flow over one period
(scipy.optimize.root), and the monodromy matrix dPhi_T/dx by central differences of the flow at
x*. Its eigenvalues mu are the Floquet multipliers: the libration's perturbations grow by
max |mu| each orbit, at the rate ln(max |mu|) / T. With no current the small librations are the
classic ones, sqrt(3) n in the plane and 2 n out of it (Beletsky & Levin 1993), all |mu| = 1;
an inclined orbit with current pumps the out-of-plane motion (Pelaez, Lorenzini, Lopez-Rebollal
& Ruiz 2000, "A new kind of dynamic instability in electrodynamic tethers", J. Astronaut. Sci.
48(4), whose own growth-rate values are not reachable offline: the comparison with the package's
simulation is in docs/libration-stability.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import root

from . import constants as C

RTOL = 1e-11                 # flow integration (DOP853), relative
ATOL = 1e-13                 # flow integration, absolute (rad, rad per scaled time)
MONODROMY_STEP = 1e-6        # central-difference step of the monodromy matrix (rad)
PERIODIC_TOL = 1e-10         # Newton on x(T) - x(0), scaled units


@dataclass(frozen=True)
class BarOrbit:
    """What the libration sees: the orbit, the field's strength there and the bar."""
    semi_major_axis_m: float
    inclination_rad: float
    field_T: float                   # B0 at the orbit radius
    inertia_kg_m2: float             # J, transverse, about the centre of mass
    lever_m: float                   # s_I - s_cm, the current centroid's distance from the centre of mass
    length_m: float

    @property
    def mean_motion_rad_s(self) -> float:
        return math.sqrt(C.MU_EARTH_M3_S2 / self.semi_major_axis_m ** 3)

    def epsilon(self, current_A: float) -> float:
        """The electrodynamic torque over J n^2 (the model's one forcing number)."""
        n = self.mean_motion_rad_s
        return self.lever_m * current_A * self.length_m * self.field_T / (self.inertia_kg_m2 * n * n)


def bar_orbit(case, centroid_fraction: float = 0.5) -> BarOrbit:
    """The case's orbit and rigid bar (rigid_bar.mass_properties), with the current's centroid at
    ``centroid_fraction`` of the tether from the emitter (0.5: a uniform current)."""
    from .magnetic import _igrf_at
    from .rigid_bar import mass_properties

    _, s_cm, inertia = mass_properties(case)
    length = case.tether_total_length_m
    g, h, _, _ = _igrf_at(case.epoch_jd)
    b0_surface_T = 1e-9 * math.sqrt(g[0] ** 2 + g[1] ** 2 + h[1] ** 2)
    a = case.orbit.semi_major_axis_m
    return BarOrbit(a, case.orbit.inclination_rad, b0_surface_T * (C.R_EARTH_M / a) ** 3, inertia,
                    centroid_fraction * length - s_cm, length)


def _frame_vectors(theta, phi):
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(phi), math.sin(phi)
    d = np.array([cp * ct, cp * st, sp])
    d_theta = np.array([-cp * st, cp * ct, 0.0])
    d_phi = np.array([-sp * ct, -sp * st, cp])
    d_theta_theta = np.array([-cp * ct, -cp * st, 0.0])
    d_theta_phi = np.array([sp * st, -sp * ct, 0.0])
    return d, d_theta, d_phi, d_theta_theta, d_theta_phi


def libration_rhs(tau, x, epsilon, inclination_rad):
    """d/dtau of x = (theta, phi, dtheta/dtau, dphi/dtau), tau = n t, in the orbital frame
    (rotating at 1 about e_n in scaled time). Torque per J n^2: gravity gradient plus
    epsilon d x (d x b), b the field over B0. Written out in components (a hot loop of the flow)."""
    theta, phi, wt, wp = x
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(phi), math.sin(phi)
    d0, d1, d2 = cp * ct, cp * st, sp                                  # d
    t0, t1 = -cp * st, cp * ct                                         # d_theta (third component 0)
    p0, p1, p2 = -sp * ct, -sp * st, cp                                # d_phi
    v0, v1, v2 = t0 * wt + p0 * wp, t1 * wt + p1 * wp, p2 * wp         # v_rel
    g0, g1, g2 = v0 - d1, v1 + d0, v2                                  # v_rel + Omega x d, Omega = e_n
    w0, w1, w2 = d1 * g2 - d2 * g1, d2 * g0 - d0 * g2, d0 * g1 - d1 * g0   # w = d x d'_inertial
    si = math.sin(inclination_rad)
    b0, b1, b2 = -2.0 * si * math.sin(tau), si * math.cos(tau), math.cos(inclination_rad)
    db = d0 * b0 + d1 * b1 + d2 * b2
    # torque: 3 (d . e_r) d x e_r + epsilon d x (d x b) = 3 d0 (0, d2, -d1) + epsilon ((d.b) d - b)
    m0 = epsilon * (db * d0 - b0)
    m1 = 3.0 * d0 * d2 + epsilon * (db * d1 - b1)
    m2 = -3.0 * d0 * d1 + epsilon * (db * d2 - b2)
    ww = w0 * w0 + w1 * w1 + w2 * w2
    # d'' inertial = M x d - |w|^2 d; less the transport terms 2 Omega x v_rel + Omega x (Omega x d)
    # and the chart's velocity terms d_tt wt^2 + 2 d_tp wt wp - d wp^2
    c0 = -cp * ct * wt * wt + 2.0 * sp * st * wt * wp - d0 * wp * wp
    c1 = -cp * st * wt * wt - 2.0 * sp * ct * wt * wp - d1 * wp * wp
    c2 = -d2 * wp * wp
    a0 = (m1 * d2 - m2 * d1) - ww * d0 + 2.0 * v1 + d0 - c0
    a1 = (m2 * d0 - m0 * d2) - ww * d1 - 2.0 * v0 + d1 - c1
    a2 = (m0 * d1 - m1 * d0) - ww * d2 - c2
    return [wt, wp, (a0 * t0 + a1 * t1) / (cp * cp), a0 * p0 + a1 * p1 + a2 * p2]


def flow(x0, epsilon, inclination_rad, tau_end=2.0 * math.pi, tau_start=0.0, **kw):
    """The libration state after tau_end - tau_start (scaled time) from x0 at tau_start."""
    sol = solve_ivp(libration_rhs, (tau_start, tau_end), np.asarray(x0, float), method="DOP853", rtol=RTOL,
                    atol=ATOL, args=(epsilon, inclination_rad), **kw)
    if not sol.success:
        raise RuntimeError(f"libration flow failed: {sol.message}")
    return sol


def jacobi_integral(x, inclination_rad=0.0):
    """With no current, the energy of the relative motion in the orbital frame (per J n^2) is
    conserved: 1/2 |v_rel|^2 - 1/2 |Omega x d|^2 - 3/2 (d . e_r)^2."""
    d, d_t, d_p, _, _ = _frame_vectors(x[0], x[1])
    v_rel = d_t * x[2] + d_p * x[3]
    return 0.5 * v_rel @ v_rel - 0.5 * (d[0] ** 2 + d[1] ** 2) - 1.5 * d[0] ** 2


@dataclass(frozen=True)
class Floquet:
    periodic_state: np.ndarray       # x*(0): theta, phi (rad), their rates per n
    multipliers: np.ndarray          # complex, largest modulus first
    residual: float                  # |x(T) - x(0)| of the periodic solution
    amplitude_rad: tuple             # largest |theta|, |phi| along the periodic solution

    @property
    def growth_per_orbit(self) -> float:
        """ln of the largest |mu|: the perturbations' growth in e-folds per orbit."""
        return math.log(abs(self.multipliers[0]))


def floquet(epsilon: float, inclination_rad: float, guess=None) -> Floquet:
    """The periodic libration and its Floquet multipliers for one forcing."""
    period = 2.0 * math.pi
    x0 = np.zeros(4) if guess is None else np.asarray(guess, float)
    found = root(lambda x: flow(x, epsilon, inclination_rad).y[:, -1] - x, x0, method="hybr",
                 options={"xtol": PERIODIC_TOL})
    x_star = found.x
    orbit = flow(x_star, epsilon, inclination_rad, period, t_eval=np.linspace(0.0, period, 129))
    residual = float(np.linalg.norm(orbit.y[:, -1] - x_star))
    monodromy = np.empty((4, 4))
    for k in range(4):
        step = np.zeros(4)
        step[k] = MONODROMY_STEP
        plus = flow(x_star + step, epsilon, inclination_rad).y[:, -1]
        minus = flow(x_star - step, epsilon, inclination_rad).y[:, -1]
        monodromy[:, k] = (plus - minus) / (2.0 * MONODROMY_STEP)
    mu = np.linalg.eigvals(monodromy)
    amplitude = (float(np.max(np.abs(orbit.y[0]))), float(np.max(np.abs(orbit.y[1]))))
    return Floquet(x_star, mu[np.argsort(-np.abs(mu))], residual, amplitude)


def stability_table(orbit: BarOrbit, inclinations_deg, currents_A) -> list[dict]:
    """Rows of the growth rate against inclination and current (units in the keys)."""
    rows = []
    period_s = 2.0 * math.pi / orbit.mean_motion_rad_s
    for current in currents_A:
        guess = None
        for inc_deg in inclinations_deg:
            eps = orbit.epsilon(current)
            result = floquet(eps, math.radians(inc_deg), guess)
            guess = result.periodic_state if result.residual < 1e-6 else None
            growth = result.growth_per_orbit
            rows.append({
                "inclination_deg": float(inc_deg), "current_A": float(current), "epsilon": eps,
                "max_multiplier": float(abs(result.multipliers[0])),
                "growth_per_orbit": growth, "growth_rate_1_s": growth / period_s,
                "e_folding_days": (period_s / growth / 86400.0) if growth > 1e-9 else math.inf,
                "theta_periodic_amplitude_deg": math.degrees(result.amplitude_rad[0]),
                "phi_periodic_amplitude_deg": math.degrees(result.amplitude_rad[1]),
                "periodic_residual": result.residual,
            })
    return rows


COLUMNS = ("inclination_deg", "current_A", "epsilon", "max_multiplier", "growth_per_orbit", "growth_rate_1_s",
           "e_folding_days", "theta_periodic_amplitude_deg", "phi_periodic_amplitude_deg", "periodic_residual")


def parse_values(spec: str, option: str) -> list[float]:
    """START:STOP:STEP (STOP included) or V1,V2,...; CaseError naming the option otherwise."""
    from .errors import CaseError
    try:
        if ":" in spec:
            start, stop, step = (float(p) for p in spec.split(":"))
            if not step > 0 or stop < start:
                raise ValueError
            count = int(math.floor((stop - start) / step + 1e-9)) + 1
            values = [start + k * step for k in range(count)]
        else:
            values = [float(p) for p in spec.split(",")]
    except ValueError:
        raise CaseError(option, spec, "expected START:STOP:STEP with STEP > 0, or V1,V2,...") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise CaseError(option, spec, "needs finite values")
    return values


def write_stability(case, inclinations_deg, currents_A, outdir, centroid_fraction=0.5):
    """stability.csv (one row per inclination and current) and stability.png (growth per orbit
    against inclination, one line per current) in ``outdir``; returns the two paths."""
    import csv
    from pathlib import Path

    from .figure_style import pyplot, save
    orbit = bar_orbit(case, centroid_fraction)
    rows = stability_table(orbit, inclinations_deg, currents_A)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    table = out / "stability.csv"
    with open(table, "w", newline="") as f:       # a small file, written at once
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    fig, ax = pyplot().subplots(layout="constrained")
    for current in currents_A:
        mine = [r for r in rows if r["current_A"] == current]
        ax.plot([r["inclination_deg"] for r in mine], [r["growth_per_orbit"] for r in mine], marker="o",
                label=f"{current:g} A")
    ax.set_xlabel("inclination (deg)")
    ax.set_ylabel("libration growth, ln max|multiplier| per orbit")
    ax.set_title(f"{case.name}: rigid-bar libration, Floquet (current centroid at {centroid_fraction:g} L)")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.legend(title="mean current")
    figure = out / "stability.png"
    save(fig, figure)
    return table, figure, rows
