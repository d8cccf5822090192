"""``OUTDIR/report.html``: the campaign on one self-contained page (figures embedded as data
URIs, no script, no network), one section per case group with the counterparts of the reference
paper's Figs. 1-8, every check with its number, tolerance and verdict, the deorbit-time table,
the model and package versions and the run costs. The figures are drawn from the campaign's
files (plotting.py) into ``<work>/figures`` as PNG and SVG; the page embeds the PNGs.
"""
from __future__ import annotations

import base64
import html
from pathlib import Path

import numpy as np

SECTIONS = {
    "summary": "Summary",
    "ope": "Orbit propagators and environment (OPE 1-10; Figs. 1-3)",
    "em": "Electrical models (EM 1-5; Figs. 4, 5, 7)",
    "energy": "Energy balance",
    "curved-tether": "Curved tether (Fig. 6)",
    "flexible": "Flexible EM1 run",
    "per": "Deorbit performance (PER 1-2; Fig. 8)",
    "libration": "Libration-aware deorbit map (PER1 as a rigid bar; beyond the paper)",
    "tempest": "TeMPEST-C overlays",
    "versions": "Models and versions",
    "costs": "Run costs",
}
MODELS = [
    ("gravity", "Kepler, J2 (1.08262668e-3) or EGM2008 spherical harmonics (OPE9-10, EM, PER: 4x4)"),
    ("frames", "J2000 axes, GMST (IAU-82), UTC taken for UT1, WGS-84 geodetic altitude"),
    ("magnetic field", "IGRF-14 with secular variation (degree 13)"),
    ("plasma", "IRI through PyIRI, driven by the 81-day centred mean F10.7 (166.2), co-rotating"),
    ("neutral density", "NRLMSISE-00 through pymsis, F10.7 130.1, Ap 30 (CelesTrak record of 2000-01-01)"),
    ("electrical", "normalised OML bare-tether equations, certified fast path (0.2 % of the accurate solver); "
                   "wrong polarity: zero current; ions not collected"),
    ("attitude", "tether along the local vertical (ALV) for the point-mass cases; lumped-mass chain on exudyn "
                 "for the flexible run and the curved-tether check"),
]


def _esc(x) -> str:
    return html.escape(str(x))


def _num(x, fmt="{:.4g}") -> str:
    if x is None:
        return "&ndash;"
    if isinstance(x, (int, float, np.floating)):
        return fmt.format(x)
    return _esc(x)


