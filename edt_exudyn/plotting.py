"""Figures from the files of a run directory (never from solver state): PNG files next to
the time series. The panels follow the paper's figures: orbital elements (Fig. 1),
magnetic field components (Fig. 2), plasma and neutral density (Fig. 3), and, for tether
runs, the current and the force."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .outputs import read_timeseries


def _figure(nrows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(nrows, 1, figsize=(8, 2.2 * nrows + 0.8), sharex=True, squeeze=False)
    return plt, fig, axes[:, 0]


def _panels(path, title, t_days, panels):
    plt, fig, axes = _figure(len(panels))
    for ax, (label, curves, logy) in zip(axes, panels):
        for y, name in curves:
            ax.plot(t_days, y, lw=0.8, label=name)
        ax.set_ylabel(label)
        if logy:
            ax.set_yscale("log")
        if len(curves) > 1:
            ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time since epoch (days)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


class _Inputs:
    """The resolved case values of a summary.json, read like a Case (``x["tether.length_m"]``)."""

    def __init__(self, values):
        self.values = values

    def __getitem__(self, dotted):
        section, key = dotted.split(".", 1)
        return self.values[section][key]


# the paper's Fig. 7 filters EM2 on these phi_C values (+- 0.01)
PHI_C_FILTERS = {"tape": (-0.60, -1.20), "round": (-0.05, -0.20)}


def _law_curve(inputs, phi_c, xi):
    """i_av of the accurate solver along xi_t at fixed phi_C (E_m fixed, N0 and V_C chosen)."""
    from dataclasses import replace

    from .electrical import solve_straight
    from .environment import electrical_hardware, tether_geometry

    geom, hw = tether_geometry(inputs), electrical_hardware(inputs)
    em = 0.1
    out = []
    for x in xi:
        lstar = geom.L_b_m / x
        n0 = np.sqrt(em * geom.lstar_coefficient ** 3 / lstar ** 3)
        out.append(solve_straight(em, n0, replace(hw, V_C_V=phi_c * em * lstar), geom).i_av)
    return np.array(out)


def plot_current_laws(rundir: Path, ts: dict, inputs) -> Path:
    """i_av versus L_b/L* from the run with the analytic laws (paper Figs. 4-5), and for a run
    with an emitter drop the phi_C-filtered samples with the solver's curves (Fig. 7)."""
    plt, fig, axes = _figure(1)
    ax = axes[0]
    xi, iav, phic = ts["xi_t"], ts["i_av"], ts["phi_c"]
    ok = np.isfinite(xi) & np.isfinite(iav) & (xi > 0)
    ax.semilogx(xi[ok], iav[ok], ".", ms=2, alpha=0.4, label="run")
    grid = np.logspace(np.log10(max(xi[ok].min(), 1e-3)), np.log10(xi[ok].max()), 60) if ok.any() else np.logspace(-1, 1, 60)
    ax.semilogx(grid, 0.3 * grid ** 1.5, "k--", lw=1, label="0.3 xi_t^1.5 (xi_t << 1)")
    ax.semilogx(grid[grid >= 1.5], 1 - 1 / grid[grid >= 1.5], "k:", lw=1, label="1 - 1/xi_t (exact for xi_t >= 4)")
    vc = inputs["electric.emitter_drop_V"]
    if vc != 0.0 and inputs["electric.mode"] == "passive":
        for target in PHI_C_FILTERS[inputs["tether.cross_section"]]:
            sel = ok & (np.abs(phic - target) <= 0.01)
            line = ax.semilogx(xi[sel], iav[sel], "o", ms=3, label=f"run, phi_C = {target:+.2f} +- 0.01")
            ax.semilogx(grid, _law_curve(inputs, target, grid), "-", lw=1, color=line[0].get_color(),
                        label=f"OML solver, phi_C = {target:+.2f}")
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("xi_t = L_b / L*")
    ax.set_ylabel("i_av")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.suptitle(f"{rundir.name}: normalised mean current")
    fig.tight_layout()
    path = rundir / "current_vs_xi.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_run(rundir: Path, *, animate=False) -> list[Path]:
    rundir = Path(rundir)
    ts = read_timeseries(rundir / "timeseries.csv")
    t = ts["t_s"] / 86400.0
    name = rundir.name
    out = [_panels(rundir / "elements.png", f"{name}: osculating elements", t, [
        ("a (km)", [(ts["a_m"] / 1e3, "a")], False),
        ("e", [(ts["e"], "e")], False),
        ("i (deg)", [(ts["inc_deg"], "i")], False),
        ("altitude (km)", [(ts["alt_m"] / 1e3, "alt")], False),
    ])]
    if "Bx_T" in ts:
        out.append(_panels(rundir / "magnetic_field.png", f"{name}: geomagnetic field, inertial frame", t, [
            ("B_x (uT)", [(ts["Bx_T"] * 1e6, "Bx")], False),
            ("B_y (uT)", [(ts["By_T"] * 1e6, "By")], False),
            ("B_z (uT)", [(ts["Bz_T"] * 1e6, "Bz")], False),
            ("E_m (V/km)", [(ts["Em_V_m"] * 1e3, "Em")], False),
        ]))
    if "ne_m3" in ts:
        out.append(_panels(rundir / "densities.png", f"{name}: plasma and neutral density", t, [
            ("N0 (m^-3)", [(ts["ne_m3"], "N0")], True),
            ("rho (kg m^-3)", [(ts["rho_kg_m3"], "rho")], True),
        ]))
    if "I_C_A" in ts:
        out.append(_panels(rundir / "tether.png", f"{name}: altitude, tether current and Lorentz force", t, [
            ("altitude (km)", [(ts["alt_m"] / 1e3, "alt")], False),
            ("i_av", [(ts["i_av"], "i_av")], False),
            ("I_C (A)", [(ts["I_C_A"], "I_C")], False),
            ("|F| (mN)", [(np.sqrt(ts["Fx_N"]**2 + ts["Fy_N"]**2 + ts["Fz_N"]**2) * 1e3, "|F|")], False),
        ]))
        summary = json.loads((rundir / "summary.json").read_text())
        out.append(plot_current_laws(rundir, ts, _Inputs(summary["inputs"])))
    if (rundir / "nodes.npz").exists():
        from .tether.plots import plot_flexible
        out += plot_flexible(rundir, animate=animate)
    return out


