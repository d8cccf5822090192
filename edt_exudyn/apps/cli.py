"""The ``edt-exudyn`` command. This is the only place that turns bad input into exit code 2."""
from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
from pathlib import Path

from edt_exudyn.errors import CaseError, Interrupted, WriteError

DEFAULT_CASE = "PER1"


def _input_errors():
    errs: list[type[Exception]] = [CaseError]
    try:
        from edt_exudyn.physics.space_weather import SpaceWeatherError
        errs.append(SpaceWeatherError)
    except ImportError:
        pass
    return tuple(errs)


def cmd_run(args):
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.checkpoint import RunStream, prepare_run_dir
    from edt_exudyn.engine.compilation import announce_compiles, compile_for_run
    from edt_exudyn.interrupt import abandonable, stop_requests
    from edt_exudyn.engine.progress import RunProgress
    from edt_exudyn.engine.simulation import preflight, run_case

    case = load_case(args.case or DEFAULT_CASE, args.set or [])
    preflight(case)
    # before the run's signal handling: here a signal ends the compile at once (128 + its number)
    compile_for_run(case)
    # the output place is checked (and a finished run protected) before anything is computed
    rundir = prepare_run_dir(args.outdir, case.name, force=args.force, resume=args.resume)
    # from here to the last byte written a signal only sets a flag: the run stops at its next
    # chunk and what was computed is written whole, whatever further signals arrive
    with stop_requests() as stop:
        stream = RunStream(rundir, case, case.simulation.checkpoint_every_s, resume=args.resume)
        bar = RunProgress(case)
        if stream.resume_state is not None:     # the bar starts where the resumed run does
            bar(float(stream.resume_state["t"]), stream.resume_state.get("y"))
        try:
            with announce_compiles(bar.write):
                result = run_case(case, progress=bar, stream=stream)
        except BaseException:
            stream.abandon()
            raise
        finally:
            bar.close()
        s = result.summary
        interrupted = s["stop_reason"].startswith("interrupted")
        result.write(args.outdir, timeseries=False)
        stream.finish(keep_checkpoint=interrupted)
        if interrupted or stop:
            _saved.append(True)
        timeseries = stream.path
    print(f"{case.name}: {s['stop_reason']} after {s['simulated_days']:.4f} simulated days "
          f"({s['wall_time_s']:.2f} s wall)")
    if s.get("deorbit_days") is not None:
        print(f"deorbit time: {s['deorbit_days']:.3f} days (to {case.simulation.stop_altitude_m / 1e3:g} km)")
    if s.get("survival_probability") is not None:
        print(f"tether survival: {s['survival_probability']:.6g} ({s['cuts_expected']:.4g} cuts expected, "
              f"{s['flux_model']})")
    print(f"wrote {timeseries} and {rundir / 'summary.json'}")
    if interrupted or stop:
        resumable = (rundir / "checkpoint.npz").exists()
        print(f"interrupted ({stop.signal_name}): the files hold what was computed"
              + (" (the run had finished)" if not interrupted else "; `--resume` continues the run" if resumable
                 else "; --force starts it again"), file=sys.stderr)
        return stop.exit_code
    if case.tether.enabled or case.simulation.stop_altitude_m > 0:
        from edt_exudyn.engine.plotting import plot_run
        try:
            with stop_requests(), abandonable():
                figures = plot_run(rundir)
        except KeyboardInterrupt as exc:
            print("interrupted while drawing the figures: the data files are complete", file=sys.stderr)
            return _signal_exit_code(exc)
        print("wrote " + ", ".join(str(f) for f in figures))
    return 0 if s["success"] else 1


def cmd_cache(args):
    from edt_exudyn.physics import cache

    if args.clear:
        n, freed, kept = cache.clear()
        print(f"removed {n} table files ({freed / 1e6:.1f} MB) from {cache.cache_dir()}"
              + (f"; kept {kept} in use by a running process" if kept else ""))
        return 0
    print(cache.report())
    return 0


def cmd_cases(args):
    from edt_exudyn.engine.case import load_case, shipped_cases

    for name, path in shipped_cases().items():
        try:
            desc = load_case(path)["case.description"]
        except CaseError as exc:
            desc = f"(invalid: {exc})"
        print(f"{name:12s} {desc}")
    return 0


