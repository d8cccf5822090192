"""Bare electrodynamic tether electrical model (OML): shells around physics/kernels/oml.py.

docs/physics.md, "Bare-tether electrical model (OML)"; the paper's Section 4 (eqs. 1-6). SI
throughout. Conventions:

- u_t points from the electron emitter (EE) to the far tip; E_m = (v_rel x B) . u_t.
  E_m > 0 is the passive (drag) mode, E_m < 0 the active (thrust) mode when a supply W_e > 0
  is on board, and the wrong polarity otherwise (``ElectricalHardware.wrong_polarity``).
- The current I(s) is positive along +u_t, s being the arc length from the emitter end
  (s = 0 at the EE, s = L at the far tip). In passive mode electrons collected near the far
  tip flow to the emitter, so the conventional current flows from the emitter towards the
  tip: I > 0. The force is F = integral I u x B ds and F . v_rel = -E_m integral I ds.
- Normalised results follow docs/physics.md: i = I/(sigma |E_m| A), phi = DeltaV/(|E_m| L*),
  xi_t = L_b/L*, and i_av = integral I ds / (sigma |E_m| A L) over the whole length
  L = L_b + L_ins (paper eq. 1 with |E_m|).

Three solvers:

- ``solve_straight(..., accurate=True)``: shooting on the tip bias with an adaptive
  Dormand-Prince integrator (rtol 1e-10) and Brent's method, and closed forms near the
  short-circuit equilibrium of long passive tethers where shooting cannot resolve the tip
  bias (physics/kernels/oml.py); i_av to ~1e-8.
- ``solve_straight(..., accurate=False)`` and the kernel ``oml.oml_fast(Em, N0, block)``: the
  fast path for the orbit integrator, interpolating tables of the normalised solution built
  once per hardware set by ``build_block`` (strategy in its docstring).
- ``solve_segments``: a polygonal (curved) tether, the same ODEs with each segment's own
  E_m,k and N0_k; the kernel ``oml.oml_segments`` is its core for right-hand sides. A
  near-straight tether with a supply on the short-circuit plateau (passive, xi_t > 4) cannot
  be shot in double precision; it gets the uniform tether with mean values, status
  "uniform-equivalent".
"""
from dataclasses import dataclass
from functools import lru_cache
import math

import numpy as np

from edt_exudyn import constants as C
from edt_exudyn.physics.kernels import oml

SIGMA_ALUMINIUM_S_M = 3.54e7                                    # Table 1
MU_ION = math.sqrt(C.ELECTRON_MASS_KG / C.OXYGEN_ION_MASS_KG)   # OML ion/electron ratio for O+, ~5.8e-3
WRONG_POLARITY_MODES = ("zero", "floating")
STATUS_NAMES = {oml.STATUS_EMITTING: "emitting", oml.STATUS_FLOATING: "floating", oml.STATUS_ZERO: "zero",
                oml.STATUS_UNIFORM_EQUIVALENT: "uniform-equivalent"}


@dataclass(frozen=True)
class TetherGeometry:
    """Tether cross section, bare length and conductivity.

    cross_section: "tape" (width_m x thickness_m) or "round" (radius_m). L_b_m: bare length (m),
    the part that collects; an insulated part belongs to ``ElectricalHardware.L_ins_m``.
    sigma_S_m: conductivity (S/m).
    """
    cross_section: str
    L_b_m: float
    sigma_S_m: float = SIGMA_ALUMINIUM_S_M
    width_m: float | None = None
    thickness_m: float | None = None
    radius_m: float | None = None

    def __post_init__(self):
        if self.cross_section == "tape":
            if not (self.width_m and self.thickness_m and self.width_m > 0 and self.thickness_m > 0):
                raise ValueError("`width_m` and `thickness_m` must be positive for a tape tether.")
        elif self.cross_section == "round":
            if not (self.radius_m and self.radius_m > 0):
                raise ValueError("`radius_m` must be positive for a round tether.")
        else:
            raise ValueError(f"`cross_section` must be 'tape' or 'round', got {self.cross_section!r}.")
        if not self.L_b_m > 0:
            raise ValueError(f"`L_b_m` must be positive, got {self.L_b_m}.")
        if not self.sigma_S_m > 0:
            raise ValueError(f"`sigma_S_m` must be positive, got {self.sigma_S_m}.")

    @classmethod
    def tape(cls, width_m, thickness_m, L_b_m, sigma_S_m=SIGMA_ALUMINIUM_S_M):
        return cls("tape", L_b_m, sigma_S_m, width_m=width_m, thickness_m=thickness_m)

    @classmethod
    def round(cls, radius_m, L_b_m, sigma_S_m=SIGMA_ALUMINIUM_S_M):
        return cls("round", L_b_m, sigma_S_m, radius_m=radius_m)

    @property
    def area_m2(self):
        if self.cross_section == "tape":
            return self.width_m * self.thickness_m
        return math.pi * self.radius_m ** 2

    @property
    def perimeter_m(self):
        if self.cross_section == "tape":
            return 2.0 * (self.width_m + self.thickness_m)
        return 2.0 * math.pi * self.radius_m

    @property
    def lstar_coefficient(self):
        """K in L* = K (|E_m| / N0^2)^(1/3) (SI), docs/physics.md eq. for L* (paper eq. 3)."""
        k = 9.0 * math.pi ** 2 * C.ELECTRON_MASS_KG * self.sigma_S_m ** 2 / (128.0 * C.ELEMENTARY_CHARGE_C ** 3)
        return (2.0 * self.area_m2 / self.perimeter_m) ** (2.0 / 3.0) * k ** (1.0 / 3.0)


