"""Reader for the output tables of TeMPEST-C (the C port of TeMPEST, the one public peer of the
reference paper), so that its runs can be drawn on ours (``edt-exudyn campaign --overlay
tempest=DIR``). How its models differ from ours, and so how to read the differences:
docs/tempest.md.

The format, as TeMPEST-C writes it with its default text output (learnt from its parameter files
and sample outputs, e.g. ``params/test.out``; see docs/tempest.md):

- optional comment lines (``-comments``), each starting with ``#``;
- one header line starting with ``#``: the labels of the ``Show_Vars`` of the parameter file, in
  their order, each right-justified in its column, units in the label (``MET_(days)``,
  ``Rx_(km)``, ``B0xE(nT)``, ``Ne_(#/m^3)``, ``Neut_(kg/m^3)``, ``I_b_ave_(A)``, ...); with
  ``-tdelim`` the labels and values are separated by tabs;
- one row per output step: whitespace-separated numbers, or words for the text variables
  (``GMT`` as ``DDD/HH:MM:SS.sss``, ``Neut_model``).

Binary output (``-binarify``, starting with ``$P``) is not read: TeMPEST's ``unbinarify`` turns it
back into text. Labels this module knows are converted to this package's SI column names
(``COLUMNS``); every column is also kept under its own label in ``TempestTable.raw``.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from edt_exudyn.errors import CaseError

# TeMPEST label -> (edt_exudyn column, factor to SI)
COLUMNS = {
    "MET_(days)": ("t_s", 86400.0),
    "MET_(hours)": ("t_s", 3600.0),
    "MET_(minutes)": ("t_s", 60.0),
    "MET_(seconds)": ("t_s", 1.0),
    "Rx_(km)": ("x_m", 1e3), "Ry_(km)": ("y_m", 1e3), "Rz_(km)": ("z_m", 1e3),
    "Vx_(m/s)": ("vx_m_s", 1.0), "Vy_(m/s)": ("vy_m_s", 1.0), "Vz_(m/s)": ("vz_m_s", 1.0),
    "SemiMajorAxis": ("a_m", 1e3),                 # km
    "Eccentricity": ("e", 1.0),
    "Inclin_(deg)": ("inc_deg", 1.0),
    "RAAN_(deg)": ("raan_deg", 1.0),
    "Arg_Perigee": ("argp_deg", 1.0),              # deg
    "TrueAnomly": ("ta_deg", 1.0),                 # deg (TeMPEST's spelling)
    "Alt_J2_(km)": ("alt_m", 1e3),
    "Latitude": ("lat_deg", 1.0),
    "Longitude": ("lon_deg", 1.0),
    "Perigee_(km)": ("perigee_alt_m", 1e3),
    "Apogee_(km)": ("apogee_alt_m", 1e3),
    "B0xE(nT)": ("Bx_T", 1e-9), "B0yE(nT)": ("By_T", 1e-9), "B0zE(nT)": ("Bz_T", 1e-9),
    "Ne_(#/m^3)": ("ne_m3", 1.0),
    "Neut_(kg/m^3)": ("rho_kg_m3", 1.0),
    "I_b_ave_(A)": ("I_av_A", 1.0),                # mean current over the bare segments
    "I_b_end_(A)": ("I_end_A", 1.0),               # current at the end of the bare segment
    "VxB0.L__(V)": ("emf_V", 1.0),                 # (v x B) . L along the tether
    "Atm_Drag_(N)": ("drag_N", 1.0),
}
# labels that hold a space (the header is otherwise split on whitespace)
SPACED_LABELS = ("Sat_RA (deg)", "I_EGA (A)", "I_FPEG (A)", "i Boom_Span")
EXTENSIONS = (".out", ".txt", ".dat", ".tab")


@dataclass
class TempestTable:
    """One TeMPEST-C output table: ``columns`` in this package's SI names (see ``COLUMNS``),
    ``raw`` every column under its TeMPEST label (numbers as float arrays, words as str arrays)."""
    path: Path
    labels: list
    raw: dict
    columns: dict = field(default_factory=dict)
    comments: list = field(default_factory=list)

    def __getitem__(self, name):
        return self.columns[name]

    def __contains__(self, name):
        return name in self.columns


def _header_labels(text: str) -> list[str]:
    body = text[1:]
    if "\t" in body:
        return [t.strip() for t in body.split("\t") if t.strip()]
    for spaced in SPACED_LABELS:
        body = body.replace(spaced, spaced.replace(" ", "\0"))
    return [t.replace("\0", " ") for t in body.split()]


def read_table(path) -> TempestTable:
    """Read a TeMPEST-C text output table (module docstring). Bad files raise CaseError naming
    the file, the line and the reason."""
    path = Path(path)
    try:
        raw_bytes = path.read_bytes()
    except OSError as exc:
        raise CaseError(path, "", f"cannot read the TeMPEST table: {exc.strerror or exc}") from None
    if raw_bytes.startswith(b"$P"):
        raise CaseError(path, "", "binary TeMPEST output (-binarify); convert it with TeMPEST's unbinarify first")
    try:
        lines = raw_bytes.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        raise CaseError(path, "", "not a text file") from None
    comments, header, first_row = [], None, None
    rows: list = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        if line.lstrip().startswith("#"):
            if rows:
                raise CaseError(path, f"line {number}", "a '#' line after the data rows")
            if header is not None:
                comments.append(header)
            header = line.lstrip()
            continue
        if header is None:
            raise CaseError(path, f"line {number}", "data before the '#' header line of labels")
        if first_row is None:
            first_row = number
        rows.append((number, line.split("\t") if "\t" in line else line.split()))
    if header is None:
        raise CaseError(path, "header", "no '#' header line of labels")
    labels = _header_labels(header)
    if not rows:
        raise CaseError(path, f"line {first_row or len(lines)}", "no data rows")
    for number, values in rows:
        if len(values) != len(labels):
            raise CaseError(path, f"line {number}", f"{len(values)} values for {len(labels)} header labels")
    raw: dict = {}
    seen: dict = {}
    for j, label in enumerate(labels):
        values = [r[1][j].strip() for r in rows]
        try:
            column = np.array([float(v) for v in values])
        except ValueError:
            column = np.array(values)
        seen[label] = seen.get(label, 0) + 1
        raw[label if seen[label] == 1 else f"{label}#{seen[label]}"] = column
    columns = {}
    for label, (name, factor) in COLUMNS.items():
        if label in raw and name not in columns and raw[label].dtype.kind == "f":
            columns[name] = raw[label] * factor
    if "t_s" in columns and np.any(np.diff(columns["t_s"]) <= 0):
        k = int(np.argmax(np.diff(columns["t_s"]) <= 0))
        raise CaseError(path, f"line {rows[k + 1][0]}", "mission elapsed time does not increase")
    return TempestTable(path, labels, raw, columns, comments)


def derive_electrics(table: TempestTable, case) -> dict:
    """E_m, L*, xi_t and i_av of a TeMPEST run from its EMF, electron density and mean current,
    with the tether of ``case`` (a Case; its geometry is the run's): E_m = emf / L,
    L* from eq. (3) of the paper, i_av = I_av (L_b/L) / (sigma |E_m| A) (eq. 1: the mean over
    the whole length L, current only on the bare part)."""
    need = ("emf_V", "ne_m3", "I_av_A")
    if not all(n in table for n in need):
        return {}
    g = case.tether_geometry
    total = case.tether_total_length_m
    em = table["emf_V"] / total
    with np.errstate(divide="ignore", invalid="ignore"):
        lstar = g.lstar_coefficient * np.cbrt(np.abs(em) / table["ne_m3"] ** 2)
        i_av = table["I_av_A"] * (g.L_b_m / total) / (g.sigma_S_m * np.abs(em) * g.area_m2)
    return {"Em_V_m": em, "Lstar_m": lstar, "xi_t": g.L_b_m / lstar, "i_av": i_av}


def deorbit_days(table: TempestTable, stop_altitude_m: float):
    """Days until the altitude first falls below ``stop_altitude_m`` (linear between rows), or
    None when the table never does."""
    t, alt = table.columns.get("t_s"), table.columns.get("alt_m")
    if t is None or alt is None:
        return None
    below = np.nonzero(alt < stop_altitude_m)[0]
    if below.size == 0:
        return None
    k = int(below[0])
    if k == 0:
        return float(t[0] / 86400.0)
    f = (alt[k - 1] - stop_altitude_m) / (alt[k - 1] - alt[k])
    return float((t[k - 1] + f * (t[k] - t[k - 1])) / 86400.0)


_RUN_NAME = re.compile(r"^(?P<case>[A-Za-z]+[0-9]+(?:-(?:tape|round))?)(?:[_-]i(?:nc)?(?P<inc>[0-9.]+))?$", re.I)


def find_runs(directory, case_names) -> dict:
    """TeMPEST tables of a directory by case: ``{"runs": {case: path}, "maps": {case: {inc: path}}}``.
    A file is ``<CASE>.out`` (e.g. ``OPE1.out``, ``EM1-round.out``) or, for a deorbit map,
    ``<CASE>_i<deg>.out`` (e.g. ``PER2_i60.out``); the case name is matched ignoring case."""
    directory = Path(directory)
    if not directory.is_dir():
        raise CaseError(directory, "--overlay", "not a directory of TeMPEST tables")
    by_lower = {n.lower(): n for n in case_names}
    runs: dict = {}
    maps: dict = {}
    for path in sorted(directory.iterdir()):
        if path.suffix.lower() not in EXTENSIONS:
            continue
        m = _RUN_NAME.match(path.stem)
        if not m or m["case"].lower() not in by_lower:
            continue
        name = by_lower[m["case"].lower()]
        if m["inc"] is None:
            runs[name] = path
        else:
            maps.setdefault(name, {})[float(m["inc"])] = path
    return {"runs": runs, "maps": maps}


def map_points(paths: dict, stop_altitude_m: float) -> list:
    """[(inclination_deg, deorbit_days)] of a deorbit map's tables (those that deorbit)."""
    out = []
    for inc, path in sorted(paths.items()):
        days = deorbit_days(read_table(path), stop_altitude_m)
        if days is not None and math.isfinite(days):
            out.append((inc, days))
    return out