def cmd_show(args):
    from edt_exudyn import __version__
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.case_toml import dumps

    name = args.case or DEFAULT_CASE
    case = load_case(name, args.set or [])
    command = " ".join(["edt-exudyn show", name, *(f"--set {o}" for o in args.set or [])])
    header = (f"{case.name}, resolved by edt-exudyn {__version__} from {case.path}\n`{command}`\n"
              "every key, defaults included (the model files' values too): `edt-exudyn run FILE` runs it unchanged")
    sys.stdout.write(dumps(case.values, header))
    return 0


def _key_rows(sections):
    from edt_exudyn.engine.case import unit_of
    from edt_exudyn.engine.case_toml import value
    rows = []
    for section, keys in sections:
        for key, spec in keys.items():
            kind = spec.type.__name__ if isinstance(spec.type, type) else "|".join(t.__name__ for t in spec.type)
            default = "(unset)" if spec.default is None else value(spec.default)
            accepts = getattr(spec.check, "description", "") if spec.check is not None else ""
            rows.append((f"{section}.{key}", unit_of(key) or "-", kind, default, accepts or "-", spec.help))
    return rows


def cmd_keys(args):
    from edt_exudyn.engine.case import schema

    keys_of, what = schema(), args.section
    if what is None:
        sections = list(keys_of.items())
    elif what in keys_of:
        sections = [(what, keys_of[what])]
    elif "." in what and what.split(".", 1)[1] in keys_of.get(what.split(".", 1)[0], {}):
        section, key = what.split(".", 1)
        sections = [(section, {key: keys_of[section][key]})]
    else:
        raise CaseError("keys", what, f"unknown section (known: {', '.join(keys_of)}; or SECTION.KEY)")
    head = ("KEY", "UNIT", "TYPE", "DEFAULT", "RANGE", "HELP")
    rows = _key_rows(sections)
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head) - 1)]

    def line(r):
        return "  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[-1]
    out = [line(head).rstrip()]
    previous = None
    for r in rows:
        section = r[0].split(".", 1)[0]
        if previous is not None and section != previous:
            out.append("")
        previous = section
        out.append(line(r).rstrip())
    print("\n".join(out))
    return 0


def cmd_sweep(args):
    from edt_exudyn.apps.sweep import parse_vary, run_sweep

    varies = [parse_vary(v) for v in args.vary]
    path = run_sweep(args.case, varies, outdir=args.outdir, base_overrides=args.set or [], jobs=args.jobs,
                     scheduler=args.scheduler)
    print(f"wrote {path}")
    return 0


def cmd_montecarlo(args):
    from edt_exudyn.apps.montecarlo import montecarlo

    path = montecarlo(args.case, samples=args.samples, seed=args.seed, vary=args.vary or (), overrides=args.set or [],
                      outdir=args.outdir, jobs=args.jobs, scheduler=args.scheduler)
    summary = json.loads(path.read_text())
    if "map" in summary:
        for point in summary["map"]:
            at = ", ".join(f"{k}={point[k]}" for k in summary["vary"])
            print(f"{at}: {_percentiles_line(point)}")
        print(f"wrote {path.parent / 'montecarlo.csv'}, {path}" +
              (" and montecarlo_map.png" if len(summary["vary"]) == 1 else ""))
        return 0
    print(_percentiles_line(summary))
    print(f"wrote {path.parent / 'montecarlo.csv'}, {path} and the figures montecarlo_cdf.png, montecarlo_tornado.png")
    return 0


def _percentiles_line(summary) -> str:
    d = summary["deorbit_days"]

    def show(name):
        v, (lo, hi) = d[name]["value"], d[name]["ci95"]
        if v is None:
            return f"{name} beyond the span"
        return f"{name} {v:.4g} d (95 % CI {lo:.4g}-{hi:.4g})" if lo is not None and hi is not None else f"{name} {v:.4g} d"
    return (f"{summary['finished']} samples finished ({summary['failed']} failed, "
            f"{summary['not_deorbited']} not deorbited within the span): "
            f"{', '.join(show(n) for n in ('p05', 'median', 'p95'))}")


def cmd_bench(args):
    from edt_exudyn.apps.bench import SECTION_TITLES, main as bench_main
    if args.repeat < 1:
        raise CaseError("--repeat", str(args.repeat), "must be a whole number >= 1")
    for only in args.only or []:
        if not any(only.lower() in title.lower() for title in SECTION_TITLES):
            raise CaseError("--only", only, f"matches no section (sections: {'; '.join(SECTION_TITLES)})")
    return bench_main(args)