@dataclass(frozen=True)
class ElectricalHardware:
    """Electrical hardware between the tether and the plasma.

    V_C_V: emitter potential drop (V, <= 0). R_ohm: series resistor. W_e_W: power supply (W).
    L_ins_m: insulated length between the bare segment and the emitter (m).
    wrong_polarity: "zero" (BETsMA, FLEX) or "floating" (EDTSim, TeMPEST) when E_m < 0 and
    W_e = 0. ion_collection: OML ion collection on cathodic bare parts (mu_i = sqrt(m_e/m_O+));
    off by default, as in the paper's eqs. (4)-(5).
    """
    V_C_V: float = 0.0
    R_ohm: float = 0.0
    W_e_W: float = 0.0
    L_ins_m: float = 0.0
    wrong_polarity: str = "zero"
    ion_collection: bool = False

    def __post_init__(self):
        if not self.V_C_V <= 0:
            raise ValueError(f"`V_C_V` must be <= 0 (an emitter drop), got {self.V_C_V}.")
        for name in ("R_ohm", "W_e_W", "L_ins_m"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"`{name}` must be >= 0, got {getattr(self, name)}.")
        if self.wrong_polarity not in WRONG_POLARITY_MODES:
            raise ValueError(f"`wrong_polarity` must be one of {WRONG_POLARITY_MODES}, got {self.wrong_polarity!r}.")

    @property
    def mu_i(self):
        return MU_ION if self.ion_collection else 0.0


def hardware_of(case) -> ElectricalHardware:
    """The electrical hardware of a case's ``electric`` section."""
    e = case.electric
    return ElectricalHardware(V_C_V=e.emitter_drop_V, R_ohm=e.resistance_ohm, W_e_W=e.supply_power_W,
                              L_ins_m=e.insulated_length_m, wrong_polarity=e.wrong_polarity,
                              ion_collection=e.ion_collection)


def characteristic_length_m(Em_V_m, N0_m3, geometry):
    """L* (m), docs/physics.md / paper eq. 3; broadcasts over arrays."""
    return geometry.lstar_coefficient * (np.abs(Em_V_m) / np.square(N0_m3)) ** (1.0 / 3.0)


def hardware_block(hardware, geometry, *, rtol=1e-6):
    """Flat float64 header of ``physics/kernels/oml.py`` (H_* layout) without tables: every fast-path
    call then runs the compiled solver at ``rtol``. Used by ``oml_segments`` as is."""
    blk = np.zeros(oml.H_SIZE)
    blk[oml.H_MAGIC] = oml.BLOCK_MAGIC
    blk[oml.H_LB] = geometry.L_b_m
    blk[oml.H_LINS] = hardware.L_ins_m
    blk[oml.H_SIGMA_A] = geometry.sigma_S_m * geometry.area_m2
    blk[oml.H_KSTAR] = geometry.lstar_coefficient
    blk[oml.H_VC] = hardware.V_C_V
    blk[oml.H_R] = hardware.R_ohm
    blk[oml.H_WE] = hardware.W_e_W
    blk[oml.H_MU] = hardware.mu_i
    blk[oml.H_WRONG] = 1.0 if hardware.wrong_polarity == "floating" else 0.0
    blk[oml.H_RTOL] = rtol
    blk[list(oml.H_TABLE_SLOTS)] = -1.0
    # tether type and current law: a bare tether under the standard law (current_laws.py sets others)
    blk[oml.H_TYPE] = oml.TYPE_BARE
    blk[oml.H_LAW] = oml.LAW_STANDARD
    blk[oml.H_R_HARDWARE] = hardware.R_ohm
    blk[oml.H_W_MAX] = hardware.W_e_W
    blk[oml.H_HARVEST_MAX] = math.inf
    blk[oml.H_PERIMETER] = geometry.perimeter_m
    blk[oml.H_CTRL_FRACTION] = 1.0
    return blk