def plot_sweep_map(sweep_dirs, out_path=None) -> Path:
    """Deorbit time versus inclination (the paper's Fig. 8) from one or more sweep.csv files
    (e.g. PER1 tape and PER2 round on one page, one panel each)."""
    import csv

    sweep_dirs = [Path(d) for d in sweep_dirs]
    plt, fig, axes = _figure(len(sweep_dirs))
    for ax, d in zip(axes, sweep_dirs):
        with open(d / "sweep.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        key = next(k for k in rows[0] if k.endswith("inclination_deg")) if rows else "orbit.inclination_deg"
        pts = sorted((float(r[key]), float(r["deorbit_days"])) for r in rows if r["status"] == "ok" and r["deorbit_days"])
        open_rows = sorted(float(r[key]) for r in rows if r["status"] == "ok" and not r["deorbit_days"])
        if pts:
            ax.plot(*zip(*pts), "o-", label=f"{d.name} (edt_exudyn)")
        for inc in open_rows:
            ax.axvline(inc, color="0.8", lw=0.8)
        ax.set_ylabel("deorbit time (days)")
        ax.set_yscale("log")
        ax.set_title(d.name + (" (grey: no deorbit within the duration)" if open_rows else ""), fontsize=9)
        ax.grid(alpha=0.3)
        if pts:
            ax.legend(fontsize=8)
    axes[-1].set_xlabel("inclination (deg)")
    fig.tight_layout()
    path = Path(out_path) if out_path else sweep_dirs[0] / "deorbit_map.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