def cmd_plot(args):
    from edt_exudyn.engine.outputs import find_timeseries
    from edt_exudyn.engine.plotting import plot_run, run_overlay
    from edt_exudyn.apps.sweep_plots import plot_sweep_map
    dirs = [Path(d) for d in args.rundir]
    against = [Path(d) for d in args.against or []]
    for d in dirs + against:
        if not d.is_dir():
            raise CaseError(d, "", "not a run directory")
    for d in against:
        if find_timeseries(d) is None or not (d / "summary.json").exists():
            raise CaseError(d, "--against", "holds no finished run (timeseries and summary.json)")
    overlays = {k: v for d in against for k, v in run_overlay(d).items()}
    if all((d / "sweep.csv").exists() for d in dirs):
        print(f"wrote {plot_sweep_map(dirs)}")
        return 0
    for d in dirs:
        if find_timeseries(d) is None:
            raise CaseError(d, "", "holds neither a time series (timeseries.csv, .parquet) nor sweep.csv")
        baselines = {}
        for kind in args.baseline or []:
            from edt_exudyn.apps.baseline import baseline_run
            label, data = baseline_run(d, kind)
            baselines[label] = data
        for f in plot_run(d, animate=args.animate, overlays=overlays, baselines=baselines):
            print(f"wrote {f}")
    return 0


def cmd_campaign(args):
    from edt_exudyn.apps.campaign import run_campaign
    if args.jobs is not None and args.jobs < 1:
        raise CaseError("--jobs", str(args.jobs), "must be a whole number >= 1")
    if Path(args.outdir).exists() and not Path(args.outdir).is_dir():
        raise CaseError(args.outdir, "-o", "is a file, not a directory")

    overlays = {}
    for spec in args.overlay or []:
        kind, sep, directory = spec.partition("=")
        if not sep or not directory:
            raise CaseError("--overlay", spec, "expected SIMULATOR=DIR, e.g. tempest=runs/tempest")
        overlays[kind] = directory
    campaign, report, comparison = run_campaign(args.outdir, quick=args.quick, jobs=args.jobs, scheduler=args.scheduler,
                                                overlays=overlays, against=args.against)
    failed = [c["name"] for c in campaign["checks"] if c["passed"] is False]
    print(f"checks: {sum(c['passed'] is True for c in campaign['checks'])} pass, {len(failed)} fail, "
          f"{sum(c['passed'] is None for c in campaign['checks'])} not evaluated")
    for name in failed:
        print(f"  FAIL {name}")
    print(f"wrote {report} and {Path(args.outdir) / 'campaign.json'}")
    if comparison is not None:
        for f in comparison["flagged"]:
            print(f"CHANGED {f['case']} {f['metric']}: {f['old']} -> {f['new']} ({f['reason']})")
        print(f"against {args.against}: {len(comparison['flagged'])} changes beyond tolerance "
              f"({comparison['compared']} figures of merit compared)")
    return 1 if failed or campaign["failures"] or (comparison and comparison["flagged"]) else 0


def cmd_space_weather(args):
    import numpy as np

    from edt_exudyn.physics import space_weather as spw
    from edt_exudyn.engine.case import _parse_epoch, julian_date
    if not args.days > 0 or not np.isfinite(args.days):
        raise CaseError("DAYS", str(args.days), "must be a number of days > 0")
    jd0 = julian_date(_parse_epoch("EPOCH", args.epoch))
    try:
        sw = spw.from_celestrak_csv(args.file) if args.file else spw.shipped_record()
        sw.check_covers(jd0, jd0 + args.days)
    except spw.SpaceWeatherError as exc:
        raise CaseError(args.file or "environment.space_weather", args.epoch, str(exc)) from None
    print(f"space weather from {sw.path}")
    print(f"{'date (UTC)':10s} {'F10.7 prev-day sfu':>18s} {'F10.7 81-day sfu':>16s} {'Ap':>5s}  ap 3-hourly (00-03 UT first)  source")
    for day in range(int(spw.day_number(jd0)), int(spw.day_number(jd0 + args.days - 1e-9)) + 1):
        v = sw.at(day + spw.JD_UNIX_EPOCH)
        source = spw.SOURCES[int(sw.source[day - sw.first_day])]
        print(f"{spw._day_str(day):10s} {v.f107_daily_sfu:18.1f} {v.f107_81day_sfu:16.1f} {v.ap_daily:5.0f}  "
              f"{' '.join(f'{a:3.0f}' for a in v.ap_3h or ())}  {source}")
    return 0


