"""The reference paper's cross-verification campaign in one command (``edt-exudyn campaign``).

Every shipped benchmark case runs (OPE1-10; EM1-3 tape and round, EM4-5; the PER1 and PER2
deorbit maps; a flexible EM1 run; the curved-tether check of Fig. 6), in parallel on local
processes or a Dask cluster; what is already on disk is not run again. The analytic checks are
computed from the written files, each with its number, tolerance and verdict; the figures of
merit go to ``OUTDIR/campaign.json`` (compared with an older one by ``--against``) and the whole
campaign to one self-contained page, ``OUTDIR/report.html`` (report.py).

Layout: ``OUTDIR/<quick|full>/runs/<JOB>/`` (timeseries.csv, summary.json, job.json),
``OUTDIR/<quick|full>/maps/<PER1|PER2>/sweep.csv`` (sweep.py), ``OUTDIR/<quick|full>/crosscheck/``
and ``OUTDIR/<quick|full>/figures/``. A job is done when its job.json matches the job (case and
overrides) and its summary.json is there; a map row is done when sweep.py says so.

Checks and their references (docs: README "Campaign"; the laws are those of the paper and of
first-order perturbation theory):
- Kepler (OPE1-2): the orbit against Kepler's equation, a and e constant, the mean motion
  sqrt(mu/a^3).
- J2 (OPE3-8; OPE9-10 with 4x4 harmonics, J2 alone, so with a looser tolerance): the secular
  rates dRAAN/dt = -3/2 n J2 (R/p)^2 cos i and dargp/dt = 3/4 n J2 (R/p)^2 (5 cos^2 i - 1)
  (Vallado, Fundamentals of Astrodynamics, eq. 9-41), fitted with the short-period terms
  removed; the exact conservation of the zonal energy and polar angular momentum.
- OML (EM): i_av = 1 - 1/xi_t (exact for xi_t >= 4 with V_C = R = W_e = 0) and 0.3 xi_t^1.5
  (xi_t << 1), the paper's eqs. (4)-(5); every EM case against the accurate shooting solver
  (electrical.solve_straight) re-run at the samples' E_m and N0.
- Energy balance: the work of the Lorentz force against the change of the orbital energy on an
  EM1 run with J2 gravity (a zonal field conserves v^2/2 - U), and F . v <= 0 (passive mode).
- Curved tether (Fig. 6): i_av converges as N grows and meets the straight law.
- Deorbit maps: the deorbit time grows with inclination (the motional field and the useful
  force drop as the orbit tilts away from the magnetic equator).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from edt_exudyn import constants as C
from edt_exudyn.physics.energy_balance import energy_and_work, positions_velocities, zonal_energy
from edt_exudyn.errors import CaseError, Interrupted
from edt_exudyn.engine.outputs import read_run_files

FORMAT_VERSION = 1
OPE = [f"OPE{k}" for k in range(1, 11)]
EM = ["EM1-tape", "EM1-round", "EM2-tape", "EM2-round", "EM3-tape", "EM3-round", "EM4-round", "EM5-round"]
MAPS = ("PER1", "PER2")

# per mode: durations and resolutions (full: the paper's; quick: a few minutes on 2 cores)
MODES = {
    "full": {
        "ope": [], "em": [],
        "energy": ["simulation.duration_days=0.25", "simulation.output_step_s=10"],
        # short: a flexible run is slow (docs/performance.md, "Flexible tether"), hours, not days
        "flexible": ["tether.elements=10", "simulation.duration_days=0.05", "electric.libration_limit_deg=10"],
        "map_inclinations": "0:90:5", "map": [],
        "crosscheck": {"duration_days": 0.1, "run_elements": 20, "elements": (2, 5, 10, 20, 40),
                       "max_instants": 60},
        "libration": {"inclinations": "0:90:5", "trade_inclinations": "0,45,90", "trade_limits": "10,20,30,40"},
    },
    "quick": {
        "ope": ["simulation.duration_days=1"],
        "em": ["simulation.duration_days=0.25"],
        "energy": ["simulation.duration_days=0.05", "simulation.output_step_s=10"],
        "flexible": ["tether.elements=4", "simulation.duration_days=0.004", "simulation.output_step_s=30",
                     "electric.libration_limit_deg=10"],
        # a drop of 60 km of perigee (565 -> 505 km) instead of the descent to 200 km, up to 60 deg
        # (the environment tables span the whole duration: a short one keeps a cold start short)
        "map_inclinations": "0:60:20", "map": ["simulation.stop_altitude_km=505", "simulation.duration_days=25",
                                               "simulation.output_step_s=3600"],
        "crosscheck": {"duration_days": 0.01, "run_elements": 10, "elements": (2, 5, 10, 20, 40),
                       "max_instants": 4},
        # two inclinations and one more limit at 60 deg: the map's machinery in five short rigid-bar runs
        "libration": {"inclinations": "0,60", "trade_inclinations": "60", "trade_limits": "30"},
    },
}
FLEXIBLE_BASE = ["tether.attitude=lumped_mass", "simulation.flex_solver=generalized_alpha",
                 "simulation.flex_step_s=0.5"]
ENERGY_BASE = ["perturbations.gravity=j2", "perturbations.drag=false"]
# the deorbit maps also integrate the tether's debris and meteoroid cuts (engine/risk.py): the
# report's survival column; the dynamics, and so the deorbit times, are untouched by it
MAP_RISK = ["risk.flux_model=nasa91+grun1985"]
# the libration-aware deorbit map (beyond the paper; apps/libration_map.py): PER1 as a rigid bar
# free to librate and under the libration control at 20 deg, and the control's limit traded at a
# few inclinations, drawn with the PER1 ALV map; same overrides as the maps
LIBRATION_CASE = "PER1"
LIBRATION_SWEEPS = {
    "bar": ["tether.attitude=rigid_bar"],
    "bar_control": ["tether.attitude=rigid_bar", "electric.libration_limit_deg=20"],
    "trade": ["tether.attitude=rigid_bar"],
}

# regression tolerances of the figures of merit, by the metric's name ending (campaign.json)
TOLERANCES = {
    "_days": {"rel": 1e-3},
    "_deg_day": {"rel": 1e-4, "abs": 1e-9},
    "_m": {"rel": 1e-8, "abs": 1e-3},
    "_N": {"rel": 1e-3, "abs": 1e-9},
    "_J_kg": {"rel": 1e-3, "abs": 1e-6},
    "i_av": {"rel": 1e-3, "abs": 1e-6},
    "": {"rel": 1e-6, "abs": 1e-9},
}


def tolerance_of(metric: str) -> dict:
    for suffix, tol in TOLERANCES.items():
        if suffix and metric.endswith(suffix):
            return tol
    return TOLERANCES[""]


@dataclass(frozen=True)
class Job:
    """One run of the campaign: ``case`` with ``overrides`` into runs/``name``."""
    name: str
    case: str
    overrides: tuple
    group: str


def plan(quick: bool):
    """(jobs, map overrides, map inclinations, crosscheck options) of a mode."""
    m = MODES["quick" if quick else "full"]
    jobs = [Job(n, n, tuple(m["ope"]), "OPE") for n in OPE]
    jobs += [Job(n, n, tuple(m["em"]), "EM") for n in EM]
    jobs.append(Job("EM1-tape-energy", "EM1-tape", tuple(ENERGY_BASE + m["energy"]), "energy"))
    jobs.append(Job("EM1-tape-flexible", "EM1-tape", tuple(FLEXIBLE_BASE + m["flexible"]), "flexible"))
    return jobs, MAP_RISK + m["map"], m["map_inclinations"], m["crosscheck"]


def libration_grids(quick: bool) -> dict:
    """{sweep label: its --vary list} of the libration-aware map of a mode."""
    from edt_exudyn.apps.sweep import parse_vary
    spec = MODES["quick" if quick else "full"]["libration"]
    inclinations = parse_vary(f"orbit.inclination_deg={spec['inclinations']}")
    return {"bar": [inclinations], "bar_control": [inclinations],
            "trade": [parse_vary(f"orbit.inclination_deg={spec['trade_inclinations']}"),
                      parse_vary(f"electric.libration_limit_deg={spec['trade_limits']}")]}


def _run_libration_maps(work, quick, map_overrides, jobs, scheduler, bar, log) -> dict:
    """Run the libration-aware map's sweeps into work/libration/<label>; {label: sweep.csv}."""
    from edt_exudyn.apps.sweep import run_sweep
    files = {}
    # quick: five runs of a few seconds, in this process (a sweep's worker processes take ~10 s to
    # start and load the bar's kernels, longer than the runs)
    jobs, scheduler = (1, None) if quick else (jobs, scheduler)
    for label, varies in libration_grids(quick).items():
        files[label] = run_sweep(LIBRATION_CASE, varies, outdir=work / "libration" / label,
                                 base_overrides=list(map_overrides) + LIBRATION_SWEEPS[label],
                                 jobs=jobs, scheduler=scheduler, progress=bar.update)
        log(f"  libration map, {label}: {files[label]}")
    return files


