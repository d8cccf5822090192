"""Neutral mass density: NRLMSISE-00 (pymsis version 0, the default) or MSIS 2.0 / 2.1.

Two paths:

- ``density_kg_m3(t, lat_deg, lon_deg, alt_km, sw, *, version=0)`` calls pymsis directly.
  It is the reference, and the way to evaluate batches (outputs, plots, tests).
- ``NeutralDensityTable.build(jd_start, jd_end, sw)`` tabulates ln rho once for a run;
  the integrator reads it through the numba kernel
  ``kernels.env_tables.neutral_density_table_kg_m3(t_s, lat, lon, alt_m, block)``.

pymsis always receives F10.7 of the previous day, the 81-day centred mean and MSIS's
7-element ap array from ``space_weather`` explicitly, so it never looks for (or
downloads) its own space-weather file. MSIS runs in its default daily-Ap mode; the ap
history only matters for ``storm_time_ap=True`` (reference path only).

Table strategy: one anchor per UTC day when the indices change day to day (a CelesTrak
file); a day's values hold from 03:00 UT, reached by a linear ramp from the previous
day's over 00:00-03:00, so a daily F10.7/Ap step stays a step for the integrator without
a jump (lagging rather than anticipating it, as the thermosphere does). With constant
indices only the day of year changes, so anchors every 5 days at noon with a linear
blend. Each anchor is a UT-periodic day on UT 3 h x latitude 10 deg x local time 1 h x
30 altitude nodes from 90 to 2100 km (spacing 13 km at 100 km, 58 km at 600 km, 180 km
at 2000 km, following the scale height), interpolated on ln rho with Catmull-Rom stencils
in all four. Per anchor: 109 k pymsis points, 0.87 MB, 0.25 s (MSIS 2.1 as fast: its
points share time and place along the altitude axis). A 100-day run from the benchmark
epoch: 18 MB and ~5 s with constant indices, 88 MB and ~25 s with a file (loaded 2-core
machine); cached on disk (space_weather.cached_table), reloaded in < 0.1 s.

Measured against direct pymsis calls along a 1-day OPE9 orbit (circular, i = 75 deg,
1500 random times): 0.10 % median, 0.63 % worst at 600 km; <= 0.14 % median and
<= 0.6 % worst anywhere from 160 to 1000 km; MSIS 2.1 the same. With the sample
CelesTrak file over 30 days: 0.06 % median, 0.4 % worst outside the 00-03 UT ramps;
inside them the table is between the two days' values (40 % off a step-wise direct call
on a storm day, by design).
"""
from __future__ import annotations

import numpy as np
import pymsis

from . import space_weather as spw
from .kernels import env_tables as K

_VERSIONS = {0: "0", "0": "0", "00": "0", "msis00": "0", "nrlmsise00": "0",
             2.0: "2.0", "2.0": "2.0", "msis20": "2.0",
             2.1: "2.1", "2.1": "2.1", "msis21": "2.1"}

# table grid (see the module docstring for the accuracy it buys)
UT_STEP_H = 3.0
LAT_STEP_DEG = 10.0
LST_STEP_H = 1.0
ALT_NODES = 30
ALT_MIN_KM = 90.0
ALT_MAX_KM = 2100.0
ALT_STRETCH_KM = 100.0          # node spacing ~ (h + 100 km): follows the scale height
CONSTANT_SW_ANCHOR_DAYS = 5


def _msis_version(version) -> str:
    try:
        return _VERSIONS[version]
    except (KeyError, TypeError):
        raise ValueError(f"`version` must be one of 0 (NRLMSISE-00), 2.0, 2.1, 'msis00', 'msis20', "
                         f"'msis21', got {version!r}") from None


def _msis(jd, lat_deg, lon_deg, alt_km, sw, version: str, storm_time_ap: bool = False) -> np.ndarray:
    """pymsis mass density (kg/m^3) in fly-through mode on flat equal-length arrays."""
    f107, f107a, ap = sw.msis_indices(jd)
    out = pymsis.calculate(spw.jd_to_datetime64(jd), lon_deg, lat_deg, alt_km, f107, f107a, ap,
                           version=version, geomagnetic_activity=-1 if storm_time_ap else 1)
    return out[:, pymsis.Variable.MASS_DENSITY].astype(np.float64)