def cmd_stability(args):
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.apps.stability import parse_values, write_stability
    inclinations = parse_values(args.inclination, "--inclination")
    currents = parse_values(args.current, "--current")
    if any(not 0.0 <= i <= 180.0 for i in inclinations):
        raise CaseError("--inclination", args.inclination, "inclinations lie in [0, 180] deg")
    if any(c < 0.0 for c in currents):
        raise CaseError("--current", args.current, "currents are >= 0 A")
    if not 0.0 <= args.centroid_fraction <= 1.0:
        raise CaseError("--centroid-fraction", str(args.centroid_fraction), "is a fraction of the tether, in [0, 1]")
    spec, overrides = args.case or DEFAULT_CASE, args.set or []
    outdir = Path(args.outdir) / load_case(spec, overrides).name
    print(f"{'incl deg':>8s} {'current A':>9s} {'max|mu|':>10s} {'growth/orbit':>12s} {'e-fold days':>11s}", flush=True)

    def print_row(r):
        print(f"{r['inclination_deg']:8.1f} {r['current_A']:9.3g} {r['max_multiplier']:10.6f} "
              f"{r['growth_per_orbit']:12.3e} {r['e_folding_days']:11.3g}", flush=True)
    # a signal raises KeyboardInterrupt at once here (_outside_runs): write_stability keeps the rows solved
    table, figure, rows = write_stability(spec, overrides, inclinations, currents, outdir, args.forcing,
                                          args.centroid_fraction, on_row=print_row)
    print(f"wrote {table} and {figure}")
    return 0


def _add_grid_options(parser, what: str):
    """The options a sweep and a Monte Carlo share: their overrides, where they run, where they write."""
    parser.add_argument("--set", action="append", metavar="KEY=VALUE", help=f"override applied to every {what}")
    parser.add_argument("--jobs", type=int, default=None, help="local processes (default: all cores)")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler address (needs the [cluster] extra)")
    parser.add_argument("-o", "--outdir", default="results")


def _add_analysis_commands(sub):
    """The parsers of `space-weather` and `stability` (build_parser)."""
    swp = sub.add_parser("space-weather", help="print the space-weather indices a run would use, day by day "
                                               "(the shipped CelesTrak record and its predictions, or a file)")
    swp.add_argument("epoch", metavar="EPOCH", help="UTC start, ISO 8601 (e.g. 2027-01-01T00:00:00Z)")
    swp.add_argument("days", metavar="DAYS", nargs="?", type=float, default=1.0, help="days to print (default 1)")
    swp.add_argument("--file", default=None, help="a CelesTrak-format CSV instead of the shipped record")
    swp.set_defaults(func=cmd_space_weather)
    st = sub.add_parser("stability", help="rigid-bar libration: Floquet multipliers and growth rate against "
                                          "inclination and current; writes OUTDIR/NAME/stability.csv and .png")
    st.add_argument("case", nargs="?", help=f"case name or TOML path; default {DEFAULT_CASE}")
    st.add_argument("--inclination", default="0:90:15", metavar="START:STOP:STEP|V1,V2,...",
                    help="orbit inclinations, deg (default 0:90:15)")
    st.add_argument("--current", default="0.1,0.3,1", metavar="V1,V2,...",
                    help="reference: emitter current caps (electric.control = current_limit); dipole: mean "
                         "currents, A (default 0.1,0.3,1)")
    st.add_argument("--forcing", choices=("reference", "dipole"), default="reference",
                    help="reference: one orbit of the case's own field, plasma and OML current; dipole: an "
                         "aligned dipole and a fixed current (default reference)")
    st.add_argument("--centroid-fraction", type=float, default=0.5,
                    help="dipole forcing: the current's centroid from the emitter, fraction of L (0.5: uniform)")
    st.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a case key, as for `run`")
    st.add_argument("-o", "--outdir", default="results", help="output directory (default results/)")
    st.set_defaults(func=cmd_stability)


