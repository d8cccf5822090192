"""Test-wide fixtures. Tests run offline by construction (style practice 9): a hidden
download fails loudly instead of slowing CI down.

Built environment tables go to the normal cache ($EDT_EXUDYN_CACHE): the numba kernel
cache lives there too, and subprocesses started by tests must find it, so the variable is
left alone here (tables are keyed by their inputs, so a shared cache cannot go stale)."""
import math
import socket

import numpy as np
import pymsis.msis
import pytest

from edt_exudyn import constants as C
from edt_exudyn.physics.kernels.frames import geodetic_from_ecef, gmst_rad

_connect = socket.socket.connect
_connect_ex = socket.socket.connect_ex


def _local(sock, address) -> bool:
    """Unix sockets and loopback stay allowed (local worker pools talk through them)."""
    if sock.family == getattr(socket, "AF_UNIX", None):
        return True
    return isinstance(address, tuple) and address[0] in ("127.0.0.1", "::1", "localhost")


def _refuse(address):
    raise RuntimeError(f"network access attempted in a test: connect({address!r}); "
                       "the package must never download at run time")


@pytest.fixture(autouse=True)
def _offline(monkeypatch):
    """Fail every non-local socket connection, and any pymsis space-weather lookup."""
    def connect(self, address):
        return _connect(self, address) if _local(self, address) else _refuse(address)

    def connect_ex(self, address):
        return _connect_ex(self, address) if _local(self, address) else _refuse(address)

    def no_lookup(*args, **kwargs):
        raise RuntimeError("pymsis looked up space weather itself: every index must be passed explicitly")

    monkeypatch.setattr(socket.socket, "connect", connect)
    monkeypatch.setattr(socket.socket, "connect_ex", connect_ex)
    monkeypatch.setattr(pymsis.msis, "get_f107_ap", no_lookup)


@pytest.fixture
def ope9_track():
    """Points of an OPE9-like orbit: circular, H = 600 km, i = 75 deg, RAAN = argument of
    latitude = 0 at the epoch 2000-01-01T00:00 UTC, Keplerian motion, Earth turning at
    omega_E from GMST(epoch). Returns f(n, days=1, h_km=600, seed=0) -> (t_s, lat_rad,
    lon_rad, alt_m), n random times in [0, days)."""
    def make(n, days=1.0, h_km=600.0, seed=0):
        t = np.sort(np.random.default_rng(seed).uniform(0.0, days * 86400.0, n))
        a = C.R_EARTH_M + h_km * 1e3
        u = math.sqrt(C.MU_EARTH_M3_S2 / a**3) * t
        inc = math.radians(75.0)
        x, y, z = a * np.cos(u), a * np.sin(u) * math.cos(inc), a * np.sin(u) * math.sin(inc)
        theta = gmst_rad(C.JD_J2000 - 0.5) + C.OMEGA_EARTH_RAD_S * t
        xe, ye = np.cos(theta) * x + np.sin(theta) * y, -np.sin(theta) * x + np.cos(theta) * y
        geo = np.array([geodetic_from_ecef(xe[i], ye[i], z[i], C.WGS84_A_M, C.WGS84_F) for i in range(n)])
        return t, geo[:, 0], geo[:, 1], geo[:, 2]
    return make