# ---- running --------------------------------------------------------------------------------
def run_job(job: Job) -> dict:
    """Run one job (module level: shipped to worker processes or Dask workers); returns the
    Result's columns, summary and arrays (plain data: a Case does not pickle)."""
    from edt_exudyn.engine.simulation import run_case

    result = run_case(_job_case(job))
    return {"columns": result.columns, "summary": result.summary, "arrays": result.arrays}


def _job_case(job: Job):
    from edt_exudyn.engine.case import load_case
    return replace(load_case(job.case, list(job.overrides)), name=job.name)


def run_crosscheck(options: dict):
    from edt_exudyn.apps.crosscheck import curved_tether_crosscheck
    return curved_tether_crosscheck(**options)


def _call(task):
    kind, payload = task
    try:
        return kind, payload, (run_job(payload) if kind == "job" else run_crosscheck(payload)), None
    except Exception as exc:  # a failed job is reported, it does not end the campaign
        return kind, payload, None, f"{type(exc).__name__}: {exc}"


def _execute(tasks, jobs=None, scheduler=None):
    """Yield ``_call(task)`` as tasks finish: local spawned processes, or a Dask cluster."""
    if not tasks:
        return
    if scheduler:
        from dask.distributed import Client, as_completed
        client = scheduler if not isinstance(scheduler, str) else Client(scheduler)
        try:
            for fut in as_completed([client.submit(_call, t, pure=False) for t in tasks]):
                yield fut.result()
        finally:
            if isinstance(scheduler, str):
                client.close()
        return
    workers = min(jobs or os.cpu_count() or 1, len(tasks))
    if workers == 1:
        for t in tasks:
            yield _call(t)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from multiprocessing import get_context

    from edt_exudyn.apps.sweep import _worker_init
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_worker_init,
                               initargs=(os.getpid(),))
    try:
        for fut in as_completed([pool.submit(_call, t) for t in tasks]):
            yield fut.result()
    except BaseException:
        # interrupted: end the running workers now (their jobs run again next time)
        for process in list(getattr(pool, "_processes", {}).values()):
            process.kill()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _compile_kernels(tasks, write):
    """Compile (or find compiled) here the kernels of every kind of run among the tasks (attitude
    model, integrator, environment), before the worker processes start: after a kernel change
    each of them would otherwise compile the same kernels at the same time, silently."""
    from edt_exudyn.engine.compilation import compile_for_run
    seen = set()
    for kind, payload in tasks:
        if kind != "job":
            continue
        case = _job_case(payload)
        sort = (case.tether.attitude, case.simulation.integrator, case.needs_environment)
        if sort not in seen:
            seen.add(sort)
            compile_for_run(case, write=write)


