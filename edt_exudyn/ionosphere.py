"""Electron density N_0 from IRI, as implemented by PyIRI 0.1.7 (``PyIRI.edp_update``,
CCIR foF2 maps by default, URSI as an option).

Solar driver: IRI's coefficients describe *smoothed* solar activity (its classic input
is a 12-month running mean), so PyIRI is driven by the 81-day centred mean F10.7
(``SpaceWeather.f107_81day_sfu``, 166.2 sfu for the benchmark epoch), not by the daily
value. The EDT current grows about linearly with N_0 in the short-tether regime, so this
choice moves deorbit times by tens of percent (physics.md, Environment).

Two paths:

- ``electron_density_m3(t, lat_deg, lon_deg, alt_km, sw)`` calls PyIRI directly: the
  reference, and the way to evaluate batches (outputs, plots, tests).
- ``ElectronDensityTable.build(jd_start, jd_end, sw)`` tabulates PyIRI's layer parameters
  once for a run; the integrator reads them through the numba kernel
  ``kernels.env_tables.electron_density_table_m3(t_s, lat, lon, alt_m, block)``, which
  rebuilds PyIRI's profile at the point's altitude.

Table strategy. PyIRI builds N_0(h) from a few layer parameters per place and time
(NmF2, hmF2, the F2 top and bottom thicknesses, NmE, the F1 thickness), so the table
stores those 6 over UT 0.5 h x latitude 2.5 deg x local time 0.5 h (48 x 73 x 48) and
the kernel evaluates the profile exactly in altitude: no altitude grid, and the topside
shape, the F2 peak and the bottomside are PyIRI's own. Each anchor is one UTC day, one
``IRI_density_1day`` call over a 7.5-deg longitude lattice that maps onto the local-time
lattice at every UT node (0.6 s, 8.1 MB). PyIRI's parameters vary linearly in the day
between mid-months (its monthly-mean interpolation) at fixed F10.7, so anchors sit at
both ends of the run and on every 15th; with day-by-day indices (a CelesTrak file) also
at most 10 days apart, for the slow drift of the 81-day mean. Anchors sit at noon and
blend linearly. A 100-day run: 6 anchors (49 MB, ~4 s) with constant indices, 14
anchors (113 MB, ~9 s) with a file; cached on disk (space_weather.cached_table).
Along a 1-day OPE9 orbit (600 km, i = 75 deg) the table agrees with direct PyIRI calls to
0.03 % median, 1.2 % worst; 0.05-0.1 % median and 2-3 % worst at 250-400 km (largest at
dawn, where N_0 rises tenfold in three hours), ~10 % worst at 200 km, where the F1 layer
depends on a normalisation PyIRI takes over its whole input grid.

PyIRI reads its CCIR/URSI coefficient files as Python-object arrays and re-parses them on
every call; ``_fast_pyiri()`` caches them as float64 arrays during our calls (same
numbers, 10-50x faster; checked against the stock reader in tests/test_ionosphere.py).
"""
from __future__ import annotations

import contextlib
import functools

import numpy as np
import PyIRI
import PyIRI.edp_update as iri
import PyIRI.main_library as iri_main

from . import space_weather as spw
from .kernels import env_tables as K

# table grid (see the module docstring for the accuracy it buys)
UT_STEP_H = 0.5
LAT_STEP_DEG = 2.5
LST_STEP_H = 0.5                 # = the longitude lattice 15 * LST_STEP_H deg that PyIRI evaluates
HISTORY_ANCHOR_DAYS = 10         # F10.7a drifts: 0.3 % median, 2 % worst; 3-day gaps reach only 0.2 %
MID_MONTH_DAY = 15               # PyIRI interpolates its monthly means between 15ths
_CHUNK = 200                     # reference path: PyIRI evaluates chunk x chunk (time x place) grids
_UT_PER_CALL = 16                # table build: UT nodes per PyIRI call

_stock_coefficient_reader = iri_main.read_ccir_ursi_coeff


@functools.lru_cache(maxsize=24)
def _float_coefficients(month, coeff_dir):
    return tuple(np.asarray(a, dtype=np.float64) for a in _stock_coefficient_reader(month, coeff_dir))


def _fast_coefficient_reader(month, coeff_dir, output_deciles=False, output_quartiles=None):
    if output_deciles or output_quartiles:
        return _stock_coefficient_reader(month, coeff_dir, output_deciles, output_quartiles)
    return _float_coefficients(month, coeff_dir)


@contextlib.contextmanager
def _fast_pyiri():
    """Let PyIRI read its coefficients from a float64 cache while inside the block."""
    iri_main.read_ccir_ursi_coeff = _fast_coefficient_reader
    try:
        yield
    finally:
        iri_main.read_ccir_ursi_coeff = _stock_coefficient_reader