# first-derivative weights (x 1/12h) at position p of a 5-point stencil
_D5 = np.array([[-25, 48, -36, 16, -3], [-3, -10, 18, -6, 1], [1, -8, 0, 8, -1],
                [-1, 6, -18, 10, 3], [3, -16, 36, -48, 25]], dtype=float) / 12.0


def _d4(f, h, axis):
    """df/dx on a uniform grid, 4th order, ENO stencil choice: at each node the 5-point stencil
    (among those containing it) with the smallest |4th difference|, so that a kink of the
    solution (e.g. the tip bias crossing zero) spoils only the cells that contain it."""
    f = np.moveaxis(f, axis, 0)
    n = f.shape[0]
    if n < 5:
        d = np.gradient(f, h, axis=0) if n > 1 else np.zeros_like(f)
        return np.moveaxis(d, 0, axis)
    d4 = np.abs(f[:-4] - 4 * f[1:-3] + 6 * f[2:-2] - 4 * f[3:-1] + f[4:])   # per stencil start
    d4 = np.where(np.isnan(d4), np.inf, d4)
    d = np.empty_like(f)
    for j in range(n):
        starts = np.arange(max(0, j - 4), min(j, n - 5) + 1)
        # prefer the centred stencil on ties (smooth regions): order candidates by |offset - 2|
        starts = starts[np.argsort(np.abs(j - starts - 2), kind="stable")]
        best = np.argmin(d4[starts], axis=0)
        s = starts[best]
        acc = np.zeros(f.shape[1:])
        for m in range(5):
            acc = acc + _D5[j - s, m] * np.take_along_axis(f, (s + m)[None, ...], axis=0)[0]
        d[j] = acc / h
    return np.moveaxis(d, 0, axis)


def _pack(xs, ys, vals, ytype, exact, q, cert_tol):
    """Header + Hermite node data + cell flags of a table with node values vals (nx, ny, T_NQ).
    exact: solver values at the cell centres; a cell whose interpolant misses them by more
    than cert_tol in the quantities q is flagged."""
    nq = oml.T_NQ
    dx = xs[1] - xs[0]
    dy = ys[1] - ys[0] if ys.size > 1 else 1.0
    node = np.zeros((xs.size, ys.size, nq, 4))
    node[..., 0] = vals
    node[..., 1] = _d4(vals, dx, 0)
    if ys.size > 1:
        node[..., 2] = _d4(vals, dy, 1)
        node[..., 3] = _d4(node[..., 1], dy, 1)
    head = np.zeros(oml.T_HEAD)
    head[[oml.T_NX, oml.T_NY, oml.T_X0, oml.T_DX, oml.T_Y0, oml.T_DY, oml.T_YTYPE]] = (
        xs.size, ys.size, xs[0], dx, ys[0], dy, ytype)
    xc = 0.5 * (xs[1:] + xs[:-1])
    yc = 0.5 * (ys[1:] + ys[:-1]) if ys.size > 1 else ys
    nflag = xc.size * yc.size
    table = np.concatenate([head, node.ravel(), np.zeros(nflag)])
    Xc, Yc = np.meshgrid(xc, yc, indexing="ij")
    interp = np.empty((Xc.size, nq))
    oml.table_values(table, 0, Xc.ravel(), Yc.ravel(), interp)
    err = np.abs(interp.reshape(exact.shape) - exact)
    bad = ~(np.max(err[..., q], axis=-1) <= cert_tol)         # NaN counts as bad
    table[-nflag:] = bad.ravel().astype(float)
    return table


