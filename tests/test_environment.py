"""The environment columns of a run, end to end (case -> frames -> kernels -> CSV columns),
against the reference libraries called directly at the output states, and the motional
field against the hand-checked equatorial case."""
import math

import numpy as np
import pytest

import edt_exudyn as edt
from edt_exudyn import constants as C
from edt_exudyn.physics.atmosphere import density_kg_m3
from edt_exudyn.physics.environment import space_weather
from edt_exudyn.physics.ionosphere import electron_density_m3


@pytest.fixture(scope="module")
def ope9():
    return edt.run_case("OPE9", {"simulation.duration_days": 0.25, "simulation.output_step_s": 120.0})




def test_magnetic_columns_match_ppigrf(ope9):
    # Reference: ppigrf (IGRF-14) at the same geocentric points; the test rotates with its
    # own GMST (IAU-82) and converts ppigrf's (r, theta, phi) components itself
    import ppigrf
    res = ope9
    idx = np.arange(0, res["t_s"].size, 9)
    t = res["t_s"][idx]
    jd0 = 2451544.5
    tu = (jd0 - 2451545.0) / 36525.0
    gmst0 = math.radians(((67310.54841 + (876600 * 3600 + 8640184.812866) * tu + 0.093104 * tu**2) % 86400) / 240.0)
    theta = gmst0 + C.OMEGA_EARTH_RAD_S * t
    x, y, z = res["x_m"][idx], res["y_m"][idx], res["z_m"][idx]
    xe, ye = np.cos(theta) * x + np.sin(theta) * y, -np.sin(theta) * x + np.cos(theta) * y
    r = np.sqrt(xe**2 + ye**2 + z**2)
    colat = np.degrees(np.arccos(z / r))
    lon = np.degrees(np.arctan2(ye, xe))
    import datetime as dt
    worst = 0.0
    for k in range(t.size):
        date = dt.datetime(2000, 1, 1) + dt.timedelta(seconds=float(t[k]))
        Br, Bt, Bp = (np.ravel(b)[0] * 1e-9 for b in ppigrf.igrf_gc(r[k] / 1e3, colat[k], lon[k], date))
        th, ph = math.radians(colat[k]), math.radians(lon[k])
        er = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
        et = np.array([math.cos(th) * math.cos(ph), math.cos(th) * math.sin(ph), -math.sin(th)])
        ep = np.array([-math.sin(ph), math.cos(ph), 0.0])
        b_ecef = Br * er + Bt * et + Bp * ep
        c, s = math.cos(theta[k]), math.sin(theta[k])
        b_eci = np.array([c * b_ecef[0] - s * b_ecef[1], s * b_ecef[0] + c * b_ecef[1], b_ecef[2]])
        got = np.array([res["Bx_T"][idx[k]], res["By_T"][idx[k]], res["Bz_T"][idx[k]]])
        worst = max(worst, np.max(np.abs(got - b_eci)))
    # 1 nT, less the secular variation ppigrf interpolates within a day (far below it)
    assert worst < 1e-9


def test_density_columns_match_direct_pyiri_and_pymsis(ope9):
    # Reference: PyIRI and pymsis called directly at the output points (median 1 %, worst 5 %)
    res = ope9
    idx = np.arange(0, res["t_s"].size, 3)
    jd = res.case.epoch_jd + res["t_s"][idx] / 86400.0
    args = (jd, res["lat_deg"][idx], res["lon_deg"][idx], res["alt_m"][idx] / 1e3, space_weather(res.case))
    for col, ref in (("ne_m3", electron_density_m3(*args)), ("rho_kg_m3", density_kg_m3(*args))):
        rel = np.abs(res[col][idx] / ref - 1)
        assert np.median(rel) < 0.01 and rel.max() < 0.05, (col, np.median(rel), rel.max())


def test_motional_field_sign_and_magnitude_prograde_equatorial():
    # Hand check: prograde equatorial orbit, u_t = r/r (emitter below, far tip above). The
    # field at the dip equator points north, v_rel east: v_rel x B points up, so E_m > 0 and
    # close to |v_rel| |B| (B is nearly horizontal and normal to v_rel there)
    res = edt.run_case("OPE3", {"simulation.duration_days": 0.1})
    v = np.column_stack([res["vx_m_s"], res["vy_m_s"], res["vz_m_s"]])
    r = np.column_stack([res["x_m"], res["y_m"], res["z_m"]])
    v_rel = v - np.cross([0.0, 0.0, C.OMEGA_EARTH_RAD_S], r)
    B = np.column_stack([res["Bx_T"], res["By_T"], res["Bz_T"]])
    scale = np.linalg.norm(v_rel, axis=1) * np.linalg.norm(B, axis=1)
    assert np.all(res["Em_V_m"] > 0)
    ratio = res["Em_V_m"] / scale
    assert 0.8 < np.median(ratio) <= 1.0 and ratio.min() > 0.5
    # and it is the definition, recomputed here from the output columns
    em = np.sum(np.cross(v_rel, B) * r / np.linalg.norm(r, axis=1)[:, None], axis=1)
    np.testing.assert_allclose(res["Em_V_m"], em, rtol=1e-9)