def _campaign_bar(total, done, mode):
    import sys
    from tqdm.auto import tqdm
    return tqdm(total=total, initial=done, unit="run", desc=f"campaign ({mode})", file=sys.stderr,
                bar_format="{desc}: {n}/{total} runs |{bar}| [{elapsed}<{remaining}]")


def _through(bar, log):
    """``log`` that keeps the bar below the lines when it prints to the terminal."""
    if log is not print:
        return log
    return lambda text: bar.write(str(text))


def _job_done(d: Path, job: Job) -> bool:
    from edt_exudyn.engine.outputs import find_timeseries
    try:
        return json.loads((d / "job.json").read_text()) == json.loads(json.dumps(asdict(job))) and (d / "summary.json").exists() \
            and find_timeseries(d) is not None
    except (OSError, ValueError):
        return False


def _crosscheck_done(cc_file: Path, cc_options) -> bool:
    """The curved-tether check was run with these options (a damaged crosscheck.json, like a
    damaged job.json, is work to do again)."""
    try:
        record = json.loads(cc_file.read_text())
    except (OSError, ValueError):
        return False
    return isinstance(record, dict) and record.get("options") == _jsonable(cc_options) \
        and isinstance(record.get("table"), list)


def _write_job(runs: Path, job: Job, data: dict):
    from edt_exudyn.engine.simulation import Result

    d = runs / job.name
    if d.exists():
        shutil.rmtree(d)              # a stale run of another job definition
    data["summary"]["case"] = job.name
    Result(_job_case(job), data["columns"], data["summary"], data["arrays"]).write(runs)
    (d / "job.json").write_text(json.dumps(asdict(job), indent=2) + "\n")
    return d


def run_campaign(outdir="results/campaign", *, quick=False, jobs=None, scheduler=None, overlays=None,
                 against=None, log=print):
    """Run (or complete) the campaign; write campaign.json and report.html. Returns
    (campaign dict, report path, comparison or None)."""
    from edt_exudyn.apps.sweep import parse_vary, run_sweep

    wall0 = time.perf_counter()
    outdir = Path(outdir)
    old = load_campaign(against) if against else None
    mode = "quick" if quick else "full"
    if old is not None and old.get("mode") != mode:
        raise CaseError(against, "mode", f"holds a {old.get('mode')} campaign; this one is {mode}")
    overlay_runs = _overlays(overlays or {})
    work = outdir / mode
    runs = work / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    job_list, map_overrides, map_inclinations, cc_options = plan(quick)
    tasks = [("job", j) for j in job_list if not _job_done(runs / j.name, j)]
    cc_dir = work / "crosscheck"
    cc_file = cc_dir / "crosscheck.json"
    cc_done = _crosscheck_done(cc_file, cc_options)
    if not cc_done:
        tasks.insert(0, ("crosscheck", cc_options))
    # longest first, so the pool does not end on one long job
    order = {"crosscheck": 0, "flexible": 1, "energy": 3, "EM": 2, "OPE": 4}
    tasks.sort(key=lambda t: order["crosscheck" if t[0] == "crosscheck" else t[1].group])
    skipped = len(job_list) + 1 - len(tasks)
    map_vary = parse_vary(f"orbit.inclination_deg={map_inclinations}")
    # one bar from the first second: every run and map point, those already done counted at once
    n_libration = sum(math.prod(len(v[1]) for v in varies) for varies in libration_grids(quick).values())
    bar = _campaign_bar(len(job_list) + 1 + len(MAPS) * len(map_vary[1]) + n_libration, skipped, mode)
    log = _through(bar, log)
    log(f"campaign ({mode}): {len(tasks)} runs to do, {skipped} already done, in {outdir}")
    failures: dict = {}
    try:
        try:
            if tasks and not scheduler:
                _compile_kernels(tasks, bar.write)
            _run_tasks(tasks, jobs, scheduler, runs, cc_dir, cc_file, cc_options, failures, log, bar)
        except KeyboardInterrupt as exc:
            name = exc.args[0] if exc.args and str(exc.args[0]).startswith("SIG") else "SIGINT"
            raise Interrupted(name, f"the finished runs are in {work}; the same command continues") from None
        map_files = {}
        for name in MAPS:
            map_files[name] = run_sweep(name, [map_vary], outdir=work / "maps", base_overrides=list(map_overrides),
                                        jobs=jobs, scheduler=scheduler, progress=bar.update)
            log(f"  {name} map: {map_files[name]}")
        libration_files = _run_libration_maps(work, quick, map_overrides, jobs, scheduler, bar, log)
    finally:
        bar.close()
    campaign = evaluate(work, job_list, map_files, mode=mode, failures=failures, libration_files=libration_files)
    campaign["wall_time_s"] = time.perf_counter() - wall0
    comparison = compare(old, campaign) if old is not None else None
    from edt_exudyn.apps.report import write_report
    report = write_report(outdir / "report.html", campaign, work, map_overrides=map_overrides, overlays=overlay_runs,
                          comparison=comparison)
    (outdir / "campaign.json").write_text(json.dumps(_jsonable(campaign), indent=2) + "\n")
    return campaign, report, comparison


