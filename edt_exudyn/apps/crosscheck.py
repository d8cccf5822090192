"""The curved-tether cross-check of the paper's Fig. 6 on the flexible tether.

The paper (Borderes-Motta et al. 2023, Sec. 4.1) ran EM1 with a segment-wise electrical model on a
flexible tether, kept the instants where the segments' motional fields differed by less than 0.01 %,
and checked that the segment-wise i_av meets the straight-tether OML laws (its eqs. 4-5) once the
tether has enough elements. ``curved_tether_crosscheck`` does the same with ``tether.attitude =
lumped_mass | ancf`` (docs: README, "Flexible tether") and ``crosscheck_figure`` draws the result into
a given directory (never the current one).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from edt_exudyn.physics.kernels import oml
from edt_exudyn.physics.kernels.env_tables import electron_density_table_m3
from edt_exudyn.physics.kernels.forces import geodetic_position, relative_velocity
from edt_exudyn.physics.kernels.layout import BLK_ELECTRICAL, BLK_FORCE, BLK_IONOSPHERE, BLK_MAGNETIC, FORCE_GMST0, FORCE_OMEGA
from edt_exudyn.physics.kernels.magnetic_sh import field_eci_T

FIGURE_NAME = "curved_tether_fig6.png"


@dataclass
class CrosscheckResult:
    """``curved_tether_crosscheck``'s answer: ``table`` rows (dicts, one per N), the selected
    instants (s), the points of the figure, the electrical block of the straight law and, once
    drawn, the path of the figure."""
    table: list
    instants_s: np.ndarray
    n_instants_total: int
    points: dict                  # N -> (xi_t (n,), i_av (n,), i_av_law (n,))
    notes: str
    electrical_block: np.ndarray = field(default=None, repr=False)
    wall_s: float = 0.0
    figure: object = None

    def to_dict(self):
        """JSON-ready: the table, the instants and the figure points."""
        return {"table": self.table, "instants_s": np.asarray(self.instants_s).tolist(),
                "n_instants_total": self.n_instants_total, "notes": self.notes, "wall_s": self.wall_s,
                "points": {str(n): [np.asarray(a).tolist() for a in p] for n, p in self.points.items()}}


def resample_polyline(points, values, n):
    """n+1 points equally spaced in arc length along the polyline ``points`` (m+1, 3), with
    ``values`` (m+1, 3) interpolated linearly in arc length."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    t = np.linspace(0.0, s[-1], n + 1)
    p = np.column_stack([np.interp(t, s, points[:, j]) for j in range(3)])
    v = np.column_stack([np.interp(t, s, values[:, j]) for j in range(3)])
    return np.ascontiguousarray(p), np.ascontiguousarray(v)


def directional_spread(t_s, P, V, blocks):
    """(max - min)/|mean| of (v_rel,c x B_c) . u_k with v_rel and B taken at the tether's centre:
    the spread of E_m from the segments' directions alone (the paper's Fig. 6 filter)."""
    fb = blocks[BLK_FORCE]
    c = np.ascontiguousarray(P.mean(axis=0))
    theta = fb[FORCE_GMST0] + fb[FORCE_OMEGA] * t_s
    B = field_eci_T(t_s, c, theta, blocks[BLK_MAGNETIC])
    vr = relative_velocity(c, np.ascontiguousarray(V.mean(axis=0)), fb[FORCE_OMEGA])
    d = np.diff(P, axis=0)
    e = (d / np.linalg.norm(d, axis=1)[:, None]) @ np.cross(vr, B)
    return (e.max() - e.min()) / abs(e.mean()), B, vr


