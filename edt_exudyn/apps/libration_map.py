"""The libration-aware deorbit map: deorbit time versus inclination with the tether along the
local vertical (ALV), as a rigid bar free to librate, and as a rigid bar under libration control
(and flexible-tether sweeps, where given), with the fraction of runs whose bar tumbled.

``edt-exudyn plot`` draws it when one of its sweep directories holds runs of a librating
attitude (read from the sweep's sweep.json: its ``--set`` list):

    edt-exudyn sweep PER1 --vary orbit.inclination_deg=0:90:5 -o results/alv
    edt-exudyn sweep PER1 --vary orbit.inclination_deg=0:90:5 --set tether.attitude=rigid_bar -o results/bar
    edt-exudyn sweep PER1 --vary orbit.inclination_deg=0:90:5 --set tether.attitude=rigid_bar \\
        --set electric.libration_limit_deg=20 -o results/bar_control
    edt-exudyn sweep PER1 --vary orbit.inclination_deg=0,45,90 --vary electric.libration_limit_deg=10,20,30,40 \\
        --set tether.attitude=rigid_bar -o results/trade
    edt-exudyn plot results/alv/PER1 results/bar/PER1 results/bar_control/PER1 results/trade/PER1

A run "tumbled" when its bar passed the horizontal at an output row (summary.json ``tumbled``,
the sweep's ``tumbled`` column; edt_exudyn/physics/rigid_bar.py).
"""
from __future__ import annotations

import textwrap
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
    from edt_exudyn.engine.outputs import read_sweep_record
    for item in read_sweep_record(meta)["set"]:
        key, _, value = item.partition("=")
        out[key.strip()] = value.strip().strip("'\"")
    return out


def sweep_label(sweep_dir) -> tuple[str, str]:
    """(attitude, legend label) of a sweep directory."""
    s = sweep_settings(sweep_dir)
    attitude = s.get("tether.attitude", "alv")
    limit = float(s.get("electric.libration_limit_deg", "0") or 0.0)
    model = ATTITUDES.get(attitude)
    label = (model.label if model is not None else "") or attitude
    if librates(attitude):
        # the same control keys on every librating model (docs/models.md, "Libration control")
        law = s.get("electric.libration_law", "energy_rate_smooth")
        label += f", libration control ({law}) at {limit:g} deg" if limit > 0 else ", no libration control"
        # a model with a stop event (the rigid bar's tumble) ends there unless told not to
        if model is not None and model.event is not None and s.get("simulation.stop_on_tumble", "true") != "false":
            label += ", run ends if it tumbles"
    return attitude, label


def _is_flexible(attitude: str) -> bool:
    model = ATTITUDES.get(attitude)
    return model is not None and model.flexible


def _flexible_settings(sweep_dir) -> str:
    """The settings every flexible figure names: element count, lateral damping, frame and step, as
    the sweep's case resolves them (its file and ``--set`` overrides: a default is the case's or the
    schema's, e.g. the centre-of-mass frame since issue 23, not a guess here)."""
    case = _sweep_case(sweep_dir)
    if case is None:
        return "(its case file is gone: settings unknown)"
    sim, tether = case.simulation, case.tether
    step = float(sim.flex_step_s or 0.0)
    if step <= 0.0 and sim.flex_frame == "com_relative" and sim.flex_solver == "generalized_alpha":
        # the frame's rule for the base case (its output step may shorten it further)
        from edt_exudyn.engine.flexible_driver import frame_step_choice
        from edt_exudyn.physics.orbit import orbit_state
        from edt_exudyn.physics.tether.model import tether_model
        step = frame_step_choice(case, tether_model(case), orbit_state(case))[0]
    step_text = f"{step:.3g} s" if step > 0 else "default"
    frame = "centre-of-mass" if sim.flex_frame == "com_relative" else sim.flex_frame
    return f"({tether.elements} elements, lateral damping {tether.lateral_damping_ratio:g}, {frame} frame, {step_text} step)"


def _sweep_case(sweep_dir):
    """The sweep's base case with its ``--set`` overrides (sweep.json), None if it cannot be loaded."""
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.outputs import read_sweep_record
    from edt_exudyn.errors import CaseError
    record = read_sweep_record(Path(sweep_dir) / "sweep.json")
    source = record.get("case_file")
    source = source if source and Path(source).exists() else record["case"]
    try:
        return load_case(source, list(record["set"]))
    except (CaseError, OSError):
        return None


def is_libration_map(sweep_dirs) -> bool:
    return any(librates(sweep_label(d)[0]) for d in sweep_dirs)


LIMIT_KEY = "electric.libration_limit_deg"


def varies_limit(sweep_dir) -> bool:
    """The sweep varies the libration control's limit (it is drawn as the limit trade panel)."""
    meta = Path(sweep_dir) / "sweep.json"
    if not meta.exists():
        return False
    from edt_exudyn.engine.outputs import read_sweep_record
    return LIMIT_KEY in read_sweep_record(meta)["vary"]


def _rows(sweep_dir, by=None):
    """(inclination, deorbit days or None, tumbled, simulated days) of the sweep's finished runs;
    with ``by`` (a varied key), {value of by: those rows}."""
    import math
    from edt_exudyn.engine.dataframes import read_sweep
    from edt_exudyn.engine.status import FINISHED_WORDS
    frame = read_sweep(Path(sweep_dir))
    key = next((k for k in frame.columns if k.endswith("inclination_deg")), "orbit.inclination_deg")
    out: dict = {}
    for r in frame.to_dict("records"):
        if r.get("status") not in FINISHED_WORDS:        # ok, or stopped: it tumbled (stop_on_tumble)
            continue
        days = float(r["deorbit_days"]) if not math.isnan(float(r["deorbit_days"])) else None
        tumbled = str(r.get("tumbled", "")).lower() == "true"
        out.setdefault(float(r[by]) if by else None, []).append(
            (float(r[key]), days, tumbled, float(r["simulated_days"])))
    if by is None:
        return sorted(out.get(None, []))
    return {value: sorted(rows) for value, rows in sorted(out.items())}