def density_kg_m3(t, lat_deg, lon_deg, alt_km, sw, *, version=0, storm_time_ap=False) -> np.ndarray:
    """Neutral mass density (kg/m^3) from MSIS, called directly (the reference path).

    t: Julian date(s) (UTC) or datetime64; lat_deg, lon_deg: geodetic (WGS-84) latitude and
    longitude (deg); alt_km: geodetic height (km); sw: ``SpaceWeather`` or
    ``SpaceWeatherHistory``. The inputs broadcast against each other (equal-length arrays:
    fly-through along a trajectory); the result has the broadcast shape.
    version: 0 (NRLMSISE-00, default), 2.0 or 2.1 (or "msis00", "msis20", "msis21").
    storm_time_ap: use MSIS's 3-hourly ap history (switch 9 = -1) instead of daily Ap.
    """
    version = _msis_version(version)
    jd, lat, lon, alt = np.broadcast_arrays(spw.to_jd(t), np.asarray(lat_deg, float),
                                            np.asarray(lon_deg, float), np.asarray(alt_km, float))
    shape = jd.shape
    if jd.size == 0:
        return np.empty(shape)
    rho = _msis(jd.ravel(), lat.ravel(), lon.ravel(), alt.ravel(), sw, version, storm_time_ap)
    return rho.reshape(shape)


def _altitude_axis():
    """(ds, node heights in m) of the stretched altitude axis."""
    c = ALT_STRETCH_KM
    ds = np.log((ALT_MAX_KM + c) / (ALT_MIN_KM + c)) / (ALT_NODES - 1)
    return ds, ((ALT_MIN_KM + c) * np.exp(np.arange(ALT_NODES) * ds) - c) * 1e3


class NeutralDensityTable(spw.TabulatedField):
    """Tabulated ln rho for the span [jd_start, jd_end]; ``block`` feeds the kernel.

    ``block`` is the flat float64 array of kernels/env_tables.py (kind 2), with times in
    s after ``epoch_jd`` (= jd_start). ``nbytes`` is its size.
    """

    _kernel_many = staticmethod(K.neutral_density_table_many_kg_m3)

    @classmethod
    def build(cls, jd_start: float, jd_end: float, sw, *, version=0, cache=True) -> "NeutralDensityTable":
        """Tabulate (or load from the cache) MSIS over the UTC days of [jd_start, jd_end]."""
        version = _msis_version(version)
        cls.check_span(jd_start, jd_end, sw)
        day0, day1 = int(spw.day_number(jd_start)), int(spw.day_number(jd_end))
        daily = isinstance(sw, spw.SpaceWeatherHistory)
        days = K.anchor_days(day0, day1, 1 if daily else CONSTANT_SW_ANCHOR_DAYS)
        start = (np.array(days) + spw.JD_UNIX_EPOCH - jd_start) * 86400.0
        n_ut = round(24 / UT_STEP_H)
        if daily:      # each day's values from 03:00, reached by a ramp from the previous day's
            anchor_t, ramp_t = start + 86400.0 / n_ut, start + 86400.0
        else:          # linear between noons
            anchor_t = ramp_t = start + 43200.0
        ds, alt_m = _altitude_axis()
        n_lat, n_lst = round(180 / LAT_STEP_DEG) + 1, round(24 / LST_STEP_H)
        header = K.table_header(K.KIND_NEUTRAL, spw.ut_of_day_s(jd_start), anchor_t, ramp_t, n_ut, n_lat, n_lst,
                                ALT_NODES, [ALT_MIN_KM * 1e3, ALT_STRETCH_KM * 1e3, ds])

        def build_block():
            size = n_ut * n_lat * n_lst * ALT_NODES
            block = np.empty(header.size + len(days) * size)
            block[:header.size] = header
            for i, day in enumerate(days):
                block[header.size + i * size:header.size + (i + 1) * size] = \
                    _day_table(day, n_ut, n_lat, n_lst, alt_m, sw, version).ravel()
            return block

        inputs = {"layout": K.LAYOUT_VERSION, "header": header.tolist(), "days": days, "version": version,
                  "pymsis": pymsis.__version__, "sw": sw.cache_key(jd_start, jd_end)}
        block = spw.cached_table("msis", inputs, build_block) if cache else build_block()
        return cls(jd_start, block)


def _day_table(day: int, n_ut, n_lat, n_lst, alt_m, sw, version) -> np.ndarray:
    """ln rho on [n_ut, n_lat, n_lst, n_alt] for the UTC day ``day`` (one pymsis call)."""
    ut_h = np.arange(n_ut) * 24.0 / n_ut
    lat = np.linspace(-90.0, 90.0, n_lat)
    lst_h = np.arange(n_lst) * 24.0 / n_lst
    u, la, s, h = np.meshgrid(ut_h, lat, lst_h, alt_m / 1e3, indexing="ij")
    jd = day + spw.JD_UNIX_EPOCH + u / 24.0
    lon = (15.0 * (s - u)) % 360.0
    rho = _msis(jd.ravel(), la.ravel(), lon.ravel(), h.ravel(), sw, version)
    return np.log(rho).reshape(u.shape)