def _run_tasks(tasks, jobs, scheduler, runs, cc_dir, cc_file, cc_options, failures, log, bar):
    """Run the tasks, writing each result as it arrives (so an interrupted campaign keeps them)."""
    for kind, payload, result, error in _execute(tasks, jobs, scheduler):
        bar.update(1)
        name = "curved-tether check" if kind == "crosscheck" else payload.name
        if error:
            failures[name] = error
            log(f"  {name}: FAILED: {error}")
            continue
        if kind == "crosscheck":
            cc_dir.mkdir(parents=True, exist_ok=True)
            from edt_exudyn.apps.crosscheck import crosscheck_figure
            if result.points and any(p[0].size for p in result.points.values()):
                crosscheck_figure(result, cc_dir)
            cc_file.write_text(json.dumps(_jsonable({"options": cc_options, **result.to_dict()}), indent=2) + "\n")
            log(f"  {name}: done ({result.wall_s:.1f} s)")
        else:
            _write_job(runs, payload, result)
            log(f"  {name}: {result['summary']['stop_reason']} ({result['summary']['wall_time_s']:.1f} s)")


def _overlays(spec: dict) -> dict:
    """``{"tempest": DIR}`` -> the TeMPEST tables found there (tempest.find_runs)."""
    out = {}
    for kind, directory in spec.items():
        if kind != "tempest":
            raise CaseError("--overlay", kind, "unknown simulator (known: tempest)")
        from edt_exudyn.engine.case import shipped_cases
        from edt_exudyn.apps.tempest import find_runs
        from edt_exudyn.apps.tempest import read_table
        found = find_runs(directory, list(shipped_cases()))
        if not found["runs"] and not found["maps"]:
            raise CaseError(directory, "--overlay", "no TeMPEST tables named after a case (e.g. OPE1.out, PER2_i60.out)")
        for path in [*found["runs"].values(), *(p for m in found["maps"].values() for p in m.values())]:
            read_table(path)         # checked now, before any run, not when the report draws it
        out[kind] = found
    return out


# ---- evaluation -------------------------------------------------------------------------------
def _check(name, group, value, tolerance, *, kind="max", reference="", unit="", n=None):
    """A check row: passed when value <= tolerance (kind "max") or value >= tolerance ("min")."""
    if value is None or not math.isfinite(value):
        passed = None
    else:
        passed = bool(value <= tolerance) if kind == "max" else bool(value >= tolerance)
    return {"name": name, "group": group, "value": value, "tolerance": tolerance, "kind": kind,
            "passed": passed, "reference": reference, "unit": unit, "samples": n}


def mean_anomaly(ta_rad, e):
    E = 2.0 * np.arctan2(np.sqrt(1.0 - e) * np.sin(ta_rad / 2.0), np.sqrt(1.0 + e) * np.cos(ta_rad / 2.0))
    return np.unwrap(E - e * np.sin(E))


def secular_slope(ts, y, circular):
    """Mean drift rate of ``y`` per second, the short-period terms fitted out with harmonics of
    the argument of latitude u and, on an eccentric orbit, the true anomaly f."""
    t = ts["t_s"]
    f = np.radians(ts["ta_deg"])
    u = f + np.unwrap(np.radians(ts["argp_deg"]))
    angles = (u, 2 * u, 3 * u) if circular else \
        (u, 2 * u, 3 * u, f, 2 * f, 3 * f, 2 * u + f, 2 * u - f, 2 * u + 2 * f)
    cols = [np.ones_like(t), t] + [g(a) for a in angles for g in (np.sin, np.cos)]
    return float(np.linalg.lstsq(np.column_stack(cols), y, rcond=None)[0][1])


