"""Geomagnetic field: IGRF-14 with secular variation, centred dipole, eccentric dipole.

docs/physics.md, Environment. The coefficients ship in ``data/igrf14coeffs.txt`` (IGRF-14 as
packaged by ppigrf 2.1.0, header kept). The IGRF is piecewise linear in time between its
5-year models; the last interval, 2025-2030, is the IGRF-14 predictive secular variation
(the file's 2030 column is 2025 + 5 years of SV). Times inside an interval are linear in
Julian date between 1 January 00:00 UTC of the two model years, as ppigrf does.

``field_block(model, epoch_jd, nmax)`` turns a model name and epoch into the flat float64
array the kernel ``kernels.magnetic_sh.field_eci_T(t_s, r_eci, theta, block)`` reads:

    block[0]  kind: 0 = spherical harmonics ("igrf", "dipole"), 1 = displaced dipole
    block[1]  nmax, highest degree (1 for "dipole" and "eccentric_dipole")
    block[2]  reference radius a = 6371.2 km (m)
    kind 0, K = (nmax + 1)(nmax + 2)/2, index i(n, m) = n(n + 1)/2 + m (i = 0 unused):
      block[3 : 3+K] g_n^m (T) | [3+K : 3+2K] h_n^m (T) |
      block[3+2K : 3+3K] dg_n^m/dt (T/s) | [3+3K : 3+4K] dh_n^m/dt (T/s)
    kind 1: block[3:6] mu0 m/(4 pi) in ECEF (T m^3), block[6:9] dipole centre in ECEF (m)

The kernel evaluates g(t) = g(epoch) + dg/dt * t_s. The rate is that of the 5-year interval
holding the epoch (an epoch on a model year takes the interval that starts there), so a run
that crosses the next model year keeps the old rate; the IGRF rates change by a few nT/yr
from one interval to the next (g11: 11.8 nT/yr over 2000-2005, 16.5 over 2005-2010).
The two dipole models are frozen at the epoch (no secular variation), as the simple
models of the benchmark peers are.

Eccentric dipole: the degree-1 dipole displaced to the centre given by Fraser-Smith (1987),
Rev. Geophys. 25(1), 1-16, and restated by Koochak & Fraser-Smith (2017), Earth Space Sci.
4, 626-636, from the degree-1 and degree-2 coefficients at the epoch; its field is the
exact field of a point dipole at that centre, not a truncated expansion.
"""
import datetime as _dt
import functools
import importlib.resources
import math

import numpy as np

from edt_exudyn.constants import JD_J2000, OMEGA_EARTH_RAD_S, SECONDS_PER_DAY
from edt_exudyn.physics.kernels import frames as _frames
from edt_exudyn.physics.kernels import magnetic_sh as _kernel

MODELS = ("igrf", "dipole", "eccentric_dipole")
REFERENCE_RADIUS_M = 6371200.0     # IGRF reference radius a (not the mean Earth radius)
NMAX_IGRF = 13
_NT = 1e-9
_J2000 = _dt.datetime(2000, 1, 1, 12)


def _jd_from_decimal_year(year):
    """Julian date (UTC) of a decimal year: 1 January 00:00 plus the fraction of that year."""
    y = int(math.floor(year))
    start = (_dt.datetime(y, 1, 1) - _J2000).total_seconds() / SECONDS_PER_DAY
    length = (_dt.datetime(y + 1, 1, 1) - _dt.datetime(y, 1, 1)).days
    return JD_J2000 + start + (year - y) * length