def _day_parameters(day: int, ut_h, lon_deg, lat_deg, f107a_sfu, ccir_or_ursi):
    """PyIRI's F2, F1, E dicts ([n_ut, n_place]) for the UTC day ``day`` (days since 1970)."""
    date = np.datetime64(int(day), "D").item()
    with _fast_pyiri():
        f2, f1, e, *_ = iri.IRI_density_1day(date.year, date.month, date.day, np.asarray(ut_h, float),
                                             np.asarray(lon_deg, float), np.asarray(lat_deg, float),
                                             np.array([300.0]), f107a_sfu, PyIRI.coeff_dir, ccir_or_ursi)
    return f2, f1, e


def _f1_bottom_thickness_km(p, hmf1_km, hme_km):
    """F1 bottom thickness (km) as PyIRI 0.1.7 derives it (edp_update.
    derive_dependent_F1_parameters), with the F1 probability P normalised by its global
    maximum, 1 at the subsolar point. PyIRI normalises by the maximum over the grid of
    the call instead, so its F1 layer (hmE to hmF1, about 110-330 km by day) depends on
    the other points of a call: a lone daytime point gets up to twice the thickness and
    three times the density at 200 km that a global grid gives. Both paths here use this
    function, so they agree with each other and with a global PyIRI run."""
    threshold = 0.1
    shifted = (np.clip(p, threshold, 1.0) - threshold) / (1.0 - threshold)
    norm_p = (np.clip(shifted + 0.5, 0.5, 1.0) - 0.5) / 0.5
    return (hmf1_km - hme_km) * 0.5 * norm_p


