"""Physical constants in SI units.

Source: the cross-verification paper's Table 1 (R_e, mu_e, omega_E, beta_s, C_D, masses,
tether geometry and material) and CODATA 2018 for the electron; WGS-84 for the geodetic
ellipsoid. docs/physics.md is the contract these values follow.
"""

R_EARTH_M = 6378136.303            # equatorial radius, Table 1 (also the gravity reference radius)
MU_EARTH_M3_S2 = 3.98600e14        # Table 1
OMEGA_EARTH_RAD_S = 7.2921159e-5   # Earth rotation rate, Table 1
J2_EGM96 = 1.08262668e-3           # from EGM96 C20 = -4.84165371736e-4 (fully normalised)

# WGS-84 ellipsoid, used only for geodetic latitude and altitude
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563

ELECTRON_MASS_KG = 9.1093837e-31
ELEMENTARY_CHARGE_C = 1.602176634e-19
ATOMIC_MASS_KG = 1.66053906660e-27
OXYGEN_ION_MASS_KG = 16.0 * ATOMIC_MASS_KG

SECONDS_PER_DAY = 86400.0
JD_J2000 = 2451545.0               # 2000-01-01T12:00:00 TT (used here as UT1)

# Model validity: the top of IRI's documented altitude range (the ionosphere; the MSIS table of
# atmosphere.py ends above it, at 2100 km). A run with the environment models stays below it.
ENVIRONMENT_TOP_M = 2000e3
