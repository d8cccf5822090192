"""The ``edt-exudyn`` command. This is the only place that turns bad input into exit code 2."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import CaseError

DEFAULT_CASE = "PER1"


def _input_errors():
    errs = [CaseError]
    try:
        from .space_weather import SpaceWeatherError
        errs.append(SpaceWeatherError)
    except ImportError:
        pass
    return tuple(errs)


def _progress_bar(total_s, label):
    from tqdm import tqdm
    # delay: no bar at all for runs that finish within a couple of seconds
    bar = tqdm(total=round(total_s / 86400.0, 4), unit="day", desc=label, file=sys.stderr, delay=2.0,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} sim days [{elapsed}<{remaining}]")

    def update(t_s):
        bar.update(round(t_s / 86400.0, 4) - bar.n)
    return bar, update


def cmd_run(args):
    from .case import load_case
    from .simulation import run_case

    case = load_case(args.case or DEFAULT_CASE, args.set or [])
    bar, update = _progress_bar(case["simulation.duration_days"] * 86400.0, case.name)
    try:
        result = run_case(case, progress=update)
    finally:
        bar.close()
    d = result.write(args.outdir)
    s = result.summary
    print(f"{case.name}: {s['stop_reason']} after {s['simulated_days']:.4f} simulated days "
          f"({s['wall_time_s']:.2f} s wall)")
    if s.get("deorbit_days") is not None:
        print(f"deorbit time: {s['deorbit_days']:.3f} days (to {case['simulation.stop_altitude_km']:g} km)")
    print(f"wrote {d / 'timeseries.csv'} and {d / 'summary.json'}")
    if case["tether.enabled"] or case["simulation.stop_altitude_km"] > 0:
        from .plotting import plot_run
        print("wrote " + ", ".join(str(f) for f in plot_run(d)))
    if s["stop_reason"].startswith("interrupted"):
        print("interrupted: the files hold what was computed before Ctrl-C", file=sys.stderr)
        return 130
    return 0 if s["success"] else 1


def cmd_cases(args):
    from .case import load_case, shipped_cases

    for name, path in shipped_cases().items():
        try:
            desc = load_case(path)["case.description"]
        except CaseError as exc:
            desc = f"(invalid: {exc})"
        print(f"{name:12s} {desc}")
    return 0


def cmd_sweep(args):
    from .sweep import parse_vary, run_sweep

    varies = [parse_vary(v) for v in args.vary]
    path = run_sweep(args.case, varies, outdir=args.outdir, base_overrides=args.set or [], jobs=args.jobs,
                     scheduler=args.scheduler)
    print(f"wrote {path}")
    return 0


def cmd_bench(args):
    from .bench import main as bench_main
    return bench_main(args)


def cmd_plot(args):
    from .plotting import plot_run, plot_sweep_map
    dirs = [Path(d) for d in args.rundir]
    for d in dirs:
        if not d.is_dir():
            raise CaseError(d, "", "not a run directory")
    if all((d / "sweep.csv").exists() for d in dirs):
        print(f"wrote {plot_sweep_map(dirs)}")
        return 0
    for d in dirs:
        if not (d / "timeseries.csv").exists():
            raise CaseError(d, "", "holds neither timeseries.csv nor sweep.csv")
        for f in plot_run(d, animate=args.animate):
            print(f"wrote {f}")
    return 0


def build_parser():
    p = argparse.ArgumentParser(prog="edt-exudyn", description="Electrodynamic tether simulator")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a case and write OUTDIR/NAME/timeseries.csv and summary.json")
    r.add_argument("case", nargs="?", help=f"case name (see `edt-exudyn cases`) or TOML path; default {DEFAULT_CASE}")
    r.add_argument("-o", "--outdir", default="results", help="output directory (default results/)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a case key, e.g. orbit.inclination_deg=60")
    r.set_defaults(func=cmd_run)
    sw = sub.add_parser("sweep", help="run a grid of overrides in parallel; writes OUTDIR/NAME/sweep.csv")
    sw.add_argument("case")
    sw.add_argument("--vary", action="append", required=True, metavar="KEY=START:STOP:STEP|V1,V2,...")
    sw.add_argument("--set", action="append", metavar="KEY=VALUE", help="override applied to every run")
    sw.add_argument("--jobs", type=int, default=None, help="local processes (default: all cores)")
    sw.add_argument("--scheduler", default=None, help="Dask scheduler address (needs the [cluster] extra)")
    sw.add_argument("-o", "--outdir", default="results")
    sw.set_defaults(func=cmd_sweep)
    c = sub.add_parser("cases", help="list the shipped cases")
    c.set_defaults(func=cmd_cases)
    b = sub.add_parser("bench", help="measure speeds side by side with baselines")
    b.add_argument("--repeat", type=int, default=3, help="repetitions; medians are reported")
    b.add_argument("--quick", action="store_true", help="shorter spans")
    b.set_defaults(func=cmd_bench)
    pl = sub.add_parser("plot", help="draw the figures of a run directory")
    pl.add_argument("rundir", nargs="+", help="OUTDIR/NAME of a run, or of sweeps (one map panel each)")
    pl.add_argument("--animate", action="store_true", help="flexible tether: also write a GIF of the shape")
    pl.set_defaults(func=cmd_plot)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except _input_errors() as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted before the integration started: nothing was computed", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