def build_parser():
    from edt_exudyn import __version__
    p = argparse.ArgumentParser(prog="edt-exudyn", description="Electrodynamic tether simulator")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    r = sub.add_parser("run", help="run a case and write OUTDIR/NAME/timeseries.csv and summary.json")
    r.add_argument("case", nargs="?", help=f"case name (see `edt-exudyn cases`) or TOML path; default {DEFAULT_CASE}")
    r.add_argument("-o", "--outdir", default="results", help="output directory (default results/)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a case key, e.g. orbit.inclination_deg=60")
    how = r.add_mutually_exclusive_group()
    how.add_argument("--force", action="store_true", help="replace a run already in OUTDIR/NAME")
    how.add_argument("--resume", action="store_true", help="continue the run in OUTDIR/NAME from its last checkpoint")
    r.set_defaults(func=cmd_run)
    sw = sub.add_parser("sweep", help="run a grid of overrides in parallel; writes OUTDIR/NAME/sweep.csv")
    sw.add_argument("case")
    sw.add_argument("--vary", action="append", required=True, metavar="KEY=START:STOP:STEP|V1,V2,...")
    _add_grid_options(sw, "run")
    sw.set_defaults(func=cmd_sweep)
    mc = sub.add_parser("montecarlo", help="the deorbit time as a distribution: draws of the case's [montecarlo] "
                                           "distributions and the environment's model errors, on the sweep engine; "
                                           "writes OUTDIR/NAME/montecarlo.csv, montecarlo.json and figures")
    mc.add_argument("case")
    mc.add_argument("--samples", type=int, required=True, help="number of samples (a larger N with the same seed "
                                                               "keeps the samples already run)")
    mc.add_argument("--seed", type=int, default=0, help="the draws depend on the seed and the sample index only "
                                                       "(default 0)")
    mc.add_argument("--vary", action="append", metavar="KEY=START:STOP:STEP|V1,V2,...",
                    help="the Monte Carlo at every point of a grid, as for `sweep` (e.g. orbit.inclination_deg=0:90:15): "
                         "percentiles per point and, over one key, montecarlo_map.png (median, 5-95 %% band)")
    _add_grid_options(mc, "sample")
    mc.set_defaults(func=cmd_montecarlo)
    ca = sub.add_parser("cache", help="show the environment-table cache ($EDT_EXUDYN_CACHE, capped at "
                                      "$EDT_EXUDYN_CACHE_MB, default 1024 MB); --clear empties it")
    ca.add_argument("--clear", action="store_true", help="delete every table file not in use")
    ca.set_defaults(func=cmd_cache)
    c = sub.add_parser("cases", help="list the shipped cases")
    c.set_defaults(func=cmd_cases)
    sh = sub.add_parser("show", help="print the resolved case as TOML, every key with defaults; `run FILE` takes it back")
    sh.add_argument("case", nargs="?", help=f"case name or TOML path; default {DEFAULT_CASE}")
    sh.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a case key, as for `run`")
    sh.set_defaults(func=cmd_show)
    k = sub.add_parser("keys", help="list the case keys: unit, default, range and help")
    k.add_argument("section", nargs="?", metavar="SECTION", help="only this section (e.g. orbit) or SECTION.KEY")
    k.set_defaults(func=cmd_keys)
    b = sub.add_parser("bench", help="measure speeds side by side with baselines")
    b.add_argument("--repeat", type=int, default=3, help="repetitions; medians are reported")
    b.add_argument("--quick", action="store_true", help="shorter spans")
    b.add_argument("--only", action="append", metavar="SECTION",
                   help="run only the sections whose title holds SECTION (e.g. deorbit, 'cold start'); repeatable")
    b.add_argument("--against", metavar="REV",
                   help="instead: the engine's speed against another revision (a git revision of this checkout or a "
                        "source directory), OPE1, OPE9, PER1, EM1-tape, the rigid bar and the 20-element chain as an "
                        "interleaved A/B in alternating processes, --repeat rounds")
    b.set_defaults(func=cmd_bench)
    pl = sub.add_parser("plot", help="draw the figures of a run directory")
    pl.add_argument("rundir", nargs="+", help="OUTDIR/NAME of a run, or of sweeps (one map panel each)")
    pl.add_argument("--animate", action="store_true", help="flexible tether: also write a GIF of the shape")
    pl.add_argument("--against", action="append", metavar="RUNDIR",
                    help="draw another run of the same case (e.g. the ALV run) dashed on the time-series figures; repeatable")
    pl.add_argument("--baseline", action="append", choices=["drag"],
                    help="drag: run (or reuse) the case without the Lorentz force beside the run and draw it, "
                         "with the deorbit-time gain")
    pl.set_defaults(func=cmd_plot)
    _add_analysis_commands(sub)
    cp = sub.add_parser("campaign", help="run every benchmark case of the paper; writes OUTDIR/report.html and campaign.json")
    cp.add_argument("-o", "--outdir", default="results/campaign", help="output directory (default results/campaign/)")
    cp.add_argument("--quick", action="store_true", help="shortened spans: the whole campaign in a few minutes")
    cp.add_argument("--jobs", type=int, default=None, help="local processes (default: all cores)")
    cp.add_argument("--scheduler", default=None, help="Dask scheduler address (needs the [cluster] extra)")
    cp.add_argument("--against", default=None, metavar="OLD/campaign.json",
                    help="flag figures of merit that changed beyond their tolerances (exit 1)")
    cp.add_argument("--overlay", action="append", metavar="tempest=DIR", help="draw TeMPEST-C tables of DIR on the figures")
    cp.set_defaults(func=cmd_campaign)
    return p