def curved_tether_crosscheck(case="EM1-tape", *, elements=(2, 5, 10, 20, 40), run_elements=40,
                             attitude="lumped_mass", duration_days=1.0, output_step_s=60.0, threshold=1e-4,
                             lorentz_dynamics=False, outdir=None, overrides=(), max_instants=None):
    """The paper's curved-tether cross-check (its Fig. 6) on the flexible tether.

    What is done:
    1. ``case`` (EM1-tape: passive, V_C = R = W_e = 0) runs with the flexible tether
       (``attitude``, ``run_elements`` elements, generalized-alpha at 0.5 s) for ``duration_days``,
       sampled every ``output_step_s``. With ``lorentz_dynamics=False`` (default) the Lorentz
       force is left out of the dynamics (the electrical state is still evaluated): on EM1's
       hardware the 2 km tape with a 15 kg end mass carries ~0.07 N of Lorentz force against
       ~0.1 N of gravity-gradient tension and bows by tens of degrees within minutes (measured:
       1 instant of 145, t = 0, passes the filter in 0.1 days), so only the uncoupled run gives
       a range of xi_t on a nearly straight tether, as the paper's DYNAT runs had.
    2. Instants are kept where the segments' E_m differ by less than ``threshold`` (0.01 %) in
       the paper's sense: the projections of the motional field at the tether's centre on the
       segment directions (``directional_spread``). The full per-segment E_m also carries the
       gradients of B and v_rel along 2 km, ~5e-4, so it never passes 1e-4 on a 2 km tether.
    3. Static evaluation at each kept instant, for each N in ``elements``: the sampled tether
       shape is resampled to N equal segments (arc length, positions and velocities linear) and
       the segment-wise OML solver runs with each segment's own u_k, v_rel,k, B_k and N0_k
       (exact, at the midpoints); its i_av and xi_t = L_b/L*(E_ref, N0_ref) are compared with the
       straight-tether law at the same (E_ref, N0_ref) (the accurate straight solver,
       physics/kernels/oml.oml_accurate). "uniform env" repeats the solve with v_rel, B and N0 of the
       tether's centre on every segment (directions only).
    Returns a CrosscheckResult (table, instants, points); with ``outdir`` it also draws
    ``outdir/curved_tether_fig6.png`` (and .svg), see ``crosscheck_figure``.
    """
    import time

    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.context import build_context
    from edt_exudyn.engine.simulation import initial_state
    from edt_exudyn.physics.kernels.tether_loads import D_EREF, D_IAV, D_LSTAR, D_NREF, D_SIZE, segment_electrics
    from edt_exudyn.engine.flexible_driver import run_flexible

    wall0 = time.perf_counter()
    case, blocks, run = _flexible_run(case, attitude, run_elements, duration_days, output_step_s, lorentz_dynamics,
                                      overrides)
    keep, centre = _straight_instants(run, blocks, threshold, max_instants)
    eb = blocks[BLK_ELECTRICAL]
    points, uniform_dev = {}, {}
    for n in elements:
        xi, iav, law, udev = zip(*(_segment_wise(run, k, n, blocks, centre[k]) for k in keep)) if keep else ((),) * 4
        points[n] = (np.array(xi), np.array(iav), np.array(law))
        uniform_dev[n] = np.array(udev)
    notes = (f"{case.name}: flexible {attitude} run, {run_elements} elements, {duration_days:g} days, "
             f"Lorentz force {'in' if lorentz_dynamics else 'not in'} the dynamics; {len(keep)} of "
             f"{run.time_s.size} instants with directional E_m spread < {threshold:g}")
    result = CrosscheckResult(_deviation_table(points, uniform_dev, elements), run.time_s[keep],
                              int(run.time_s.size), points, notes, electrical_block=np.array(eb),
                              wall_s=time.perf_counter() - wall0)
    if outdir is not None and keep:
        crosscheck_figure(result, outdir)
    return result


def _flexible_run(case, attitude, run_elements, duration_days, output_step_s, lorentz_dynamics, overrides):
    """Step 1 of :func:`curved_tether_crosscheck`: the case, its blocks and the flexible run."""
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.context import build_context
    from edt_exudyn.engine.flexible_driver import run_flexible
    from edt_exudyn.engine.simulation import initial_state

    sets = list(overrides) + [f"tether.attitude={attitude}", f"tether.elements={run_elements}",
                              f"simulation.duration_days={duration_days}", f"simulation.output_step_s={output_step_s}",
                              "simulation.flex_solver=generalized_alpha", "simulation.flex_step_s=0.5",
                              f"perturbations.lorentz={'true' if lorentz_dynamics else 'false'}",
                              "environment.enabled=true"]
    case = load_case(case, sets)
    ctx = build_context(case)
    return case, ctx.blocks, run_flexible(ctx, initial_state(case)).run


def _straight_instants(run, blocks, threshold, max_instants):
    """Step 2: the sample indices whose directional E_m spread is below ``threshold`` (at most
    ``max_instants``, evenly spread), and B, v_rel at the tether's centre at each of them."""
    keep = []
    centre = {}
    for k in range(run.time_s.size):
        spread, B, vr = directional_spread(run.time_s[k], run.positions_m[k], run.velocities_m_s[k], blocks)
        if spread < threshold:
            keep.append(k)
            centre[k] = (B, vr)
    if max_instants is not None and len(keep) > max_instants:
        keep = [keep[i] for i in np.unique(np.linspace(0, len(keep) - 1, max_instants).round().astype(int))]
    return keep, centre