def _limit_trade_panel(ax, sweep_dirs):
    """Deorbit days against the libration limit, one line per inclination of each trade sweep
    (crosses: the days until the bar tumbled)."""
    for i, d in enumerate(sweep_dirs):
        attitude = sweep_label(d)[0]
        model = ATTITUDES.get(attitude)
        law = sweep_settings(d).get("electric.libration_law", "energy_rate_smooth")
        label = f"{(model.label if model is not None else '') or attitude}, libration control ({law})"
        by_limit = _rows(d, by=LIMIT_KEY)
        inclinations = sorted({inc for rows in by_limit.values() for inc, *_ in rows})
        for j, inc in enumerate(inclinations):
            color = f"C{(4 + i * 3 + j) % 10}"         # past the map panel's C0-C3
            done = [(limit, days) for limit, rows in by_limit.items() for r_inc, days, _, _ in rows
                    if r_inc == inc and days is not None]
            cut = [(limit, sim) for limit, rows in by_limit.items() for r_inc, days, t, sim in rows
                   if r_inc == inc and days is None and t]
            if done:
                ax.plot(*zip(*done), "o-", color=color, ms=5, label=f"{inc:g} deg")
            if cut:
                ax.plot(*zip(*cut), "x", color=color, ms=7, mew=1.5, label=f"{inc:g} deg: days until it tumbled")
        ax.set_title(f"{label}: deorbit time against the limit (one line per inclination)", fontsize=9)
    ax.set_yscale("log")
    ax.set_xlabel("libration limit, electric.libration_limit_deg (deg)")
    ax.set_ylabel("deorbit time (days)")
    ax.legend(fontsize=7, ncol=2)


def plot_libration_map(sweep_dirs, out_path=None) -> Path:
    """:func:`libration_map_figure` saved next to the first sweep as libration_map.png (and .svg)."""
    from edt_exudyn.engine.figure_style import save
    fig, first = libration_map_figure(sweep_dirs)
    return save(fig, Path(out_path) if out_path else Path(first) / "libration_map.png")


def libration_map_figure(sweep_dirs):
    """Deorbit days versus inclination, one curve per sweep (crosses: the days until the bar tumbled), and
    below, the fraction of each sweep's runs that tumbled; a sweep that also varies the libration
    limit (electric.libration_limit_deg) is drawn in a third panel instead, deorbit days against
    the limit, one line per inclination. Returns (figure, the first sweep directory)."""
    from edt_exudyn.engine.figure_style import pyplot

    plt = pyplot()
    trades = [d for d in sweep_dirs if varies_limit(d)]
    maps = [d for d in sweep_dirs if d not in trades]
    fig, axes = plt.subplots(2 + bool(trades), 1, figsize=(8, 7 + 3.5 * bool(trades)), sharex=False,
                             gridspec_kw={"height_ratios": [3, 1.2] + [2.6] * bool(trades)})
    ax, bx = axes[0], axes[1]
    if trades:
        _limit_trade_panel(axes[2], trades)
    names, fractions, colors = [], [], []
    for i, d in enumerate(maps):
        attitude, label = sweep_label(d)
        rows = _rows(d)
        color = f"C{i}"
        n_tumbled = sum(t for _, _, t, _ in rows)
        tag = f" (tumbled in {n_tumbled} of {len(rows)})" if librates(attitude) else ""
        pts = [(inc, days) for inc, days, _, _ in rows if days is not None]
        spot = _is_flexible(attitude)
        if spot:        # flexible spot checks: a few runs, their own markers, no line; no tumble stop
            tag = "\n" + _flexible_settings(d)
        if pts:
            ax.plot(*zip(*pts), "*" if spot else "o-", color=color, lw=1.2, ms=12 if spot else 5, label=label + tag)
        # runs that ended on the tumble: the time it took, as crosses
        ended = [(inc, sim) for inc, days, t, sim in rows if days is None and t]
        if ended:
            ax.plot(*zip(*ended), "x", color=color, ms=7, mew=1.5,
                    label=(label + tag + ": days until it tumbled") if not pts else "days until it tumbled")
        for inc, days, t, _ in rows:
            if days is None and not t:
                ax.axvline(inc, color=color, lw=0.6, ls=":")
        if librates(attitude) and not spot:
            names.append(textwrap.fill(label, 30))     # a long label would squeeze the panels sideways
            fractions.append(n_tumbled / len(rows) if rows else 0.0)
            colors.append(color)
    ax.set_yscale("log")
    ax.set_xlabel("inclination (deg)")
    ax.set_ylabel("deorbit time (days)")
    ax.set_title("deorbit time (crosses: time until the bar tumbled; dotted: no deorbit within the duration)")
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi * 10.0)      # room for the legend above the curves
    if ax.get_lines():
        ax.legend(loc="upper left", fontsize=7)
    bx.barh(range(len(names)), fractions, color=colors)
    bx.set_yticks(range(len(names)))
    bx.set_yticklabels(names, fontsize=8)
    bx.set_xlim(0.0, 1.0)
    bx.set_xlabel("fraction of the runs in which the bar tumbled")
    fig.tight_layout()
    return fig, (maps or trades)[0]