def _signal_exit_code(exc) -> int:
    name = exc.args[0] if exc.args and str(exc.args[0]).startswith("SIG") else "SIGINT"
    return 128 + int(getattr(signal, name, signal.SIGINT))


# set once a run's files are written: from then on a signal cannot lose anything and is ignored
_saved: list = []


def _outside_runs(signum, _frame):
    # outside the run loops SIGINT and SIGTERM alike end the command at once (the loops' own
    # handlers, interrupt.stop_requests, take over inside them)
    if not _saved:
        from edt_exudyn.interrupt import raise_interrupt
        raise_interrupt(signum, _frame)


def _stdout_gone() -> int:
    """The reader of stdout went away (``edt-exudyn cases | head -1``): the rest of the output
    goes nowhere, so that Python's flush at exit has no BrokenPipeError to print, and the
    command ends as a SIGPIPE would end it (128 + 13)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass
    return 128 + int(getattr(signal, "SIGPIPE", 13))


def _end_now(code: int):
    """End the program a signal stopped, now. Its files are written and closed by here; Python's
    own teardown (finalising PyIRI's, numba's and exudyn's modules) took 3-5 s at load 9-11 after
    the "interrupted" line (docs/performance.md), so the signal would wait for it. What the exit
    handlers do that matters is done first: the cache's pins released, the streams flushed."""
    cache = sys.modules.get("edt_exudyn.physics.cache")
    if cache is not None:
        cache._unpin_all()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


SIGNAL_EXIT_CODES = tuple(128 + int(s) for s in (signal.SIGINT, signal.SIGTERM))


def main(argv=None):
    try:
        code = _main(argv)
        sys.stdout.flush()          # a reader that went away is met here, not at the interpreter's exit
        if argv is None and code in SIGNAL_EXIT_CODES:
            _end_now(code)          # the program, not a caller's cli.main([...]): it ends within the second
        return code
    except BrokenPipeError:
        return _stdout_gone()
    except SystemExit:              # argparse: --help, --version and usage errors print, then exit
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            raise SystemExit(_stdout_gone()) from None
        raise


def _main(argv):
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:        # a bare `edt-exudyn`: what it can do
        parser.print_help()
        return 0
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _outside_runs)
    try:
        from edt_exudyn.physics.cache import cap_bytes
        cap_bytes()                 # the environment's settings are input too: checked before any work
        return args.func(args)
    except _input_errors() as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except WriteError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except Interrupted as exc:
        print(f"interrupted ({exc.signal_name}): {exc}", file=sys.stderr)
        return 128 + int(getattr(signal, exc.signal_name, signal.SIGINT))
    except KeyboardInterrupt as exc:
        print("interrupted before the integration started: nothing was computed", file=sys.stderr)
        return _signal_exit_code(exc)
    finally:
        if _saved:
            # Python's finalisation puts the default handlers back: a further signal while the
            # interpreter shuts down would then kill it with a signal instead of the exit code
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, signal.SIG_IGN)


if __name__ == "__main__":
    sys.exit(main())