def _segment_wise(run, k, n, blocks, centre, rtol=1e-9):
    """Step 3 at sample ``k`` on ``n`` segments: (xi_t, the segment-wise i_av, the straight law's
    i_av, the uniform-environment solve's deviation from its own straight law)."""
    from edt_exudyn.physics.kernels.tether_loads import D_EREF, D_IAV, D_LSTAR, D_NREF, D_SIZE, segment_electrics

    eb, fb = blocks[BLK_ELECTRICAL], blocks[BLK_FORCE]
    t = run.time_s[k]
    P, V = resample_polyline(run.positions_m[k], run.velocities_m_s[k], n)
    B, N0, vrel = np.empty((n, 3)), np.empty(n), np.empty((n, 3))
    J0, J1, ek, diag = np.empty(n), np.empty(n), np.empty(n), np.zeros(D_SIZE)
    segment_electrics(t, P, V, blocks, rtol, True, math.nan, B, N0, vrel, J0, J1, ek, diag)
    eref, lstar, nref = diag[D_EREF], diag[D_LSTAR], diag[D_NREF]
    law_iav = oml.oml_accurate(eref, nref, eb, rtol)[0]
    # directions only: the centre's v_rel, B and N0 on every segment
    Bc, vc = centre
    c = np.ascontiguousarray(P.mean(axis=0))
    theta = fb[FORCE_GMST0] + fb[FORCE_OMEGA] * t
    lat, lon, h = geodetic_position(c, theta, fb)
    n0c = electron_density_table_m3(t, lat, lon, h, blocks[BLK_IONOSPHERE])
    F, T = np.zeros(3), np.zeros(3)
    u_iav = oml.oml_segments(P, np.ascontiguousarray(np.tile(vc, (n, 1))),
                             np.ascontiguousarray(np.tile(Bc, (n, 1))), np.full(n, n0c), eb, P[0], math.nan,
                             rtol, J0, J1, F, T)[0]
    # its straight law: the centre's E_m along the mean direction and N0
    ebar = float(np.dot(np.cross(vc, Bc), (P[-1] - P[0]) / np.linalg.norm(P[-1] - P[0])))
    return eb[oml.H_LB] / lstar, diag[D_IAV], law_iav, u_iav / oml.oml_accurate(ebar, n0c, eb, rtol)[0] - 1.0


def _deviation_table(points, uniform_dev, elements) -> list:
    """One row per N: the segment-wise i_av's deviations from the straight law and from the finest N."""
    finest = max(elements)
    table = []
    for n in elements:
        xi, iav, law = points[n]
        dev = iav / law - 1.0 if iav.size else np.array([np.nan])
        vs_finest = np.abs(iav / points[finest][1] - 1.0) if iav.size else np.array([np.nan])
        table.append({"N": n, "instants": int(iav.size), "mean_dev": float(np.mean(dev)),
                      "max_abs_dev": float(np.max(np.abs(dev))),
                      "uniform_max_abs_dev": float(np.max(np.abs(uniform_dev[n]))) if iav.size else float("nan"),
                      "mean_abs_dev_vs_finest": float(np.mean(vs_finest))})
    return table


def straight_law_iav(xi_t, blk, rtol=1e-9):
    """i_av of the straight-tether law (V_C = R = W_e = 0 hardware) at each xi_t = L_b/L*."""
    out = []
    for x in np.atleast_1d(xi_t):
        out.append(oml.oml_solve(float(x), 0.0, 1.0, 0.0, 0.0, 0.0, blk[oml.H_MU], blk[oml.H_WRONG], rtol, math.nan)[0])
    return np.array(out)


def crosscheck_figure(result: CrosscheckResult, outdir) -> Path:
    """Draw ``outdir/curved_tether_fig6.png`` (and .svg): i_av of each N against the straight law
    (left) and the relative deviation from it (right). Sets and returns ``result.figure``."""
    from edt_exudyn.engine.plotting import LAW_LABELS, pyplot, save

    plt = pyplot()
    points, blk = result.points, result.electrical_block
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), layout="constrained")
    xs = [p[0] for p in points.values() if p[0].size]
    lo, hi = min(x.min() for x in xs), max(x.max() for x in xs)
    grid = np.geomspace(max(lo * 0.8, 1e-3), hi * 1.2, 200)
    axes[0].plot(grid, straight_law_iav(grid, blk), "k-", lw=1.5, label="straight-tether law (OML, accurate solver)")
    axes[0].plot(grid[grid < 1.0], 0.3 * grid[grid < 1.0] ** 1.5, "k:", lw=1, label=LAW_LABELS["short"])
    axes[0].plot(grid[grid > 4.0], 1.0 - 1.0 / grid[grid > 4.0], "k--", lw=1, label=LAW_LABELS["long"])
    markers = "os^vD"
    for j, (n, (xi, iav, law)) in enumerate(points.items()):
        step = max(1, xi.size // 300)
        axes[0].plot(xi[::step], iav[::step], markers[j % 5], ms=4, mfc="none", label=f"flexible, segment-wise, N = {n}")
        order = np.argsort(xi)
        axes[1].plot(xi[order], (iav / law - 1.0)[order], markers[j % 5], ms=3, label=f"N = {n}")
    axes[0].set_xlabel(r"$\xi_t = L_b / L_*$ (-)")
    axes[0].set_ylabel(r"$i_{av}$ (-)")
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel(r"$\xi_t = L_b / L_*$ (-)")
    axes[1].set_ylabel(r"$i_{av}$ / straight law $- 1$ (-)")
    axes[1].legend(fontsize=7)
    fig.suptitle(result.notes, fontsize=8)
    result.figure = save(fig, Path(outdir) / FIGURE_NAME)
    return result.figure
