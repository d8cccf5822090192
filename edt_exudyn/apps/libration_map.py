"""The libration-aware deorbit map: deorbit time versus inclination with the tether along the
local vertical (ALV), as a rigid bar free to librate, and as a rigid bar under libration control
(and flexible-tether sweeps, where given), with the fraction of runs whose bar tumbled.

``edt-exudyn plot`` draws it when one of its sweep directories holds runs of a librating
attitude (read from the sweep's sweep.json: its ``--set`` list):

    edt-exudyn sweep PER1 --vary orbit.inclination_deg=0:90:5 -o results/alv
    edt-exudyn sweep PER1 --vary orbit.inclination_deg=0:90:5 --set tether.attitude=rigid_bar -o results/bar
    edt-exudyn sweep PER1 --vary orbit.inclination_deg=0:90:5 --set tether.attitude=rigid_bar \\
        --set electric.control=libration_suppression --set electric.libration_limit_deg=20 -o results/bar_control
    edt-exudyn plot results/alv/PER1 results/bar/PER1 results/bar_control/PER1

A run "tumbled" when its bar passed the horizontal at an output row (summary.json ``tumbled``,
the sweep's ``tumbled`` column; edt_exudyn/physics/rigid_bar.py).
"""
from __future__ import annotations

import json
from pathlib import Path

from edt_exudyn.engine.attitude import ATTITUDES


def librates(attitude: str) -> bool:
    """The attitude model declares a libration state (attitude.AttitudeModel.librates)."""
    model = ATTITUDES.get(attitude)
    return model is not None and model.librates


def sweep_settings(sweep_dir) -> dict:
    """{key: value text} of the sweep's ``--set`` overrides (sweep.json), {} without one."""
    meta = Path(sweep_dir) / "sweep.json"
    if not meta.exists():
        return {}
    out = {}
    for item in json.loads(meta.read_text()).get("set", []):
        key, _, value = item.partition("=")
        out[key.strip()] = value.strip().strip("'\"")
    return out


def sweep_label(sweep_dir) -> tuple[str, str]:
    """(attitude, legend label) of a sweep directory."""
    s = sweep_settings(sweep_dir)
    attitude = s.get("tether.attitude", "alv")
    limit = float(s.get("electric.libration_limit_deg", "0") or 0.0)
    model = ATTITUDES.get(attitude)
    # a compiled librating model (the rigid bar) takes the limit only through libration_suppression
    compiled = model is not None and not model.flexible
    if s.get("electric.control", "standard") != "libration_suppression" and compiled:
        limit = 0.0
    label = (model.label if model is not None else "") or attitude
    if librates(attitude):
        label += f", libration control at {limit:g} deg" if limit > 0 else ", no libration control"
        # a model with a stop event (the rigid bar's tumble) ends there unless told not to
        if model is not None and model.event is not None and s.get("simulation.stop_on_tumble", "true") != "false":
            label += ", run ends if it tumbles"
    return attitude, label


def is_libration_map(sweep_dirs) -> bool:
    return any(librates(sweep_label(d)[0]) for d in sweep_dirs)


def _rows(sweep_dir):
    """(inclination, deorbit days or None, tumbled, simulated days) of the sweep's finished runs."""
    import math
    from edt_exudyn.engine.dataframes import read_sweep
    from edt_exudyn.engine.status import FINISHED_WORDS
    frame = read_sweep(Path(sweep_dir))
    key = next((k for k in frame.columns if k.endswith("inclination_deg")), "orbit.inclination_deg")
    out = []
    for r in frame.to_dict("records"):
        if r.get("status") not in FINISHED_WORDS:        # ok, or stopped: it tumbled (stop_on_tumble)
            continue
        days = float(r["deorbit_days"]) if not math.isnan(float(r["deorbit_days"])) else None
        tumbled = str(r.get("tumbled", "")).lower() == "true"
        out.append((float(r[key]), days, tumbled, float(r["simulated_days"])))
    return sorted(out)


def plot_libration_map(sweep_dirs, out_path=None) -> Path:
    """Deorbit days versus inclination, one curve per sweep (crosses: the days until the bar tumbled), and
    below, the fraction of each sweep's runs that tumbled. Written next to the first sweep as
    libration_map.png (and .svg)."""
    from edt_exudyn.engine.figure_style import pyplot, save

    plt = pyplot()
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(8, 7), sharex=False, gridspec_kw={"height_ratios": [3, 1.2]})
    names, fractions, colors = [], [], []
    for i, d in enumerate(sweep_dirs):
        attitude, label = sweep_label(d)
        rows = _rows(d)
        color = f"C{i}"
        n_tumbled = sum(t for _, _, t, _ in rows)
        tag = f" (tumbled in {n_tumbled} of {len(rows)})" if librates(attitude) else ""
        pts = [(inc, days) for inc, days, _, _ in rows if days is not None]
        if pts:
            ax.plot(*zip(*pts), "o-", color=color, lw=1.2, ms=5, label=label + tag)
        # runs that ended on the tumble: the time it took, as crosses
        ended = [(inc, sim) for inc, days, t, sim in rows if days is None and t]
        if ended:
            ax.plot(*zip(*ended), "x", color=color, ms=7, mew=1.5,
                    label=(label + tag + ": days until it tumbled") if not pts else "days until it tumbled")
        for inc, days, t, _ in rows:
            if days is None and not t:
                ax.axvline(inc, color=color, lw=0.6, ls=":")
        if librates(attitude):
            names.append(label.replace(", ", "\n", 1))
            fractions.append(n_tumbled / len(rows) if rows else 0.0)
            colors.append(color)
    ax.set_yscale("log")
    ax.set_xlabel("inclination (deg)")
    ax.set_ylabel("deorbit time (days)")
    ax.set_title("deorbit time (crosses: time until the bar tumbled; dotted: no deorbit within the duration)")
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi * 10.0)      # room for the legend above the curves
    ax.legend(loc="upper left", fontsize=7)
    bx.barh(range(len(names)), fractions, color=colors)
    bx.set_yticks(range(len(names)))
    bx.set_yticklabels(names, fontsize=8)
    bx.set_xlim(0.0, 1.0)
    bx.set_xlabel("fraction of the runs in which the bar tumbled")
    fig.tight_layout()
    path = Path(out_path) if out_path else Path(sweep_dirs[0]) / "libration_map.png"
    return save(fig, path)