def _table(blk, xs, ys, ytype, s, floating, cert_tol, rtol):
    """Tabulate with the compiled solver (nodes and cell centres) and pack the table."""
    vals = np.empty((xs.size, ys.size, oml.T_NQ))
    oml.tabulate(blk, xs, ys, ytype, s, floating, rtol, vals)
    xc = 0.5 * (xs[1:] + xs[:-1])
    yc = 0.5 * (ys[1:] + ys[:-1]) if ys.size > 1 else ys
    exact = np.empty((xc.size, yc.size, oml.T_NQ))
    oml.tabulate(blk, xc, yc, ytype, s, floating, rtol, exact)
    q = slice(0, 1) if floating and s < 0 else slice(0, 2)   # q1 is unused by E_m < 0 floating tables
    return _pack(xs, ys, vals, ytype, exact, q, cert_tol)


def _trajectory_table(xs, s, cert_tol, rtol):
    """1-D table of the (0, 0) trajectory at lengths exp(xs), certified at the cell centres."""
    zz = np.empty(2 * xs.size - 1)
    zz[0::2] = xs
    zz[1::2] = 0.5 * (xs[1:] + xs[:-1])
    vals = np.empty((zz.size, oml.T_NQ))
    oml.tabulate_trajectory(np.exp(zz), s, rtol, vals)
    return _pack(xs, np.zeros(1), vals[0::2, None, :], oml.Y_NONE, vals[1::2, None, :], slice(0, 3), cert_tol)


def _shooting_table(xs, Ps, s, cert_tol, rtol):
    """Shooting-map table on (ln xi_b, P = sqrt(phi0/xi_b)), certified at the cell centres."""
    vals = np.empty((xs.size, Ps.size, oml.T_NQ))
    oml.tabulate_shooting(xs, Ps, s, rtol, vals)
    xc = 0.5 * (xs[1:] + xs[:-1])
    pc = 0.5 * (Ps[1:] + Ps[:-1])
    exact = np.empty((xc.size, pc.size, oml.T_NQ))
    oml.tabulate_shooting(xc, pc, s, rtol, exact)
    return _pack(xs, Ps, vals, oml.Y_SQRT_TIP, exact, slice(0, 3), cert_tol)