@functools.lru_cache(maxsize=1)
def igrf_coefficients():
    """The shipped IGRF-14 table, read once per process.

    Returns (times_jd (T,), g_nT (T, K), h_nT (T, K)) with the triangular index
    i(n, m) = n(n + 1)/2 + m up to degree 13 (K = 105; i = 0 is zero).
    """
    text = importlib.resources.files("edt_exudyn").joinpath("data/igrf14coeffs.txt").read_text()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    # lines[0]: N_MIN N_MAX N_TIMES SPLINE_ORDER N_STEPS [START END]; lines[1]: model years
    nmax = int(lines[0].split()[1])
    years = np.array(lines[1].split(), dtype=float)
    k = (nmax + 1) * (nmax + 2) // 2
    g = np.zeros((years.size, k))
    h = np.zeros((years.size, k))
    for ln in lines[2:]:
        parts = ln.split()
        n, m = int(parts[0]), int(parts[1])
        values = np.array(parts[2:], dtype=float)
        if m >= 0:
            g[:, n * (n + 1) // 2 + m] = values
        else:
            h[:, n * (n + 1) // 2 - m] = values
    times_jd = np.array([_jd_from_decimal_year(y) for y in years])
    for table in (times_jd, g, h):
        table.setflags(write=False)     # shared by every caller of this cache
    return times_jd, g, h


def _igrf_at(epoch_jd):
    """(g, h) at the epoch (nT) and their rates (nT/s) from the interval holding it."""
    times, g, h = igrf_coefficients()
    j = min(int(np.searchsorted(times, epoch_jd, side="right")) - 1, times.size - 2)
    dt_s = (times[j + 1] - times[j]) * SECONDS_PER_DAY
    gdot = (g[j + 1] - g[j]) / dt_s
    hdot = (h[j + 1] - h[j]) / dt_s
    tau = (epoch_jd - times[j]) * SECONDS_PER_DAY
    return g[j] + gdot * tau, h[j] + hdot * tau, gdot, hdot


def eccentric_dipole_centre_m(g, h):
    """Eccentric-dipole centre (ECEF, m) from Schmidt coefficients indexed i(n, m) (Fraser-Smith 1987)."""
    g10, g11, h11 = g[1], g[2], h[2]
    g20, g21, h21, g22, h22 = g[3], g[4], h[4], g[5], h[5]
    sq3 = math.sqrt(3.0)
    b0_sq = g10 * g10 + g11 * g11 + h11 * h11
    l0 = 2.0 * g10 * g20 + sq3 * (g11 * g21 + h11 * h21)
    l1 = -g11 * g20 + sq3 * (g10 * g21 + g11 * g22 + h11 * h22)
    l2 = -h11 * g20 + sq3 * (g10 * h21 - h11 * g22 + g11 * h22)
    e = (l0 * g10 + l1 * g11 + l2 * h11) / (4.0 * b0_sq)
    a = REFERENCE_RADIUS_M
    return np.array([a * (l1 - g11 * e), a * (l2 - h11 * e), a * (l0 - g10 * e)]) / (3.0 * b0_sq)


def field_block(model, epoch_jd, nmax=NMAX_IGRF):
    """Flat float64 parameter block of a geomagnetic model at an epoch (layout: module docstring).

    Parameters
    ----------
    model : {"igrf", "dipole", "eccentric_dipole"}
    epoch_jd : float
        Julian date (UTC, taken as UT1) of t_s = 0, inside the coefficient file (1900-2030).
    nmax : int
        Highest IGRF degree, 1..13 (ignored by the dipole models).
    """
    if model not in MODELS:
        raise ValueError(f"`model` must be one of {MODELS}, got {model!r}.")
    if isinstance(nmax, bool) or not isinstance(nmax, (int, np.integer)) or not 1 <= nmax <= NMAX_IGRF:
        raise ValueError(f"`nmax` must be an integer in [1, {NMAX_IGRF}], got {nmax!r}.")
    times, _, _ = igrf_coefficients()
    try:
        epoch = float(epoch_jd)
    except (TypeError, ValueError):
        raise ValueError(f"`epoch_jd` must be a Julian date (float), got {epoch_jd!r}.") from None
    if not times[0] <= epoch <= times[-1]:
        first, last = (_J2000 + _dt.timedelta(days=t - JD_J2000) for t in (times[0], times[-1]))
        raise ValueError(f"`epoch_jd` = {epoch_jd!r} is outside the IGRF-14 coefficients, "
                         f"JD {times[0]} ({first:%Y-%m-%d}) to {times[-1]} ({last:%Y-%m-%d}).")
    g, h, gdot, hdot = _igrf_at(epoch)
    a = REFERENCE_RADIUS_M
    if model == "eccentric_dipole":
        # degree 1: V = a^3 (G . r)/r^3 with G = (g11, h11, g10); a dipole has V = mu0 (m . r)/(4 pi r^3),
        # so mu0 m/(4 pi) = a^3 G (g10 < 0: the moment points south)
        moment = a ** 3 * _NT * np.array([g[2], h[2], g[1]])
        return np.concatenate(([_kernel.KIND_DISPLACED_DIPOLE, 1.0, a], moment,
                               eccentric_dipole_centre_m(g, h)))
    if model == "dipole":
        nmax = 1
        gdot = hdot = np.zeros_like(g)
    k = (nmax + 1) * (nmax + 2) // 2
    return np.concatenate(([_kernel.KIND_SPHERICAL_HARMONICS, float(nmax), a],
                           g[:k] * _NT, h[:k] * _NT, gdot[:k] * _NT, hdot[:k] * _NT))


def field_eci_T(t_s, r_eci_m, *, model="igrf", epoch_jd, gmst0_rad=None, nmax=NMAX_IGRF):
    """Geomagnetic field (T) in the inertial frame at inertial positions and times.

    Parameters
    ----------
    t_s : float or array_like, shape (N,)
        Time after the epoch (s); drives the Earth rotation and the secular variation.
    r_eci_m : array_like, shape (3,) or (N, 3)
        Inertial position (m). t_s and the leading axes of r_eci_m broadcast together.
    model, epoch_jd, nmax : see ``field_block``.
    gmst0_rad : float, optional
        Earth rotation angle at the epoch (rad); default ``frames.gmst_rad(epoch_jd)``.
        theta = gmst0_rad + omega_E t_s, with omega_E = OMEGA_EARTH_RAD_S.

    Returns
    -------
    B : ndarray, shape broadcast(t_s, r_eci_m[..., 0]) + (3,)
    """
    block = field_block(model, epoch_jd, nmax)
    t = np.asarray(t_s, dtype=float)
    r = np.asarray(r_eci_m, dtype=float)
    if r.ndim == 0 or r.shape[-1] != 3:
        raise ValueError(f"`r_eci_m` must have shape (3,) or (N, 3), got {r.shape}.")
    try:
        shape = np.broadcast_shapes(t.shape, r.shape[:-1])
    except ValueError:
        raise ValueError(f"`t_s` {t.shape} and `r_eci_m` {r.shape} do not broadcast.") from None
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(r))):
        raise ValueError("`t_s` and `r_eci_m` must be finite.")
    if np.any(np.einsum("...i,...i->...", r, r) == 0.0):
        raise ValueError("`r_eci_m` must be non-zero (the field is singular at the centre).")
    gmst0 = _frames.gmst_rad(float(epoch_jd)) if gmst0_rad is None else float(gmst0_rad)
    t_flat = np.ascontiguousarray(np.broadcast_to(t, shape)).reshape(-1)
    r_flat = np.ascontiguousarray(np.broadcast_to(r, shape + (3,))).reshape(-1, 3)
    b = _kernel.field_eci_many_T(t_flat, r_flat, gmst0, OMEGA_EARTH_RAD_S, block)
    return b.reshape(shape + (3,))
