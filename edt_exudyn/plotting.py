"""Figures from the files of a run directory (never from solver state): PNG files next to
the time series. The panels follow the paper's figures: orbital elements (Fig. 1),
magnetic field components (Fig. 2), plasma and neutral density (Fig. 3), and, for tether
runs, the current and the force."""
from __future__ import annotations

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


def plot_run(rundir: Path) -> list[Path]:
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
    return out