def build_block(hardware, geometry, *, xi_range=(1e-3, 1e3), points_per_decade=12,
                Em_range_V_m=(2e-3, 1.0), Em_points_per_decade=12,
                q_range=(1e-5, 1.0 - 1e-4), q_step=0.25, cathodic_min=1e-6, tip_P_max=1.5, tip_P_points=25,
                cert_tol=5e-4, table_rtol=1e-9, rtol=1e-6):
    """Hardware header plus fast-path tables: the float64 block ``oml.oml_fast`` reads.

    Strategy. For fixed hardware the normalised parameters phi_C, r and w are functions of
    (E_m, N0), i.e. of xi_b = L_b/L* and |E_m|: r = (R sigma A/L_b) xi_b, phi_C = V_C xi_b/(|E_m| L_b),
    w = W_e xi_b/(E_m^2 sigma A L_b). So ln i_av and ln i_C are tabulated on X = ln xi_b and one
    second coordinate Y, with C1 bicubic Hermite interpolation (derivatives from 4th-order
    differences of the nodes), each node solved by the compiled shooting solver at table_rtol:
      - E_m > 0, V_C = W_e = 0: 1-D in X (r follows xi_b).
      - E_m > 0, V_C < 0, W_e = 0: Y = ln(-ln(1 - q)), q = phi_C/phi_thr, phi_thr the emitter-end
        bias below which the emitter cannot emit (-(L_b + L_ins)/L* without ions; the floating
        tether's end bias with ions, from a 1-D floating table). Y ~ ln q for small q (where
        i_C ~ 1 - q^(3/5) at xi_b = 4) and Y ~ ln ln(1/(1 - q)) towards the threshold q = 1,
        where the currents are power laws of 1 - q. Beyond the threshold the current is zero
        (no ions) or the floating tether's (ions), with no lookup in Y.
      - W_e > 0 (either sign of E_m): Y = ln |E_m|. In active mode without ions a cathodic tip
        (phi0 <= 0) makes the first -phi0 of the tether inert, so those solutions lie on one
        trajectory, the one leaving (i, phi) = (0, 0), at collecting length l = xi_b + phi0:
        it is tabulated in ln l from ``cathodic_min`` and the emitter condition solved as a
        1-D root in l. An anodic tip (phi0 > 0) is solved as a 1-D root in P = sqrt(phi0/xi_b)
        on the tabulated shooting map (i_C, phi_b, integral of i) of (xi_b, P), smooth in P,
        for P <= ``tip_P_max``. These two serve the cells of the (X, ln E) table that straddle
        the kink at phi0 = 0, where the collection of the tip switches on.
      - E_m < 0, W_e = 0: zero current, or the 1-D floating table (wrong_polarity "floating"
        with ions).
    Certification: after the build every cell is checked at its centre against the solver;
    a cell off by more than ``cert_tol`` in ln i_av or ln i_C (kinks of the solution: the
    xi_b = 4 plateau onset, the plateau family's ends with a supply) is flagged.
    Bounds: xi_b in ``xi_range``; q in ``q_range``; |E_m| in ``Em_range_V_m`` (V/m).
    Outside them, and in flagged cells (seeded with the interpolated tip bias), ``oml_fast``
    runs the compiled shooting solver at ``rtol`` instead (1e-6: i_av to ~1e-5; slower,
    never a wrong answer).
    """
    blk = hardware_block(hardware, geometry, rtol=rtol)
    nx = int(round(math.log10(xi_range[1] / xi_range[0]) * points_per_decade)) + 1
    xs = np.linspace(math.log(xi_range[0]), math.log(xi_range[1]), nx)
    one = np.zeros(1)
    nE = int(round(math.log10(Em_range_V_m[1] / Em_range_V_m[0]) * Em_points_per_decade)) + 1
    ys_E = np.linspace(math.log(Em_range_V_m[0]), math.log(Em_range_V_m[1]), nE)
    z0, z1 = math.log(-math.log1p(-q_range[0])), math.log(-math.log1p(-q_range[1]))
    ys_thr = np.linspace(z0, z1, int(math.ceil((z1 - z0) / q_step)) + 1)
    parts = [blk]
    offset = blk.size

    def add(slot, table):
        nonlocal offset
        blk[slot] = offset
        parts.append(table)
        offset += table.size

    ions = hardware.ion_collection
    if hardware.W_e_W > 0:
        add(oml.H_T_POS, _table(blk, xs, ys_E, oml.Y_LOG_E, 1.0, False, cert_tol, table_rtol))
        add(oml.H_T_NEG, _table(blk, xs, ys_E, oml.Y_LOG_E, -1.0, False, cert_tol, table_rtol))
        if not ions:
            nl = int(round(math.log10(xi_range[1] / cathodic_min) * 2 * points_per_decade)) + 1
            ls = np.linspace(math.log(cathodic_min), math.log(xi_range[1]), nl)
            add(oml.H_C_NEG, _trajectory_table(ls, -1.0, cert_tol * 1e-2, table_rtol))
            add(oml.H_S_NEG, _shooting_table(xs, np.linspace(0.0, tip_P_max, tip_P_points), -1.0,
                                             cert_tol * 0.2, table_rtol))
    else:
        if ions and hardware.V_C_V < 0:
            add(oml.H_F_POS, _table(blk, xs, one, oml.Y_NONE, 1.0, True, cert_tol, table_rtol))
        if hardware.V_C_V < 0:
            add(oml.H_T_POS, _table(blk, xs, ys_thr, oml.Y_THRESHOLD, 1.0, False, cert_tol, table_rtol))
        else:
            add(oml.H_T_POS, _table(blk, xs, one, oml.Y_NONE, 1.0, False, cert_tol, table_rtol))
        if ions and hardware.wrong_polarity == "floating":
            add(oml.H_F_NEG, _table(blk, xs, one, oml.Y_NONE, -1.0, True, cert_tol, table_rtol))
    return np.concatenate(parts)


@lru_cache(maxsize=32)
def fast_block(hardware, geometry):
    """``build_block`` with default bounds, built once per (hardware, geometry) and cached.
    The array is shared: do not modify it (it stays writeable because a read-only array is
    another numba type, which would compile every table kernel twice)."""
    return build_block(hardware, geometry)


