"""Earth gravity field: point mass, J2, EGM2008 spherical harmonics to degree/order 120.

The shell builds the flat float64 parameter block that the kernels in
``physics/kernels/gravity_sh.py`` read (its layout is documented there), and validates inputs.

Constants: every model uses mu = 3.98600e14 m^3/s^2 and R = 6378136.303 m of the paper's
Table 1 (``constants.MU_EARTH_M3_S2``, ``constants.R_EARTH_M``). The harmonics take the
EGM2008 fully normalised C_nm, S_nm (tide-free, Pavlis et al. 2012, NGA) unchanged, although
EGM2008 itself was fitted with GM = 3.986004415e14 m^3/s^2 and R = 6378136.3 m: the benchmark
prescribes Table 1's constants for all peers, and the mismatch (1e-6 in mu, 5e-10 in R) is far
below the other model differences. "j2" uses J2 = ``constants.J2_EGM96`` (docs/physics.md, Gravity).
"""
import functools
import importlib.resources
import operator

import numpy as np

from edt_exudyn import constants
from edt_exudyn.physics.kernels import gravity_sh as _k
from edt_exudyn.physics.kernels.layout import GRAVITY_NMAX

MODELS = ("kepler", "j2", "harmonics")
MAX_DEGREE = 120
DATA_FILE = "egm2008_deg120.txt"


@functools.cache
def egm2008_coefficients():
    """EGM2008 fully normalised (C, S), each (121, 121) read-only, indexed [n, m].

    Read from the package data once per process.
    """
    with importlib.resources.files("edt_exudyn").joinpath("data", DATA_FILE).open() as f:
        table = np.loadtxt(f)
    n = table[:, 0].astype(int)
    m = table[:, 1].astype(int)
    C = np.zeros((MAX_DEGREE + 1, MAX_DEGREE + 1))
    S = np.zeros_like(C)
    C[n, m] = table[:, 2]
    S[n, m] = table[:, 3]
    C.flags.writeable = False
    S.flags.writeable = False
    return C, S


def _triangle_nm(nmax):
    """Degree and order of each entry of a packed triangle of degrees 0..nmax."""
    n = np.repeat(np.arange(nmax + 1), np.arange(1, nmax + 2))
    m = np.concatenate([np.arange(k + 1) for k in range(nmax + 1)])
    return n.astype(float), m.astype(float)