def j2_rates(ts, inc_rad):
    """First-order J2 secular rates (rad/s) of RAAN and argp at the run's mean a and e."""
    a, e = ts["a_m"].mean(), ts["e"].mean()
    n = math.sqrt(C.MU_EARTH_M3_S2 / a ** 3)
    k = n * C.J2_EGM96 * (C.R_EARTH_M / (a * (1 - e * e))) ** 2
    return -1.5 * k * math.cos(inc_rad), 0.75 * k * (5 * math.cos(inc_rad) ** 2 - 1), k


def ope_checks(name, ts, summary, quick):
    """(checks, metrics) of an OPE run."""
    inputs = summary["inputs"]
    gravity = inputs["perturbations"]["gravity"]
    inc = math.radians(inputs["orbit"]["inclination_deg"])
    e0 = inputs["orbit"]["eccentricity"]
    circular = e0 == 0.0
    checks: list = []
    metrics: dict = {}
    raan_rate = secular_slope(ts, np.unwrap(np.radians(ts["raan_deg"])), circular)
    argp_rate = secular_slope(ts, np.unwrap(np.radians(ts["argp_deg"])), circular)
    metrics.update(final_a_m=float(ts["a_m"][-1]), final_e=float(ts["e"][-1]), final_inc_deg=float(ts["inc_deg"][-1]),
                   raan_rate_deg_day=math.degrees(raan_rate) * 86400)
    if not circular:          # on e = 0 the perigee is undefined: its "rate" is noise, not a figure of merit
        metrics["argp_rate_deg_day"] = math.degrees(argp_rate) * 86400
    if gravity == "kepler":
        a0 = ts["a_m"][0]
        checks.append(_check(f"{name}: a constant, max |a/a0 - 1|", "OPE", float(np.max(np.abs(ts["a_m"] / a0 - 1))),
                             1e-8, reference="Kepler: a is a constant of the motion"))
        checks.append(_check(f"{name}: e constant, max |e/e0 - 1|", "OPE", float(np.max(np.abs(ts["e"] / e0 - 1))),
                             1e-6, reference="Kepler: e is a constant of the motion"))
        M = mean_anomaly(np.radians(ts["ta_deg"]), e0)
        n = math.sqrt(C.MU_EARTH_M3_S2 / a0 ** 3)
        slope = np.polyfit(ts["t_s"], M, 1)[0]
        checks.append(_check(f"{name}: mean motion, |dM/dt / sqrt(mu/a^3) - 1|", "OPE", abs(slope / n - 1), 1e-9,
                             reference="Kepler's third law"))
        r, _ = positions_velocities(ts)
        E = M.copy()
        for _ in range(30):       # Kepler's equation M = E - e sin E, from M(0) = 0 at perigee
            E = E - (E - e0 * np.sin(E) - n * ts["t_s"]) / (1 - e0 * np.cos(E))
        xp, yp = a0 * (np.cos(E) - e0), a0 * math.sqrt(1 - e0 * e0) * np.sin(E)
        ref = np.column_stack([xp, yp * math.cos(inc), yp * math.sin(inc)])
        checks.append(_check(f"{name}: position vs Kepler's equation", "OPE",
                             float(np.max(np.linalg.norm(r - ref, axis=1))), 1.0, unit="m",
                             reference="Kepler's equation from perigee"))
        return checks, metrics
    raan_th, argp_th, k = j2_rates(ts, inc)
    # OPE9-10 carry the 4x4 field: J4 and J2^2 move the RAAN rate by ~1e-3 of the J2 term (and
    # J3 drives a long-period argp motion of order J3/(J2 e) on e = 0.005: no argp check there)
    tol = 5e-3 if gravity == "j2" else 1e-2
    if quick:
        tol *= 2.0        # 15 orbits instead of 75: the fit leaves more of the short-period terms
    law = "first-order J2 secular theory (Vallado eq. 9-41)" + ("" if gravity == "j2" else ", J2 term alone")

    def rate_error(fit, theory):   # relative, or relative to 1e-3 of the J2 scale where theory is ~0 (i = 90)
        return abs(fit - theory) / max(abs(theory), 1e-3 * k)
    if inc > 0.0:
        checks.append(_check(f"{name}: RAAN rate, |fit - theory| / max(|theory|, 1e-3 n J2 (R/p)^2)", "OPE",
                             rate_error(raan_rate, raan_th), tol, reference=law))
    if not circular and gravity == "j2":
        if inc == 0.0:   # equatorial: argp carries the longitude of perigee
            checks.append(_check(f"{name}: longitude-of-perigee rate, |fit/theory - 1|", "OPE",
                                 rate_error(argp_rate, raan_th + argp_th), tol, reference=law))
        else:
            checks.append(_check(f"{name}: argp rate, |fit/theory - 1|", "OPE", rate_error(argp_rate, argp_th), tol,
                                 reference=law))
    if gravity == "j2":
        energy = zonal_energy(ts)
        r, v = positions_velocities(ts)
        hz = r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0]
        h0 = np.linalg.norm(np.cross(r[0], v[0]))
        checks.append(_check(f"{name}: zonal energy, max |E/E0 - 1|", "OPE", float(np.max(np.abs(energy / energy[0] - 1))),
                             1e-9, reference="a zonal field conserves v^2/2 - U"))
        checks.append(_check(f"{name}: polar angular momentum, max |h_z - h_z0| / h", "OPE",
                             float(np.max(np.abs(hz - hz[0])) / h0), 1e-9,
                             reference="a zonal field conserves h_z"))
    return checks, metrics