def electron_density_m3(t, lat_deg, lon_deg, alt_km, sw, *, ccir_or_ursi=0) -> np.ndarray:
    """Electron density N_0 (m^-3) from PyIRI, called directly (the reference path).

    t: Julian date(s) (UTC) or datetime64; lat_deg, lon_deg: geodetic latitude and
    longitude (deg); alt_km: height (km); sw: ``SpaceWeather`` or ``SpaceWeatherHistory``
    (its 81-day mean F10.7 of each day drives PyIRI). The inputs broadcast against each
    other (equal-length arrays: fly-through); the result has the broadcast shape.
    ccir_or_ursi: 0 for CCIR foF2 maps (default), 1 for URSI.
    """
    args = np.broadcast_arrays(spw.to_jd(t), np.asarray(lat_deg, float), np.asarray(lon_deg, float),
                               np.asarray(alt_km, float))
    shape = args[0].shape
    jd, lat, lon, alt = (a.ravel() for a in args)
    days = spw.day_number(jd)
    ut_h = np.minimum((jd - spw.JD_UNIX_EPOCH - days) * 24.0, np.nextafter(24.0, 0.0))
    out = np.empty(jd.size)
    for day in np.unique(days):
        f107a = sw.at(day + spw.JD_UNIX_EPOCH).f107_81day_sfu
        idx = np.flatnonzero(days == day)
        for chunk in np.array_split(idx, -(-idx.size // _CHUNK)):
            # PyIRI evaluates every time against every place: keep the diagonal (our points)
            f2, f1, e = _day_parameters(day, ut_h[chunk], lon[chunk] % 360.0, lat[chunk], f107a, ccir_or_ursi)
            diag = [{k: np.diagonal(v)[:, None] for k, v in layer.items() if np.ndim(v) == 2}
                    for layer in (f2, f1, e)]
            diag[1]["B_bot"] = _f1_bottom_thickness_km(diag[1]["P"], diag[1]["hm"], diag[2]["hm"])
            edp = iri.reconstruct_density_from_parameters_1level(*diag, alt[chunk])   # [n, n_alt, 1]
            out[chunk] = np.diagonal(edp[:, :, 0])
    return out.reshape(shape)


class ElectronDensityTable:
    """Tabulated PyIRI layer parameters for [jd_start, jd_end]; ``block`` feeds the kernel.

    ``block`` is the flat float64 array of kernels/env_tables.py (kind 1), with times in
    s after ``epoch_jd`` (= jd_start). ``nbytes`` is its size.
    """

    def __init__(self, epoch_jd: float, block: np.ndarray):
        self.epoch_jd = float(epoch_jd)
        self.block = block

    @property
    def nbytes(self) -> int:
        return self.block.nbytes

    @classmethod
    def build(cls, jd_start: float, jd_end: float, sw, *, ccir_or_ursi=0, cache=True) -> "ElectronDensityTable":
        """Tabulate (or load from the cache) PyIRI over the UTC days of [jd_start, jd_end]."""
        if ccir_or_ursi not in (0, 1):
            raise ValueError(f"`ccir_or_ursi` must be 0 (CCIR) or 1 (URSI), got {ccir_or_ursi!r}")
        if not (np.isfinite(jd_start) and np.isfinite(jd_end) and jd_end > jd_start):
            raise ValueError(f"`jd_end` must be finite and after `jd_start`, got {jd_start}, {jd_end}")
        sw.check_covers(jd_start, jd_end)
        day0, day1 = int(spw.day_number(jd_start)), int(spw.day_number(jd_end))
        mid_months = np.arange(np.datetime64(day0, "D").astype("datetime64[M]"),
                               np.datetime64(day1, "D").astype("datetime64[M]") + 1)
        mid_months = (mid_months.astype("datetime64[D]") + (MID_MONTH_DAY - 1)).astype(np.int64)
        daily = isinstance(sw, spw.SpaceWeatherHistory)
        days = K.anchor_days(day0, day1, HISTORY_ANCHOR_DAYS if daily else 10**6, extra=mid_months.tolist())
        f107a = [sw.at(d + spw.JD_UNIX_EPOCH).f107_81day_sfu for d in days]
        noon_t = (np.array(days) + spw.JD_UNIX_EPOCH + 0.5 - jd_start) * 86400.0

        n_ut, n_lst, n_lat = round(24 / UT_STEP_H), round(24 / LST_STEP_H), round(180 / LAT_STEP_DEG) + 1
        ut_h = np.arange(n_ut) * UT_STEP_H
        lon_deg = np.arange(n_lst) * 15.0 * LST_STEP_H
        lat_deg = np.linspace(-90.0, 90.0, n_lat)
        lon_g, lat_g = np.meshgrid(lon_deg, lat_deg)          # place index = lat * n_lst + lon
        # local-time node m at UT node j is longitude node (m - j * UT_STEP_H / LST_STEP_H) mod n_lst
        shift = round(UT_STEP_H / LST_STEP_H)
        lon_of = (np.arange(n_lst)[None, :] - shift * np.arange(n_ut)[:, None]) % n_lst   # [n_ut, n_lst]

        def anchor_data(day, f107a_sfu):
            # a few UT nodes per PyIRI call: same speed, a third of PyIRI's peak memory
            calls = [_day_parameters(day, ut_h[i:i + _UT_PER_CALL], lon_g.ravel(), lat_g.ravel(), f107a_sfu,
                                     ccir_or_ursi) for i in range(0, n_ut, _UT_PER_CALL)]
            f2, f1, e = ({k: np.concatenate([c[layer][k] for c in calls]) for k in calls[0][layer]
                          if np.ndim(calls[0][layer][k]) == 2} for layer in range(3))
            par = np.empty((K.N_EP, n_ut, n_lat, n_lst))
            for p, v in ((K.EP_LN_NMF2, np.log(f2["Nm"])), (K.EP_HMF2, f2["hm"] * 1e3),
                         (K.EP_B_F2_TOP, f2["B_top"] * 1e3), (K.EP_B_F2_BOT, f2["B_bot"] * 1e3),
                         (K.EP_LN_NME, np.log(e["Nm"])),
                         (K.EP_B_F1_BOT, _f1_bottom_thickness_km(f1["P"], f1["hm"], e["hm"]) * 1e3)):
                v = v.reshape(n_ut, n_lat, n_lst)
                par[p] = np.take_along_axis(v, np.broadcast_to(lon_of[:, None, :], v.shape), axis=2)
            e_layer = [float(np.unique(e[k])[0]) * 1e3 for k in ("hm", "B_top", "B_bot")]
            if any(np.unique(e[k]).size != 1 for k in ("hm", "B_top", "B_bot")):
                raise RuntimeError("PyIRI's E-layer height/thicknesses vary: the table layout "
                                   "(kernels/env_tables.py) stores them as constants")
            return np.moveaxis(par, 0, -1), e_layer

        def build_block():
            size = n_ut * n_lat * n_lst * K.N_EP
            header = K.table_header(K.KIND_ELECTRON, spw.ut_of_day_s(jd_start), noon_t, noon_t,
                                    n_ut, n_lat, n_lst, K.N_EP, [0.0, 0.0, 0.0])
            block = np.empty(header.size + len(days) * size)
            for i, (day, f) in enumerate(zip(days, f107a)):
                data, e_layer = anchor_data(day, f)
                block[header.size + i * size:header.size + (i + 1) * size] = data.ravel()
            header[K.H_HME_M], header[K.H_BE_TOP_M], header[K.H_BE_BOT_M] = e_layer
            block[:header.size] = header
            return block

        inputs = {"layout": K.LAYOUT_VERSION, "epoch_jd": repr(float(jd_start)), "days": days, "f107a": f107a,
                  "grid": [UT_STEP_H, LAT_STEP_DEG, LST_STEP_H], "ccir_or_ursi": ccir_or_ursi,
                  "pyiri": PyIRI.__version__}
        block = spw.cached_table("iri", inputs, build_block) if cache else build_block()
        return cls(jd_start, block)

    def __call__(self, t_s, lat_rad, lon_rad, alt_m) -> np.ndarray:
        """Interpolated N_0 (m^-3) at arrays of (s after epoch, rad, rad, m)."""
        args = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (t_s, lat_rad, lon_rad, alt_m)))
        out = K.electron_density_table_many_m3(*(np.ascontiguousarray(a.ravel()) for a in args), self.block)
        return out.reshape(args[0].shape)