@dataclass(frozen=True)
class StraightSolution:
    """Straight-tether OML solution. Arrays run along s, the arc length from the emitter end.

    Normalised: xi_t = L_b/L*, phi_c = V_C/(|E_m| L*), r, w, i_av (whole length), i_C, tip_bias
    = phi at the far tip. Dimensional: Lstar_m, I_C_A, I_av_A (mean over the whole length),
    tip_bias_V, s_m, I_A (along +u_t), DeltaV_V (tether minus plasma potential). status:
    "emitting", "floating" or "zero". Profiles and tip bias are None from the fast path.
    """
    Em_V_m: float
    N0_m3: float
    Lstar_m: float
    xi_t: float
    phi_c: float
    r: float
    w: float
    i_av: float
    i_C: float
    I_C_A: float
    I_av_A: float
    status: str
    tip_bias: float | None = None
    tip_bias_V: float | None = None
    s_m: np.ndarray | None = None
    I_A: np.ndarray | None = None
    DeltaV_V: np.ndarray | None = None


def _check_mode(mode, Em_V_m, hardware):
    if mode not in ("auto", "passive", "active"):
        raise ValueError(f"`mode` must be 'auto', 'passive' or 'active', got {mode!r}.")
    if mode == "passive" and not Em_V_m > 0:
        raise ValueError(f"`mode` 'passive' needs E_m > 0, got `Em_V_m` = {Em_V_m}.")
    if mode == "active" and not (Em_V_m < 0 and hardware.W_e_W > 0):
        raise ValueError(f"`mode` 'active' needs E_m < 0 and W_e_W > 0, got `Em_V_m` = {Em_V_m}, "
                         f"`W_e_W` = {hardware.W_e_W}.")