def _img(path: Path, caption: str) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return (f'<figure><img alt="{_esc(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{_esc(caption)}</figcaption></figure>")


def _table(head, rows) -> str:
    h = "".join(f"<th>{_esc(c)}</th>" for c in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    # a table wider than the page scrolls inside its own box (the page itself never does)
    return f"<div class='table'><table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table></div>"


def _verdict(passed) -> str:
    if passed is None:
        return '<span class="na">not evaluated</span>'
    return '<span class="pass">pass</span>' if passed else '<span class="fail">FAIL</span>'


def checks_table(checks) -> str:
    rows = []
    for c in checks:
        rel = "&le;" if c["kind"] == "max" else "&ge;"
        unit = f" {_esc(c['unit'])}" if c.get("unit") else ""
        rows.append([_esc(c["name"]), _num(c["value"], "{:.3e}") + unit, f"{rel} {c['tolerance']:.1e}{unit}",
                     _verdict(c["passed"]), _num(c.get("samples")), _esc(c.get("reference", ""))])
    return _table(["check", "value", "tolerance", "verdict", "samples", "reference"], rows)


# a figure of merit's unit from its name's suffix (longest first); no suffix: dimensionless
METRIC_UNITS = (("_deg_day", "deg/day"), ("_days", "days"), ("_J_kg", "J/kg"), ("_deg", "deg"), ("_N", "N"),
                ("_W", "W"), ("_A", "A"), ("_m", "m"), ("_s", "s"))


def metric_header(key: str) -> str:
    """'final a (m)' for final_a_m: the quantity in words, its unit in parentheses ('1': none)."""
    for suffix, unit in METRIC_UNITS:
        if key.endswith(suffix):
            return f"{key[:-len(suffix)].replace('_', ' ')} ({unit})"
    return f"{key.replace('_', ' ')} (1)"


def _metrics_table(campaign, group) -> str:
    """The group's cases, one row each, one column per figure of merit (a blank where a case has none)."""
    entries = {n: e for n, e in campaign["cases"].items() if e["group"] == group}
    keys = list(dict.fromkeys(k for e in entries.values() for k in e["metrics"]))
    rows = [[_esc(name), _esc(e["status"]), _esc(e.get("stop_reason", e.get("message", "")))]
            + [_num(e["metrics"].get(k), "{:.6g}") for k in keys] for name, e in entries.items()]
    return _table(["case", "status", "stop reason"] + [metric_header(k) for k in keys], rows)


def _ts(work, name):
    from edt_exudyn.engine.outputs import read_run_files
    d = Path(work) / "runs" / name
    return read_run_files(d) if (d / "summary.json").exists() else (None, None)


def _tempest_columns(tables, name, case=None):
    """label -> SI columns of the TeMPEST table of case ``name`` (with derived electrics)."""
    from edt_exudyn.apps.tempest import derive_electrics, read_table
    path = tables.get("runs", {}).get(name) if tables else None
    if path is None:
        return {}
    t = read_table(path)
    cols = dict(t.columns)
    if case is not None:
        cols.update(derive_electrics(t, case))
    return {f"TeMPEST-C ({path.name}; IGRF-95, IRI-90, MSIS-86, no J2)": cols}


def _figures(campaign, work, overlays, map_overrides):
    """Draw the report's figures; returns {section: [(png, caption)]}."""
    from edt_exudyn.physics.energy_balance import energy_and_work
    from edt_exudyn.engine.plotting import (active_mode_figure, current_law_figure, energy_balance_figure, model_label,
                           run_case_of, time_panels, ELEMENT_PANELS, INERTIAL_FIELD_PANELS, DENSITY_PANELS,
                           orbit_period_s, run_series)
    from edt_exudyn.apps.sweep_plots import plot_sweep_map

    work = Path(work)
    fig_dir = work / "figures"
    tempest = (overlays or {}).get("tempest")
    out: dict[str, list] = {k: [] for k in SECTIONS}
    # Figs. 1-3 on OPE9 (the paper's), and on every OPE case TeMPEST ran (the paper: OPE1-2)
    ope_cases = ["OPE9"] + sorted(n for n in (tempest or {}).get("runs", {}) if n.startswith("OPE") and n != "OPE9")
    for name in ope_cases:
        ts, summary = _ts(work, name)
        if ts is None:
            continue
        series = run_series(ts, summary, _tempest_columns(tempest, name))
        period = orbit_period_s(ts["a_m"][0])
        for stem, title, panels, fig in (("elements", "osculating elements", ELEMENT_PANELS, 1),
                                         ("magnetic_field", "geomagnetic field (inertial axes) and E_m", INERTIAL_FIELD_PANELS, 2),
                                         ("densities", "plasma and neutral density", DENSITY_PANELS, 3)):
            png = time_panels(fig_dir / f"{name}_{stem}.png", f"{name}: {title}", series, panels, period_s=period)
            out["ope"].append((png, f"Fig. {fig} counterpart: {name}, {title}"))
    # Figs. 4 and 5: EM1 and EM2, tape and round
    for fig, which in ((4, "EM1"), (5, "EM2")):
        runs = []
        for name in (f"{which}-tape", f"{which}-round"):
            ts, summary = _ts(work, name)
            if ts is not None:
                runs.append((name, ts, summary, _tempest_columns(tempest, name, run_case_of(summary))))
        if runs:
            png = current_law_figure(fig_dir / f"fig{fig}_{which}.png", runs)
            out["em"].append((png, f"Fig. {fig} counterpart: {which}, i_av against L_b/L* with the OML laws"))
    em3 = [(n, *_ts(work, n)) for n in ("EM3-tape", "EM3-round")]
    em3 = [r for r in em3 if r[1] is not None]
    if em3:
        png = current_law_figure(fig_dir / "em3.png", em3)
        out["em"].append((png, "EM3 (series resistor; the paper does not show it): i_av against L_b/L*"))
    em4, em5 = _ts(work, "EM4-round"), _ts(work, "EM5-round")
    if em4[0] is not None or em5[0] is not None:
        png = active_mode_figure(fig_dir / "fig7_active.png", em4 if em4[0] is not None else None,
                                 em5 if em5[0] is not None else None)
        out["em"].append((png, "Fig. 7 counterpart: active mode, EM4 and EM5"))
    ts, summary = _ts(work, "EM1-tape-energy")
    if ts is not None:
        change, work_j, _ = energy_and_work(ts, summary["inputs"]["satellite"]["mass_kg"])
        png = energy_balance_figure(fig_dir / "energy_balance.png", ts, change, work_j, model_label(summary["inputs"]))
        out["energy"].append((png, "EM1-tape with J2 gravity: orbital energy change against the Lorentz work"))
    cc_png = work / "crosscheck" / "curved_tether_fig6.png"
    if cc_png.exists():
        out["curved-tether"].append((cc_png, "Fig. 6 counterpart: segment-wise i_av on the flexible tether"))
    d = work / "runs" / "EM1-tape-flexible"
    if (d / "nodes.npz").exists():
        from edt_exudyn.engine.plotting_flexible import plot_flexible
        for png in plot_flexible(d):
            out["flexible"].append((png, f"flexible EM1-tape: {Path(png).stem.replace('_', ' ')}"))
    maps = [Path(m["sweep"]).parent for m in campaign["maps"].values()]
    if maps:
        over = {}
        if tempest:
            from edt_exudyn.apps.tempest import map_points
            for name, paths in tempest.get("maps", {}).items():
                stop = _ts_stop_altitude(name, map_overrides)
                over[name] = {"TeMPEST-C (IGRF-95, IRI-90, MSIS-86, no J2)": map_points(paths, stop)}
        what = map_quantity(campaign, map_overrides)
        png = plot_sweep_map(maps, fig_dir / "fig8_deorbit_map.png", overlays=over, deorbit_label=f"{what} (days)")
        out["per"].append((png, f"Fig. 8 counterpart: {what} against inclination, PER1 (tape) and PER2 (round)"))
    libration = campaign.get("libration_map") or {}
    if libration and "PER1" in campaign["maps"]:
        from edt_exudyn.apps.libration_map import plot_libration_map
        dirs = [Path(campaign["maps"]["PER1"]["sweep"]).parent] + [Path(r["sweep"]).parent for r in libration.values()]
        png = plot_libration_map(dirs, fig_dir / "libration_map.png")
        out["libration"].append((png, f"PER1: {what} against inclination along the local vertical and as a rigid bar, "
                                      "free and under the libration control, and against the control's limit"))
    return out


def _ts_stop_altitude(name, map_overrides) -> float:
    """Stop altitude (m) of a map: the mode's map override (campaign.MODES), else the case file's."""
    from edt_exudyn.engine.case import load_case
    return load_case(name, list(map_overrides)).simulation.stop_altitude_m


def map_quantity(campaign, map_overrides) -> str:
    """What the maps' runs measured: the deorbit time, or in quick mode the time of the shorter
    drop they ran ('time to a 60 km perigee drop, 565 to 505 km')."""
    if campaign["mode"] != "quick" or not campaign["maps"]:
        return "deorbit time"
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.constants import R_EARTH_M
    case = load_case(next(iter(campaign["maps"])), list(map_overrides))
    perigee_km = (case.orbit.semi_major_axis_m * (1 - case["orbit.eccentricity"]) - R_EARTH_M) / 1e3
    stop_km = case.simulation.stop_altitude_m / 1e3
    return f"time to a {perigee_km - stop_km:.0f} km perigee drop, {perigee_km:.0f} to {stop_km:.0f} km"


def _deorbit_table(campaign, what="deorbit time") -> str:
    names = list(campaign["maps"])
    incs = sorted({r["inclination_deg"] for m in campaign["maps"].values() for r in m["rows"]})
    by = {n: {r["inclination_deg"]: r for r in campaign["maps"][n]["rows"]} for n in names}
    rows = []
    for inc in incs:
        cells = [f"{inc:g}"]
        for n in names:
            r = by[n].get(inc)
            cells.append(_num(r["deorbit_days"], "{:.2f}") if r and r["deorbit_days"] is not None
                         else (_esc(r["status"]) if r else "&ndash;"))
            # the tether's survival over the run (engine/risk.py; campaign.MAP_RISK); older campaigns: none
            survival = r.get("survival_probability") if r else None
            cells.append(_num(survival, "{:.6f}") if survival is not None else "&ndash;")
        rows.append(cells)
    header = ["inclination (deg)"]
    for n in names:
        header += [f"{n}: {what} (days)", f"{n}: tether survival (debris + meteoroids)"]
    return _table(header, rows)


def _libration_section(campaign, what) -> list:
    """The libration-aware map's tables: per inclination, ALV against the free and the controlled
    bar; then the limit trade."""
    libration = campaign.get("libration_map") or {}
    if not libration:
        return ["<p>Not in this campaign.</p>"]

    def cell(r):
        if r is None:
            return "&ndash;"
        if r["deorbit_days"] is not None:
            return _num(r["deorbit_days"], "{:.2f}")
        if r["tumbled"]:
            return f"tumbled after {_num(r['simulated_days'], '{:.2f}')} d"
        return _esc(r["status"])

    alv = {r["inclination_deg"]: r for r in campaign["maps"].get("PER1", {}).get("rows", [])}
    bar = {r["inclination_deg"]: r for r in libration.get("bar", {}).get("rows", [])}
    control = {r["inclination_deg"]: r for r in libration.get("bar_control", {}).get("rows", [])}
    rows = [[f"{inc:g}", cell(alv.get(inc)), cell(bar.get(inc)), cell(control.get(inc)),
             _num(control[inc]["libration_max_deg"], "{:.1f}") if inc in control else "&ndash;"]
            for inc in sorted(set(bar) | set(control))]
    out = ["<p>PER1 with the tether along the local vertical (ALV: no libration, current always on), as a "
           "rigid bar free to librate (a run ends when the bar tumbles), and as a rigid bar under the libration "
           "control (energy_rate_smooth at 20 deg: the current falls as the libration energy grows). "
           f"Days are the {_esc(what)}.</p>",
           _table(["inclination (deg)", "ALV (days)", "rigid bar, free (days)", "rigid bar, control at 20 deg (days)",
                   "controlled bar: largest libration (deg)"], rows)]
    trade = libration.get("trade", {}).get("rows", [])
    if trade:
        limits = sorted({r["libration_limit_deg"] for r in trade})
        by = {(r["inclination_deg"], r["libration_limit_deg"]): r for r in trade}
        incs = sorted({r["inclination_deg"] for r in trade})
        out.append(_table(["inclination (deg)"] + [f"limit {lim:g} deg (days)" for lim in limits],
                          [[f"{inc:g}"] + [cell(by.get((inc, lim))) for lim in limits] for inc in incs]))
    return out


def _comparison(comparison) -> str:
    if comparison is None:
        return "<p>No older campaign given (<code>--against OLD/campaign.json</code> compares with one).</p>"
    if not comparison["flagged"]:
        return f"<p class='pass'>Against the older campaign: {comparison['compared']} figures of merit compared, " \
               "none changed beyond its tolerance.</p>"
    rows = [[_esc(f["case"]), _esc(f["metric"]), _num(f["old"], "{:.8g}"), _num(f["new"], "{:.8g}"), _esc(f["reason"])]
            for f in comparison["flagged"]]
    return (f"<p class='fail'>Against the older campaign: {len(comparison['flagged'])} changes beyond tolerance "
            f"({comparison['compared']} compared).</p>" + _table(["case", "metric", "old", "new", "why"], rows))


STYLE = """body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em;color:#222}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.85em}td,th{border:1px solid #bbb;padding:3px 6px;
text-align:left;vertical-align:top}th{background:#eee}figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:0.85em;color:#555}.pass{color:#176b1d;font-weight:bold}.fail{color:#b00;font-weight:bold}
.na{color:#888}nav a{margin-right:0.8em}section{border-top:2px solid #ccc;margin-top:1.5em}
div.table{overflow-x:auto;max-width:100%}code,td{overflow-wrap:anywhere}"""


def write_report(path, campaign, work, *, map_overrides, overlays=None, comparison=None) -> Path:
    """Draw the figures and write the page; returns its path. ``map_overrides``: the overrides
    the campaign's deorbit maps ran with (campaign.plan), for the overlays' stop altitude."""
    path = Path(path)
    figs = _figures(campaign, work, overlays, map_overrides)
    checks = campaign["checks"]
    by_group: dict[str, list] = {}
    for c in checks:
        by_group.setdefault(c["group"], []).append(c)
    body: dict[str, list] = {k: [] for k in SECTIONS}
    body["summary"] += _summary_section(campaign, comparison)
    body["ope"] += [checks_table(by_group.get("OPE", [])), _metrics_table(campaign, "OPE")]
    body["em"] += [checks_table(by_group.get("EM", [])), _metrics_table(campaign, "EM")]
    body["energy"] += [checks_table(by_group.get("energy", [])), _metrics_table(campaign, "energy")]
    body["curved-tether"] += _curved_tether_section(campaign.get("crosscheck"), by_group.get("crosscheck", []))
    body["flexible"].append(_metrics_table(campaign, "flexible"))
    what = map_quantity(campaign, map_overrides)
    if what != "deorbit time":
        body["per"].append(f"<p>Quick mode: the maps ran to a shorter stop, so the table gives the {_esc(what)}, "
                           "not the deorbit time (the descent to 200 km of the paper's Fig. 8).</p>")
    body["per"] += [_deorbit_table(campaign, what), checks_table(by_group.get("PER", []))]
    body["libration"] += _libration_section(campaign, what)
    body["tempest"] += _tempest_section((overlays or {}).get("tempest"))
    vers = campaign["versions"]
    body["versions"] += [_table(["model", "what"], [[_esc(a), _esc(b)] for a, b in MODELS]),
                         _table(["package", "version"], [[_esc(k), _esc(v)] for k, v in vers.items()]
                                + [["python", _esc(campaign.get("python", ""))]])]
    body["costs"] += _costs_section(campaign)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".html.part")
    tmp.write_text(_page(campaign, body, figs))
    tmp.replace(path)
    return path


def _summary_section(campaign, comparison) -> list:
    """The summary: the mode, the checks' counts, the comparison with a previous campaign, the failed runs."""
    checks = campaign["checks"]
    n_pass = sum(c["passed"] is True for c in checks)
    n_fail = sum(c["passed"] is False for c in checks)
    n_na = sum(c["passed"] is None for c in checks)
    quick_note = (" (shortened spans: read the numbers as a smoke test of the paper's campaign, not as its results)"
                  if campaign["mode"] == "quick" else "")
    out = [
        f"<p>Mode: <b>{_esc(campaign['mode'])}</b>{_esc(quick_note)}; "
        f"created {_esc(campaign['created_utc'])}; wall time {campaign.get('wall_time_s', 0):.0f} s.</p>",
        f"<p>Checks: <span class='pass'>{n_pass} pass</span>, <span class='fail'>{n_fail} fail</span>, "
        f"<span class='na'>{n_na} not evaluated</span> (no samples in the run's range).</p>",
        _comparison(comparison),
    ]
    if campaign.get("failures"):
        out.append(_table(["run", "error"], [[_esc(k), _esc(v)] for k, v in campaign["failures"].items()]))
    return out


def _curved_tether_section(cc, checks) -> list:
    """The curved-tether cross-check's notes, checks and table (crosscheck.curved_tether_crosscheck)."""
    if not cc:
        return ["<p class='fail'>The curved-tether check did not run.</p>"]
    return [f"<p>{_esc(cc['notes'])}</p>", checks_table(checks),
            _table(["N", "instants", "mean(i_av/law - 1)", "max |i_av/law - 1|",
                    "centre's environment: max |.|", "mean |i_av/i_av(N_max) - 1|"],
                   [[r["N"], r["instants"], _num(r["mean_dev"], "{:+.3e}"),
                     _num(r["max_abs_dev"], "{:.3e}"), _num(r["uniform_max_abs_dev"], "{:.3e}"),
                     _num(r["mean_abs_dev_vs_finest"], "{:.3e}")] for r in cc["table"]])]


def _tempest_section(tempest) -> list:
    """The TeMPEST-C tables drawn on the figures, and how to read the differences."""
    if tempest:
        found = [[_esc(n), _esc(p.name)] for n, p in tempest["runs"].items()]
        found += [[_esc(n), _esc(", ".join(f"{i:g} deg" for i in sorted(ps)))] for n, ps in tempest["maps"].items()]
        out = ["<p>TeMPEST-C tables drawn (dashed, or grey markers) on the figures above:</p>",
               _table(["case", "tables"], found)]
    else:
        out = ["<p>No TeMPEST-C runs given (<code>--overlay tempest=DIR</code> draws them).</p>"]
    out.append(
        "<p>Reading the differences: TeMPEST-C uses IGRF-95, IRI-90 and MSIS-86 with fixed solar and magnetic "
        "indices, no J2 or harmonics (Cowell with central gravity), and zero current on wrong polarity; its plasma "
        "and air densities run up to ~30 % above ours (the paper's Sec. 3), so its deorbit times are shorter. "
        "docs/tempest.md has the details.</p>")
    return out


def _costs_section(campaign) -> list:
    """Each run's wall time and simulated days per wall second."""
    costs = campaign["costs"]
    total = sum(c["wall_time_s"] or 0.0 for c in costs)
    return ["<p>One clock: each run's own wall time, from its start to its summary (environment "
            "tables, integration and recording); the rate divides the simulated days by that same time.</p>",
            _table(["run", "run wall time (s)", "simulated days", "simulated days per run wall second"],
                   [[_esc(c["what"]), _num(c["wall_time_s"], "{:.2f}"), _num(c.get("simulated_days"), "{:.3f}"),
                     _num(c.get("sim_days_per_s"), "{:.3g}")] for c in costs]),
            f"<p>Sum of the run wall times: {total:.1f} s (runs in parallel; the campaign's wall time is "
            f"{campaign.get('wall_time_s', 0):.1f} s).</p>"]


def _page(campaign, body, figs) -> str:
    """The HTML page: the head, the navigation, then each section's body and figures."""
    nav = "".join(f'<a href="#{k}">{_esc(v.split(" (")[0])}</a>' for k, v in SECTIONS.items())
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>edt_exudyn cross-verification "
             f"campaign ({_esc(campaign['mode'])})</title><style>{STYLE}</style></head><body>",
             "<h1>edt_exudyn: the cross-verification campaign</h1>",
             "<p>The benchmark cases of Borderes-Motta et al. (2023), <i>Cross-verification and benchmarking analysis "
             "of electrodynamic tether simulators</i>, Acta Astronautica 209, 2023.</p>", f"<nav>{nav}</nav>"]
    for key, title in SECTIONS.items():
        parts.append(f'<section id="{key}"><h2>{_esc(title)}</h2>')
        parts += body[key]
        parts += [_img(p, c) for p, c in figs.get(key, [])]
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)


def expected_sections() -> list[str]:
    """The section ids every report has (the browser test checks them)."""
    return list(SECTIONS)