def _recursion_tables(nmax):
    """A, B (degree nmax + 1) and F1, F2, F3 (degree nmax) of the block layout."""
    n, m = _triangle_nm(nmax + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.sqrt((2 * n + 1) * (2 * n - 1) / ((n - m) * (n + m)))
        d = np.where(m == 1, np.sqrt(3.0), np.sqrt((2 * m + 1) / (2 * m)))
        b = np.sqrt((2 * n + 1) * (n + m - 1) * (n - m - 1) / ((n - m) * (n + m) * (2 * n - 3)))
    A = np.where(n > m, a, np.where(m > 0, d, 0.0))
    B = np.where(n >= m + 2, b, 0.0)

    n, m = _triangle_nm(nmax)
    q = (2 * n + 1) / (2 * n + 3)
    # for m = 0 the M&G sums have no 1/2 and no V_{n+1,m-1} term
    F1 = np.where(m == 0, np.sqrt(0.5 * q * (n + 1) * (n + 2)), 0.5 * np.sqrt(q * (n + m + 1) * (n + m + 2)))
    F2 = np.where(m == 0, 0.0, 0.5 * np.sqrt(np.where(m == 1, 2.0, 1.0) * q * (n - m + 1) * (n - m + 2)))
    F3 = np.sqrt(q * (n + m + 1) * (n - m + 1))
    return A, B, F1, F2, F3


def _block(kind, nmax, mmax, C, S):
    """Assemble the parameter block from packed triangles C, S of degree nmax."""
    header = np.array([kind, constants.MU_EARTH_M3_S2, constants.R_EARTH_M, nmax, mmax], dtype=float)
    return np.concatenate([header, C, S, *_recursion_tables(nmax)])


def gravity_block(model, degree=0, order=0, *, keep=None, j2=None):
    """Parameter block (1-D float64) of a gravity field, for the kernels of ``gravity_sh``.

    Parameters
    ----------
    model : {"kepler", "j2", "harmonics"}
        Point mass; point mass plus analytic J2; EGM2008 spherical harmonics.
    degree, order : int
        Maximum degree and order, "harmonics" only: 2 <= degree <= 120, 0 <= order <= degree.
    keep : iterable of (n, m), optional
        "harmonics" only: keep these coefficients (and the central C_00) and zero all others,
        e.g. ``keep=[(2, 0)]`` for a J2-only field evaluated by the harmonic recursion.
    j2 : float, optional
        "j2" only: the J2 to use instead of ``constants.J2_EGM96``.
    """
    if model not in MODELS:
        raise ValueError(f"`model` must be one of {MODELS}, got {model!r}")
    if model != "harmonics":
        if degree != 0 or order != 0 or keep is not None:
            raise ValueError(f"`degree`, `order` and `keep` apply only to model 'harmonics', not {model!r}")
        if model == "kepler":
            if j2 is not None:
                raise ValueError("`j2` applies only to model 'j2'")
            return _block(_k.KIND_KEPLER, 0, 0, np.array([1.0]), np.array([0.0]))
        j2 = constants.J2_EGM96 if j2 is None else float(j2)
        if not np.isfinite(j2):
            raise ValueError(f"`j2` must be finite, got {j2}")
        C = np.zeros(6)
        C[0] = 1.0
        C[3] = -j2 / np.sqrt(5.0)
        return _block(_k.KIND_J2, 2, 0, C, np.zeros(6))

    if j2 is not None:
        raise ValueError("`j2` applies only to model 'j2'")
    degree = _integer("degree", degree)
    order = _integer("order", order)
    if not 2 <= degree <= MAX_DEGREE:
        raise ValueError(f"`degree` must be in [2, {MAX_DEGREE}], got {degree}")
    if not 0 <= order <= degree:
        raise ValueError(f"`order` must be in [0, degree={degree}], got {order}")
    Cfull, Sfull = egm2008_coefficients()
    mask = np.zeros_like(Cfull, dtype=bool)
    if keep is None:
        mask[: degree + 1, : order + 1] = True
    else:
        mask[0, 0] = True
        for nm in keep:
            n, m = (_integer("keep", v) for v in nm)
            if not (0 <= m <= n <= degree and m <= order):
                raise ValueError(f"`keep` entry {(n, m)} is outside the field (degree={degree}, order={order})")
            mask[n, m] = True
    n, m = (v.astype(int) for v in _triangle_nm(degree))
    C = np.where(mask[n, m], Cfull[n, m], 0.0)
    S = np.where(mask[n, m], Sfull[n, m], 0.0)
    return _block(_k.KIND_HARMONICS, degree, order, C, S)


def _integer(name, value):
    if isinstance(value, bool):
        raise ValueError(f"`{name}` must be an integer, got {value!r}")
    try:
        return operator.index(value)
    except TypeError:
        raise ValueError(f"`{name}` must be an integer, got {value!r}") from None


def acceleration_eci(r_eci_m, theta_rad, block):
    """Gravitational acceleration (m/s^2) in the inertial frame, shape of ``r_eci_m``.

    r_eci_m : array_like, shape (3,) or (N, 3), inertial position (m).
    theta_rad : float or array_like, shape (N,), Earth rotation angle (rad), broadcast over rows.
    block : ndarray from ``gravity_block``.
    """
    r = np.asarray(r_eci_m, dtype=float)
    if r.ndim not in (1, 2) or r.shape[-1] != 3:
        raise ValueError(f"`r_eci_m` must have shape (3,) or (N, 3), got {r.shape}")
    rows = np.ascontiguousarray(r.reshape(-1, 3))
    theta = np.broadcast_to(np.asarray(theta_rad, dtype=float), rows.shape[:1])
    if not (np.all(np.isfinite(rows)) and np.all(np.isfinite(theta))):
        raise ValueError("`r_eci_m` and `theta_rad` must be finite")
    if np.any(np.einsum("ij,ij->i", rows, rows) == 0.0):
        raise ValueError("`r_eci_m` must not contain the origin")
    a = _k.gravity_accel_eci_many(rows, np.ascontiguousarray(theta), _checked(block))
    return a.reshape(r.shape)


def _checked(block):
    """The block as contiguous float64, with its length matching its header."""
    b = np.ascontiguousarray(block, dtype=float)
    if b.ndim != 1 or b.size < _k.HEADER:
        raise ValueError("`block` must be a 1-D array from gravity_block")
    nmax = int(b[GRAVITY_NMAX])
    expected = _k.HEADER + 5 * _k.tri(nmax) + 2 * _k.tri(nmax + 1)
    if b.size != expected:
        raise ValueError(f"`block` has {b.size} entries, its header (nmax={nmax}) needs {expected}")
    return b