def solve_straight(Em_V_m, N0_m3, hardware, geometry, *, mode="auto", accurate=True, n_points=201,
                   rtol=1e-10):
    """OML current and bias along a straight tether.

    Em_V_m: E_m = (v_rel x B) . u_t (V/m); N0_m3: electron density (m^-3).
    mode: "auto" (the sign of E_m and W_e decide), or "passive"/"active" to assert the mode
    the case expects (ValueError if E_m disagrees). accurate: True runs the shooting solver
    at ``rtol`` and returns profiles at ``n_points`` points; False uses the fast path
    (``fast_block``), without profiles. Returns a StraightSolution.
    """
    Em = float(Em_V_m)
    N0 = float(N0_m3)
    if not (math.isfinite(Em) and math.isfinite(N0) and N0 >= 0):
        raise ValueError(f"`Em_V_m` must be finite and `N0_m3` finite and >= 0, got {Em}, {N0}.")
    _check_mode(mode, Em, hardware)
    sA = geometry.sigma_S_m * geometry.area_m2
    L = geometry.L_b_m + hardware.L_ins_m
    if Em == 0.0 or N0 == 0.0:
        z = np.zeros(n_points) if accurate else None
        return StraightSolution(Em, N0, math.inf if Em else 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                "zero", None, None, np.linspace(0, L, n_points) if accurate else None, z, z)
    blk = hardware_block(hardware, geometry) if accurate else fast_block(hardware, geometry)
    Lstar, xi_b, xi_ins, s, phi_C, r, w = oml.normalised_parameters(Em, N0, blk)
    Iunit = sA * abs(Em)
    if not accurate:
        i_av, i_C, _, _, _ = oml.oml_fast(Em, N0, blk)
        status = "zero" if i_av == 0.0 else ("emitting" if i_C > 0 else "floating")
        return StraightSolution(Em, N0, Lstar, xi_b, phi_C, r, w, i_av, i_C, i_C * Iunit, i_av * Iunit, status)
    npc = 2 if xi_ins > 0 else 1
    prof, i_av, i_C, phi0, phiE, status = oml.oml_straight_profile(
        xi_b, xi_ins, s, phi_C, r, w, hardware.mu_i, blk[oml.H_WRONG], rtol, max(1, (n_points - 1) // npc))
    x_m = prof[:, 0] * Lstar
    return StraightSolution(
        Em, N0, Lstar, xi_b, phi_C, r, w, i_av, i_C, i_C * Iunit, i_av * Iunit, STATUS_NAMES[status],
        phi0, phi0 * abs(Em) * Lstar,
        (L - x_m)[::-1].copy(), (prof[:, 1] * Iunit)[::-1].copy(), (prof[:, 2] * abs(Em) * Lstar)[::-1].copy())


@dataclass(frozen=True)
class SegmentSolution:
    """Segment-wise (curved tether) OML solution.

    Per segment: Em_V_m (n,), J0_A_m (n,) = integral of I ds, J1_A_m2 (n,) = integral of
    I (s - s_k) ds. Profiles along s from the emitter: s_m, I_A (along +u_k), DeltaV_V.
    force_N, torque_N_m (about ``ref_point_m``); i_av normalised with |E_ref|, the
    length-weighted mean E_m,k; I_av_A, I_C_A; tip_bias (normalised); status.
    """
    Em_V_m: np.ndarray
    J0_A_m: np.ndarray
    J1_A_m2: np.ndarray
    s_m: np.ndarray
    I_A: np.ndarray
    DeltaV_V: np.ndarray
    force_N: np.ndarray
    torque_N_m: np.ndarray
    i_av: float
    I_av_A: float
    I_C_A: float
    Eref_V_m: float
    Lstar_m: float
    tip_bias: float
    status: str


def solve_segments(nodes_m, v_rel_m_s, B_T, N0_m3, hardware, geometry, *, ref_point_m=None,
                   n_sub=8, rtol=1e-10):
    """OML solution on a polygonal tether; segment k joins nodes k and k+1.

    nodes_m (n+1, 3): node 0 at the emitter end, node n at the far tip. v_rel_m_s (n, 3),
    B_T (n, 3), N0_m3 (n,) or scalar: values on each segment (a (3,) v_rel or B is used for
    all segments). ref_point_m (3,): torque reference (default node 0). The insulated length
    is the fraction L_ins/(L_b + L_ins) of the arc length next to the emitter. Profiles have
    n_sub points per piece. Returns a SegmentSolution.
    """
    nodes = np.ascontiguousarray(nodes_m, dtype=float)
    if nodes.ndim != 2 or nodes.shape[1] != 3 or nodes.shape[0] < 2:
        raise ValueError(f"`nodes_m` must have shape (n+1, 3) with n >= 1, got {nodes.shape}.")
    n = nodes.shape[0] - 1
    seg_len = np.linalg.norm(np.diff(nodes, axis=0), axis=1)
    if not np.all(seg_len > 0):
        raise ValueError("`nodes_m` must not repeat consecutive nodes (zero-length segment).")
    v = np.ascontiguousarray(np.broadcast_to(v_rel_m_s, (n, 3)), dtype=float)
    B = np.ascontiguousarray(np.broadcast_to(B_T, (n, 3)), dtype=float)
    N0 = np.ascontiguousarray(np.broadcast_to(N0_m3, (n,)), dtype=float)
    for name, arr in (("nodes_m", nodes), ("v_rel_m_s", v), ("B_T", B), ("N0_m3", N0)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"`{name}` must be finite.")
    ref = nodes[0] if ref_point_m is None else np.asarray(ref_point_m, dtype=float)
    blk = hardware_block(hardware, geometry)
    J0 = np.zeros(n)
    J1 = np.zeros(n)
    F = np.zeros(3)
    T = np.zeros(3)
    i_av, I_C, I_av, phi0, status = oml.oml_segments(nodes, v, B, N0, blk, ref, math.nan, rtol, J0, J1, F, T)
    prof, Ek, Lstar, Eref, phi0, status = oml.oml_segments_profile(nodes, v, B, N0, blk, rtol, n_sub)
    Ltot = seg_len.sum()
    if prof.shape[0] == 0:          # E_ref = 0 or no plasma: no normalisation, zero current
        s_m = np.concatenate([[0.0], np.cumsum(seg_len)])
        return SegmentSolution(Ek, J0, J1, s_m, np.zeros_like(s_m), np.full_like(s_m, np.nan), F, T,
                               0.0, 0.0, 0.0, Eref, Lstar, phi0, STATUS_NAMES[status])
    sA = geometry.sigma_S_m * geometry.area_m2
    return SegmentSolution(Ek, J0, J1, (Ltot - prof[:, 0] * Lstar)[::-1].copy(),
                           (prof[:, 1] * sA * abs(Eref))[::-1].copy(),
                           (prof[:, 2] * abs(Eref) * Lstar)[::-1].copy(), F, T, i_av, I_av, I_C, Eref, Lstar,
                           phi0, STATUS_NAMES[status])


def lorentz_force_straight(I_av_A, L_m, u_t, B_T):
    """F = I_av L u_t x B (N), I_av positive along +u_t (emitter to far tip); see the kernel."""
    return oml.lorentz_force_straight(float(I_av_A), float(L_m), np.asarray(u_t, dtype=float),
                                      np.asarray(B_T, dtype=float))
