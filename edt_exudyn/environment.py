"""The environment and the tether hardware of a case, as the parameter blocks of the
right-hand side (kernels/layout.py), and the environment columns of the time series.

Strategy (the integrator evaluates these tens of thousands of times per simulated day):
the magnetic field is evaluated exactly in the kernel at every call (IGRF degree 13,
~0.6 us); the electron density (PyIRI) and the neutral density (NRLMSISE-00 through
pymsis) are tabulated once per run span on a (UT, latitude, local time) grid and
interpolated in the kernel (kernels/env_tables.py; the tables are cached on disk, so the
runs of a sweep share them); the OML current comes from the tables of the fast path
(electrical.fast_block). The space-weather indices are those of the case (the benchmark
pins the CelesTrak values of 2000-01-01) or of a CelesTrak-format file, never fetched.
IRI is driven with the 81-day centred mean F10.7 (its coefficients are defined for
smoothed solar activity).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import space_weather as spw
from .errors import CaseError

NEEDS_ENVIRONMENT = ("environment.enabled", "perturbations.lorentz", "perturbations.drag", "perturbations.tether_drag")


def needs_environment(case) -> bool:
    return any(case[k] for k in NEEDS_ENVIRONMENT)


def space_weather(case):
    env = case.values["environment"]
    if env["space_weather_file"]:
        try:
            return spw.from_celestrak_csv(env["space_weather_file"])
        except spw.SpaceWeatherError as exc:
            raise CaseError(case.path, "environment.space_weather_file", str(exc)) from None
    return spw.SpaceWeather(env["f107_sfu"], env["f107_81day_sfu"], env["ap"], tuple(env["ap_3h"]))


def _span_jd(case):
    jd0 = case.epoch_jd
    return jd0, jd0 + max(case["simulation.duration_days"], 1.0 / 24.0)


def magnetic_block(case):
    from .magnetic import field_block
    return field_block(case["environment.magnetic"], case.epoch_jd)


def density_blocks(case):
    """(electron-density block, neutral-density block) over the run span."""
    from .atmosphere import NeutralDensityTable
    from .ionosphere import ElectronDensityTable

    sw = space_weather(case)
    jd0, jd1 = _span_jd(case)
    try:
        iono = ElectronDensityTable.build(jd0, jd1, sw)
        atmo = NeutralDensityTable.build(jd0, jd1, sw, version=0 if case["environment.atmosphere"] == "nrlmsise00" else 2.1)
    except spw.SpaceWeatherError as exc:
        raise CaseError(case.path, "environment.space_weather_file", str(exc)) from None
    return iono.block, atmo.block


def tether_geometry(case):
    from .electrical import TetherGeometry
    t = case.values["tether"]
    if t["cross_section"] == "tape":
        return TetherGeometry.tape(t["width_m"], t["thickness_m"], t["length_m"], t["conductivity_S_m"])
    return TetherGeometry.round(t["radius_m"], t["length_m"], t["conductivity_S_m"])


def electrical_hardware(case):
    from .electrical import ElectricalHardware
    e = case.values["electric"]
    return ElectricalHardware(V_C_V=e["emitter_drop_V"], R_ohm=e["resistance_ohm"], W_e_W=e["supply_power_W"],
                              L_ins_m=e["insulated_length_m"], wrong_polarity=e["wrong_polarity"],
                              ion_collection=e["ion_collection"])


def electrical_block(case):
    """The hardware, tether type and current law of the case as one block (current_laws.py)."""
    from .current_laws import electrical_block as block
    return block(case)


def tether_total_length_m(case) -> float:
    return case["tether.length_m"] + case["electric.insulated_length_m"]


def tether_width_m(case) -> float:
    """Width of the tether's projected area for drag: the tape width or the diameter."""
    return case["tether.width_m"] if case["tether.cross_section"] == "tape" else 2.0 * case["tether.radius_m"]