def em_checks(name, ts, summary, *, accurate_samples=24):
    """(checks, metrics) of an EM run: the OML laws and the accurate solver."""
    from edt_exudyn.physics.electrical import solve_straight
    from edt_exudyn.physics.environment import electrical_hardware
    from edt_exudyn.engine.plotting import run_case_of

    case = run_case_of(summary)
    hw, geom = electrical_hardware(case), case.tether_geometry
    xi, iav, em, ne = ts["xi_t"], ts["i_av"], ts["Em_V_m"], ts["ne_m3"]
    ok = np.isfinite(xi) & np.isfinite(iav) & (ne > 0)
    F = np.sqrt(ts["Fx_N"] ** 2 + ts["Fy_N"] ** 2 + ts["Fz_N"] ** 2)
    checks = []
    metrics = {"mean_i_av": float(np.mean(iav[ok])), "mean_force_N": float(np.mean(F)),
               "delta_a_m": float(ts["a_m"][-1] - ts["a_m"][0]), "final_a_m": float(ts["a_m"][-1])}
    e = case.electric
    if e.mode == "passive" and e.emitter_drop_V == 0 and e.resistance_ohm == 0 and e.supply_power_W == 0:
        long = ok & (em > 0) & (xi >= 4.0)
        dev = float(np.max(np.abs(iav[long] - (1 - 1 / xi[long])))) if long.any() else None
        checks.append(_check(f"{name}: i_av vs 1 - 1/xi_t at xi_t >= 4, max |diff|", "EM", dev, 2e-3,
                             n=int(long.sum()), reference="paper eq. (5), exact for xi_t >= 4 (fast path within 0.2 %)"))
        short = ok & (em > 0) & (xi <= 0.3)
        dev = float(np.max(np.abs(iav[short] / (0.3 * xi[short] ** 1.5) - 1))) if short.any() else None
        checks.append(_check(f"{name}: i_av vs 0.3 xi_t^1.5 at xi_t <= 0.3, max relative diff", "EM", dev, 5e-2,
                             n=int(short.sum()),
                             reference="paper eq. (4), asymptotic for xi_t << 1 (its own error reaches ~3 % at 0.3)"))
    idx = np.nonzero(ok & (em != 0))[0]
    idx = idx[np.unique(np.linspace(0, idx.size - 1, min(accurate_samples, idx.size)).round().astype(int))] \
        if idx.size else idx
    worst = 0.0
    for k in idx:
        ref = solve_straight(float(em[k]), float(ne[k]), hw, geom, n_points=3).i_av
        worst = max(worst, abs(iav[k] - ref) / max(abs(ref), 1e-2))
    checks.append(_check(f"{name}: i_av vs the accurate OML solver, max relative diff", "EM",
                         float(worst) if idx.size else None, 2e-3, n=int(idx.size),
                         reference="shooting solver (electrical.solve_straight) at the samples' E_m, N0"))
    return checks, metrics


def energy_checks(name, ts, summary):
    change, work, power = energy_and_work(ts, summary["inputs"]["satellite"]["mass_kg"])
    checks = [
        _check(f"{name}: energy change vs Lorentz work, max |dE - W| / |W_end|", "energy",
               float(np.max(np.abs(change - work)) / abs(work[-1])) if work[-1] else None, 2e-3,
               reference="work-energy theorem (zonal J2 field, trapezoidal work on the samples)"),
        _check(f"{name}: passive mode drags, max F.v (W/kg)", "energy", float(np.max(power)), 1e-12, unit="W/kg",
               reference="F . v_rel = -E_m integral I ds < 0 (physics contract)"),
    ]
    return checks, {"lorentz_work_J_kg": float(work[-1]), "energy_change_J_kg": float(change[-1])}


def crosscheck_checks(cc: dict):
    rows = {r["N"]: r for r in cc["table"]}
    ns = sorted(rows)
    finest = ns[-1]
    ratios = [rows[a]["mean_abs_dev_vs_finest"] / rows[b]["mean_abs_dev_vs_finest"]
              for a, b in zip(ns[:-2], ns[1:-1]) if rows[b]["mean_abs_dev_vs_finest"] > 0]
    n = rows[finest]["instants"]
    checks = [
        _check(f"curved tether: convergence, min ratio of successive |i_av(N)/i_av(N={finest}) - 1|", "crosscheck",
               min(ratios) if ratios else None, 2.0, kind="min", n=n,
               reference="segment-wise solver converges as N grows (~N^-2)"),
        _check(f"curved tether: N = {finest} vs straight law, max |i_av/law - 1|", "crosscheck",
               rows[finest]["max_abs_dev"], 5e-3, n=n,
               reference="straight-tether OML law at the same E_ref, N0_ref (gradients along 2 km: ~0.24 %)"),
        _check("curved tether: centre's environment on every segment, max |i_av/law - 1|", "crosscheck",
               max(r["uniform_max_abs_dev"] for r in cc["table"]), 1e-5, n=n,
               reference="directions only: the segment-wise solver is the straight law"),
    ]
    metrics = {f"N{r['N']}_mean_dev": r["mean_dev"] for r in cc["table"]}
    return checks, metrics


