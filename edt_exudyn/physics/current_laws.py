"""Current-control laws (``electric.control``) and tether types (``tether.type``): the
registry the engine reads (docs/electrical.md, "Current laws", "Tether types").

A law is one ``CurrentLaw`` entry: its compiled kind (physics/kernels/oml_layout.py, LAW_*), the
case keys it reads, and ``configure(case, hardware) -> (hardware, header)``, which returns
the hardware whose fast-path tables the law solves with (a fixed load resistor or a fixed
supply is simply part of it) and the header entries (physics/kernels/oml_layout.py, H_*) the
compiled law reads. The compiled side is one branch of ``physics/kernels/oml_laws.apply_law``; a law
that only changes the hardware (``harvest``, ``constant_power``) needs no kernel at all.
Adding a law: one entry here, its branch in apply_law if its emitter condition is new, its
tests (tests/test_current_laws.py), and its row of the README's capability table.

``electrical_block(case)`` builds the float64 block of the right-hand side from the case's
hardware, tether type and law; every path (point mass, rigid bar, flexible) reads it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Callable

import numpy as np

from edt_exudyn import constants as C
from edt_exudyn.physics.kernels import oml_layout
from edt_exudyn.physics.kernels.shadow import AU_M, SHADOW_CONICAL, SHADOW_CYLINDRICAL, SHADOW_NONE, SUN_RADIUS_M

SHADOW_MODELS = {"none": SHADOW_NONE, "cylindrical": SHADOW_CYLINDRICAL, "conical": SHADOW_CONICAL}
SUN_TEMPERATURE_K = 5772.0          # IAU 2015 nominal effective temperature
PLANCK_J_S = 6.62607015e-34
BOLTZMANN_J_K = 1.380649e-23
LIGHT_M_S = 299792458.0


@dataclass(frozen=True)
class CurrentLaw:
    name: str
    kind: int                  # physics/kernels/oml_layout.py LAW_*
    positive: tuple            # electric.* keys that must be > 0 with this law (case.py checks them)
    configure: Callable        # (case, hardware) -> (hardware, {H_*: value})
    required: tuple = ()       # electric.* keys that must be set (not None) with this law


def _standard(case, hw):
    return hw, {}


def _current_limit(case, hw):
    return hw, {oml_layout.H_I_LIMIT: case.electric.current_limit_A}


def _harvest(case, hw):
    # the load is in series with the hardware's resistor: the tables include it
    return replace(hw, R_ohm=hw.R_ohm + case.electric.load_resistance_ohm), {
        oml_layout.H_R_LOAD: case.electric.load_resistance_ohm, oml_layout.H_R_HARDWARE: hw.R_ohm}


def _harvest_optimal(case, hw):
    cap = case.electric.harvest_max_W
    return hw, {oml_layout.H_HARVEST_MAX: cap if cap > 0.0 else math.inf}


def _constant_current(case, hw):
    return hw, {oml_layout.H_I_SET: case.electric.current_set_A, oml_layout.H_W_MAX: hw.W_e_W}


def _constant_power(case, hw):
    return replace(hw, W_e_W=case.electric.power_set_W), {}


def _station_keeping(case, hw):
    j2 = 0.0 if case.perturbations.gravity == "kepler" else C.J2_EGM96
    return hw, {oml_layout.H_SK_TARGET: case.electric.sk_target_m, oml_layout.H_SK_BAND: case.electric.sk_band_m,
                oml_layout.H_W_MAX: hw.W_e_W, oml_layout.H_GM: C.MU_EARTH_M3_S2, oml_layout.H_SK_J2: j2}


def _libration_suppression(case, hw):
    return hw, {oml_layout.H_CTRL_FRACTION: 1.0}


# each law: what it does, and the test that backs its capability row (docs/electrical.md)
LAWS = {law.name: law for law in (
    # fixed V_C, R and W_e (passive, active, wrong polarity); test_electrical.py
    CurrentLaw("standard", oml_layout.LAW_STANDARD, (), _standard),
    # a variable resistor caps the emitter current at current_limit_A;
    # test_current_laws.py::test_current_limit_never_exceeded
    CurrentLaw("current_limit", oml_layout.LAW_CURRENT_LIMIT, ("current_limit_A",), _current_limit),
    # a load resistor in series harvests R_L I_C^2; test_current_laws.py::test_harvest_is_series_load
    CurrentLaw("harvest", oml_layout.LAW_HARVEST, ("load_resistance_ohm",), _harvest),
    # the load that maximises harvested power at each instant (capped at harvest_max_W; 0: no cap);
    # test_current_laws.py::test_harvest_optimal_against_scan
    CurrentLaw("harvest_optimal", oml_layout.LAW_HARVEST_OPTIMAL, (), _harvest_optimal),
    # R(t) (passive) or W_e(t) (active) holds current_set_A where feasible;
    # test_current_laws.py::test_constant_current
    CurrentLaw("constant_current", oml_layout.LAW_CONSTANT_CURRENT, ("current_set_A",), _constant_current),
    # the supply delivers power_set_W (active, or passive with a supply);
    # test_current_laws.py::test_constant_power_energy_balance
    CurrentLaw("constant_power", oml_layout.LAW_CONSTANT_POWER, ("power_set_W",), _constant_power),
    # throttled thrust holds the energy semi-major axis in the band (active); test_current_laws.py::test_station_keeping
    CurrentLaw("station_keeping", oml_layout.LAW_STATION_KEEPING, ("supply_power_W",), _station_keeping,
               required=("sk_target_km",)),
    # a resistor law cuts the current while the Lorentz torque pumps libration; test_current_laws.py::test_libration_law
    CurrentLaw("libration_suppression", oml_layout.LAW_LIBRATION_SUPPRESSION, ("libration_limit_deg",),
               _libration_suppression),
)}
LAW_NAMES = tuple(LAWS)
TETHER_TYPES = ("bare", "lwt", "bpt")


# ---- tether-type physics -------------------------------------------------------------------------
def thermionic_current_density_A_m2(work_function_eV, temperature_K, richardson_A_m2_K2):
    """Richardson-Dushman law j = A_R T^2 exp(-W / (k T)) (A/m^2)."""
    w = work_function_eV * C.ELEMENTARY_CHARGE_C
    return richardson_A_m2_K2 * temperature_K ** 2 * math.exp(-w / (BOLTZMANN_J_K * temperature_K))


@lru_cache(maxsize=16)
def solar_photon_flux_above_m2_s(threshold_eV):
    """Photons per m^2 s at 1 AU with energy above ``threshold_eV``: the Sun as a black body at
    SUN_TEMPERATURE_K, pi (R_sun/AU)^2 integral of 2 nu^2/c^2 / (exp(h nu/kT) - 1) d nu."""
    from scipy.integrate import quad
    kT = BOLTZMANN_J_K * SUN_TEMPERATURE_K
    x0 = threshold_eV * C.ELEMENTARY_CHARGE_C / kT
    integral = quad(lambda x: x * x / math.expm1(x) if x > 0 else 0.0, x0, max(x0, 0.0) + 60.0, limit=200)[0]
    return math.pi * (SUN_RADIUS_M / AU_M) ** 2 * 2.0 * (kT / PLANCK_J_S) ** 3 / LIGHT_M_S ** 2 * integral


def photoemission_current_density_A_m2(work_function_eV, yield_per_photon):
    """j_ph = e Y Phi(E > W) (A/m^2) in full sunlight, the tether's projected area taken as its
    emitting perimeter divided by pi (a round tether's diameter; the orientation average)."""
    return C.ELEMENTARY_CHARGE_C * yield_per_photon * solar_photon_flux_above_m2_s(work_function_eV) / math.pi


def tether_type_header(case) -> dict:
    t = case.tether
    head = {oml_layout.H_TYPE: {"bare": oml_layout.TYPE_BARE, "lwt": oml_layout.TYPE_LWT, "bpt": oml_layout.TYPE_BPT}[t.type],
            oml_layout.H_SHADOW: SHADOW_MODELS[t.shadow] if t.type != "bare" else SHADOW_NONE, oml_layout.H_JD0: case.epoch_jd}
    if t.type == "lwt":
        head[oml_layout.H_J_THERMIONIC] = thermionic_current_density_A_m2(t.work_function_eV, t.temperature_K,
                                                                 t.richardson_A_m2_K2)
        head[oml_layout.H_J_PHOTO] = photoemission_current_density_A_m2(t.work_function_eV, t.photoemission_yield)
    if t.type == "bpt":
        head[oml_layout.H_PV_POWER] = t.pv_power_W
    return head


def _with_header(blk, header):
    blk = np.array(blk)
    for slot, value in header.items():
        blk[slot] = value
    return blk


def electrical_block(case):
    """The electrical block of a case: the fast-path tables of the hardware the law solves with,
    the tether type and the law in its header; BPT appends the unbiased tether's block (its
    umbra) at H_ECLIPSE_BLOCK. A fresh array per call: controllers may write its H_CTRL_* slots."""
    from edt_exudyn.physics.electrical import fast_block, hardware_block, hardware_of
    hw = hardware_of(case)
    geom = case.tether_geometry
    law = LAWS[case.electric.control]
    hw_law, header = law.configure(case, hw)
    header = {oml_layout.H_LAW: float(law.kind), **tether_type_header(case), **header}
    if case.tether.type == "lwt":
        # no emitter: tables of the emitting floating tether, the compiled solver off them
        return _with_header(lwt_block(hw_law, geom), header)
    if case.tether.type == "bpt":
        sunlit = fast_block(replace(hw_law, W_e_W=case.tether.pv_power_W), geom)
        umbra = fast_block(hw_law, geom)
        # the umbra block is read as blk[offset:], so its own table offsets stay valid
        blk = np.concatenate([_with_header(sunlit, header), umbra])
        blk[oml_layout.H_ECLIPSE_BLOCK] = sunlit.size
        return blk
    return _with_header(fast_block(hw_law, geom), header)



@lru_cache(maxsize=8)
def lwt_block(hardware, geometry, *, xi_range=(1e-3, 1e3), em_range=(1e-4, 1e3), points_per_decade=10,
              cert_tol=5e-4, table_rtol=1e-9):
    """Hardware header plus the LWT tables (read-only use, as electrical.fast_block): ln |i_av|
    on X = ln xi_b and Y = ln em, em = p j L* / (sigma A |E_m|) the normalised emission, for
    E_m > 0 (H_T_POS) and E_m < 0 (H_T_NEG), C1 bicubic and certified at the cell centres
    like the bare tether's tables (electrical.build_block); off them, in flagged cells and
    without emission the compiled solver runs. Without ion collection no tables: the straight
    LWT has a closed form (physics/kernels/oml_closed.lwt_floating)."""
    from edt_exudyn.physics.electrical import _pack, hardware_block
    from edt_exudyn.physics.kernels.oml_laws import tabulate_lwt
    blk = hardware_block(hardware, geometry)
    if not hardware.ion_collection:
        return blk            # without ions the straight LWT is solved in closed form
    nx = int(round(math.log10(xi_range[1] / xi_range[0]) * points_per_decade)) + 1
    ny = int(round(math.log10(em_range[1] / em_range[0]) * points_per_decade)) + 1
    xs = np.linspace(math.log(xi_range[0]), math.log(xi_range[1]), nx)
    ys = np.linspace(math.log(em_range[0]), math.log(em_range[1]), ny)
    xc, yc = 0.5 * (xs[1:] + xs[:-1]), 0.5 * (ys[1:] + ys[:-1])
    parts = [blk]
    offset = blk.size
    for slot, s in ((oml_layout.H_T_POS, 1.0), (oml_layout.H_T_NEG, -1.0)):
        vals = np.empty((nx, ny, oml_layout.T_NQ))
        exact = np.empty((nx - 1, ny - 1, oml_layout.T_NQ))
        tabulate_lwt(blk, xs, ys, s, table_rtol, vals)
        tabulate_lwt(blk, xc, yc, s, table_rtol, exact)
        table = _pack(xs, ys, vals, oml_layout.Y_LOG_EMISSION, exact, slice(0, 1), cert_tol)
        blk[slot] = offset
        parts.append(table)
        offset += table.size
    return np.concatenate(parts)