def _number(text):
    """A sweep.csv cell as a float, None where it is empty or "nan" (a run without that figure)."""
    return float(text) if text not in (None, "", "nan") else None


def map_table(path):
    from edt_exudyn.apps.sweep import read_sweep
    rows = read_sweep(path)
    key = next(k for k in rows[0] if k.endswith("inclination_deg"))
    out = []
    for r in rows:
        out.append({"inclination_deg": float(r[key]), "status": r["status"],
                    "deorbit_days": _number(r.get("deorbit_days")),
                    "survival_probability": _number(r.get("survival_probability")),
                    "wall_time_s": _number(r.get("wall_time_s")), "message": r.get("message", "")})
    return sorted(out, key=lambda r: r["inclination_deg"])


def libration_map_record(files) -> dict:
    """{label: {"sweep": path, "rows": [{inclination_deg, libration_limit_deg, status, deorbit_days,
    libration_max_deg, simulated_days, tumbled, wall_time_s}]}} of the libration-aware map's sweeps."""
    from edt_exudyn.apps.sweep import read_sweep

    out = {}
    for label, path in files.items():
        rows = []
        for r in read_sweep(path):
            limit = r.get("electric.libration_limit_deg")
            rows.append({"inclination_deg": float(r["orbit.inclination_deg"]),
                         "libration_limit_deg": float(limit) if limit else None, "status": r["status"],
                         "deorbit_days": _number(r.get("deorbit_days")),
                         "libration_max_deg": _number(r.get("libration_max_deg")),
                         "simulated_days": _number(r.get("simulated_days")),
                         "tumbled": str(r.get("tumbled", "")).lower() == "true",
                         "wall_time_s": _number(r.get("wall_time_s"))})
        out[label] = {"sweep": str(path), "rows": sorted(rows, key=lambda r: (r["inclination_deg"],
                                                                               r["libration_limit_deg"] or 0.0))}
    return out


def evaluate(work: Path, job_list, map_files, *, mode, failures, libration_files=None):
    """Checks, figures of merit, costs and versions of the campaign in ``work`` (a dict);
    ``libration_files``: {label: sweep.csv} of the libration-aware map (LIBRATION_SWEEPS)."""
    from edt_exudyn.engine.outputs import versions

    quick = mode == "quick"
    cases, checks, costs = {}, [], []
    for job in job_list:
        d = work / "runs" / job.name
        if not (d / "summary.json").exists():
            cases[job.name] = {"group": job.group, "status": "missing", "metrics": {},
                               "message": failures.get(job.name, "not run")}
            continue
        ts, summary = read_run_files(d)
        if job.group == "OPE":
            ch, metrics = ope_checks(job.name, ts, summary, quick)
        elif job.group == "EM":
            ch, metrics = em_checks(job.name, ts, summary)
        elif job.group == "energy":
            ch, metrics = energy_checks(job.name, ts, summary)
        else:
            ch = []
            metrics = {"max_tension_N": float(np.max(ts["tension_max_N"])),
                       "max_libration_amplitude_deg": float(np.max(np.abs(ts.get("libration_amplitude_deg",
                                                                                   ts["libration_inplane_deg"])))),
                       "final_a_m": float(ts["a_m"][-1])}
        checks += ch
        cases[job.name] = {"group": job.group, "status": summary["status"], "status_code": summary.get("status_code"),
                           "stop_reason": summary["stop_reason"], "metrics": metrics, "dir": str(d),
                           "case": job.case, "overrides": list(job.overrides)}
        # one clock: the run's whole wall time (tables, integration, recording) for both columns
        costs.append({"what": job.name, "wall_time_s": summary["wall_time_s"],
                      "simulated_days": summary["simulated_days"],
                      "sim_days_per_s": summary["simulated_days"] / summary["wall_time_s"]
                      if summary.get("wall_time_s") else None})
    cc_file = work / "crosscheck" / "crosscheck.json"
    crosscheck = None
    if cc_file.exists():
        crosscheck = json.loads(cc_file.read_text())
        ch, metrics = crosscheck_checks(crosscheck)
        checks += ch
        cases["curved-tether"] = {"group": "crosscheck", "status": "ok", "metrics": metrics}
        costs.append({"what": "curved-tether check (flexible run + static solves)", "wall_time_s": crosscheck["wall_s"]})
    else:
        cases["curved-tether"] = {"group": "crosscheck", "status": "missing", "metrics": {},
                                  "message": failures.get("curved-tether check", "not run")}
    maps = {}
    for name, path in map_files.items():
        table = map_table(path)
        maps[name] = {"sweep": str(path), "rows": table}
        days = [(r["inclination_deg"], r["deorbit_days"]) for r in table if r["deorbit_days"] is not None]
        cases[name] = {"group": "PER", "status": "ok" if all(r["status"] == "ok" for r in table) else "failed",
                       "metrics": {f"deorbit_i{inc:g}_days": d for inc, d in days}}
        checks.append(_check(f"{name}: deorbit time grows with inclination (number of inversions)", "PER",
                             float(sum(b[1] <= a[1] for a, b in zip(days, days[1:]))) if len(days) > 1 else None,
                             0.0, n=len(days), reference="E_m and the useful force fall as the orbit tilts"))
        costs.append({"what": f"{name} map ({len(table)} inclinations)",
                      "wall_time_s": sum(r["wall_time_s"] or 0.0 for r in table),
                      "simulated_days": None})
    libration = libration_map_record(libration_files or {})
    costs += [{"what": f"libration map: {label} ({len(r['rows'])} runs)",
               "wall_time_s": sum(row["wall_time_s"] or 0.0 for row in r["rows"]), "simulated_days": None}
              for label, r in libration.items()]
    from edt_exudyn.engine.summary_schema import SCHEMA_VERSION
    # status words as in summary.json (docs/output-schema.md); "missing": no run on disk
    return {"format": FORMAT_VERSION, "schema_version": SCHEMA_VERSION, "mode": mode, "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "versions": versions(), "python": sys.version.split()[0], "cases": cases, "checks": checks,
            "maps": maps, "libration_map": libration, "crosscheck": crosscheck and {k: crosscheck[k] for k in ("table", "notes", "options")},
            "costs": costs, "tolerances": TOLERANCES, "failures": failures}


# ---- regression tracking --------------------------------------------------------------------
def load_campaign(path) -> dict:
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise CaseError(path, "--against", f"cannot read it ({exc.strerror or exc})") from None
    except ValueError as exc:
        raise CaseError(path, "--against", f"not JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT_VERSION or "cases" not in data:
        raise CaseError(path, "format", f"not a campaign.json of format {FORMAT_VERSION}")
    _check_campaign_record(path, data)
    return data


def _check_campaign_record(path, data: dict):
    """What compare() reads of an old campaign.json: cases with numeric metrics, checks with a
    name and a verdict; an edited or damaged one is one CaseError naming the key."""
    if data.get("mode") not in ("quick", "full"):
        raise CaseError(path, "mode", f"{data.get('mode')!r} is not quick or full (edited?)")
    if not isinstance(data["cases"], dict):
        raise CaseError(path, "cases", "not a table of cases (edited?)")
    for case, entry in data["cases"].items():
        metrics = entry.get("metrics") if isinstance(entry, dict) else None
        if not isinstance(metrics, dict):
            raise CaseError(path, f"cases.{case}", "has no table of metrics (edited?)")
        for metric, value in metrics.items():
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                      or not math.isfinite(value)):
                raise CaseError(path, f"cases.{case}.metrics.{metric}", f"{value!r} is not a number (edited?)")
    checks = data.get("checks", [])
    if not isinstance(checks, list) or not all(isinstance(c, dict) and isinstance(c.get("name"), str)
                                               and c.get("passed") in (True, False, None) for c in checks):
        raise CaseError(path, "checks", "not a list of checks with a name and passed true/false/null (edited?)")


def compare(old: dict, new: dict) -> dict:
    """Changes of the figures of merit beyond their tolerances (``TOLERANCES``), and checks that
    stopped passing: ``{"flagged": [...], "compared": n}``."""
    flagged, compared = [], 0
    for case, entry in old.get("cases", {}).items():
        now = new["cases"].get(case)
        if now is None:
            flagged.append({"case": case, "metric": "", "old": None, "new": None, "reason": "case missing"})
            continue
        for metric, was in entry.get("metrics", {}).items():
            is_ = now["metrics"].get(metric)
            if was is None or is_ is None:
                if was != is_:
                    flagged.append({"case": case, "metric": metric, "old": was, "new": is_,
                                    "reason": "value appeared or disappeared"})
                continue
            compared += 1
            tol = tolerance_of(metric)
            limit = max(tol.get("rel", 0.0) * abs(was), tol.get("abs", 0.0))
            if abs(is_ - was) > limit:
                flagged.append({"case": case, "metric": metric, "old": was, "new": is_,
                                "reason": f"|change| {abs(is_ - was):.3g} > {limit:.3g} "
                                          f"(rel {tol.get('rel', 0):g}, abs {tol.get('abs', 0):g})"})
    was_passing = {c["name"] for c in old.get("checks", []) if c.get("passed")}
    for c in new["checks"]:
        if c["name"] in was_passing and not c["passed"]:
            flagged.append({"case": c["group"], "metric": c["name"], "old": "pass", "new": "fail" if c["passed"] is False
                            else "not evaluated", "reason": "check no longer passes"})
    return {"flagged": flagged, "compared": compared}


def _jsonable(x):
    from edt_exudyn.engine.outputs import _jsonable as convert
    return convert(x)
