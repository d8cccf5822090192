"""The one place that names the state layout and the parameter blocks.

State of the point-mass propagator: y = [x, y, z, vx, vy, vz] (m, m/s, inertial).

The right-hand side takes a tuple of flat float64 blocks, one per model, so that every
kernel has one fixed signature (compiled and cached once, whatever the case):

    blocks[BLK_FORCE]      switches and scalars below (FORCE_*)
    blocks[BLK_GRAVITY]    gravity.gravity_block(...)
    blocks[BLK_MAGNETIC]   magnetic.field_block(...)
    blocks[BLK_IONOSPHERE] electron-density table
    blocks[BLK_ATMOSPHERE] neutral-density table
    blocks[BLK_ELECTRICAL] OML fast-path block
    blocks[BLK_TERMS]      one switch per registered force term (edt_exudyn/engine/forces.py FORCES order)
    blocks[BLK_ATTITUDE]   the attitude model's parameters (ATT_*; rigid bar and spinning)
    blocks[BLK_THERMAL]    the tether's heat balance (TH_*; physics/kernels/thermal.py), tether.thermal

A compiled attitude model evaluates its force terms with a context array (CTX_*): the
Earth angle, the geodetic position (computed once per evaluation, only when a term needs
it) and the tether direction u_t that the attitude model sets.
"""

BLK_FORCE = 0
BLK_GRAVITY = 1
BLK_MAGNETIC = 2
BLK_IONOSPHERE = 3
BLK_ATMOSPHERE = 4
BLK_ELECTRICAL = 5
BLK_TERMS = 6
BLK_ATTITUDE = 7      # the compiled attitude model's parameters (ATT_*), a placeholder for ALV
BLK_THERMAL = 8       # the tether thermal model (TH_*); an empty block (TH_ON = 0) when tether.thermal is off
N_BLOCKS = 9

# entries of blocks[BLK_FORCE]
FORCE_GMST0 = 0           # Earth angle at the epoch (rad)
FORCE_OMEGA = 1           # Earth rotation rate (rad/s)
FORCE_DRAG_ON = 2         # 1.0 when satellite drag is on (a part of the drag term)
FORCE_DRAG_COEF = 3       # C_D * A_s / M_s (m^2/kg)
FORCE_NEEDS_GEODETIC = 4  # 1.0 when a switched-on term reads the geodetic position
FORCE_TETHER_SIGN = 5     # +1 tether up (u_t = r/|r|), -1 down
FORCE_SYSTEM_MASS = 6     # total mass carried by the orbit (kg)
FORCE_TETHER_DRAG_ON = 7  # 1.0 when tether drag is on (a part of the drag term)
FORCE_TETHER_DRAG_AREA = 8  # tether projected-area width times length (m^2)
FORCE_WGS84_A = 9
FORCE_WGS84_F = 10
FORCE_ATTITUDE = 11       # index of the compiled attitude model (edt_exudyn/engine/attitude.py)
FORCE_SIZE = 12

# entries of the force-term context
CTX_THETA = 0             # Earth rotation angle (rad)
CTX_LAT = 1               # geodetic latitude (rad)
CTX_LON = 2               # longitude (rad)
CTX_HEIGHT = 3            # geodetic height (m)
CTX_U = 4                 # u_t, 3 entries: unit vector from the emitter to the far tip

# entries of blocks[BLK_ATTITUDE] (physics/kernels/attitude_rigid_bar.py, physics/kernels/attitude_spinning.py)
ATT_LENGTH = 0            # whole tether length L (m)
ATT_INERTIA = 1           # rigid bar: transverse moment of inertia about the centre of mass (kg m^2)
ATT_CM_FROM_EMITTER = 2   # rigid bar: distance of the centre of mass from the emitter end along u_t (m)
ATT_GG_STEP = 3           # rigid bar: central-difference step of the gravity gradient (m)
ATT_LOCKED = 4            # rigid bar: 1.0 holds the libration state (tests: locked at zero = ALV)
ATT_LIBRATION_LAW = 5     # rigid bar: the libration control law (oml_layout.LIBRATION_*; 0: none)
ATT_SPIN_RATE = 6         # spinning: rate in the orbital frame (rad/s)
ATT_SPIN_ANGLE0 = 7       # spinning: angle from the local vertical at t = 0 (rad)
ATT_SPIN_POINTS = 8       # spinning: directions of the spin average (0: the instantaneous force)
ATT_Q_NX = 9              # current-centroid table: nodes along ln |E_m|
ATT_Q_NY = 10             # nodes along ln N0
ATT_Q_X0 = 11             # ln |E_m| of the first node (E_m in V/m)
ATT_Q_DX = 12
ATT_Q_Y0 = 13             # ln N0 of the first node (N0 in m^-3)
ATT_Q_DY = 14
ATT_Q_POS = 15            # offset of the E_m > 0 table (nx * ny values, row-major; -1: none)
ATT_Q_NEG = 16            # offset of the E_m < 0 table
ATT_STOP_ON_TUMBLE = 17   # rigid bar: 1.0 ends the run when the bar passes the horizontal
ATT_STATE_SCALE = 18      # rigid bar: the attitude state's length scale (m; rigid_bar.STATE_SCALE_M)
ATT_ENERGY_OFF = 19       # rigid bar: libration energy of the control's limit (oml_laws.libration_control_factor)
ATT_ENERGY_ON = 20        # rigid bar: libration energy of the limit minus the hysteresis
ATT_POWER_WIDTH = 21      # rigid bar: width of the control's switch on the libration power (units of n)
ATT_SIZE = 22             # header size; the tables follow

# header of the gravity block (gravity.gravity_block; the tables follow, physics/kernels/gravity_sh.py)
GRAVITY_KIND = 0          # 0 kepler, 1 j2, 2 harmonics
GRAVITY_MU = 1            # gravitational parameter (m^3/s^2)
GRAVITY_RADIUS = 2        # reference radius of the coefficients (m)
GRAVITY_NMAX = 3          # maximum degree
GRAVITY_MMAX = 4          # maximum order

# header of the magnetic block (magnetic.field_block; physics/kernels/magnetic_sh.py)
MAGNETIC_KIND = 0         # 0 spherical harmonics, 1 displaced dipole
MAGNETIC_NMAX = 1         # highest degree
MAGNETIC_RADIUS = 2       # reference radius a (m)
MAGNETIC_DIPOLE = 3       # displaced dipole: mu0 m / (4 pi) in ECEF (3 entries, T m^3)
MAGNETIC_CENTRE = 6       # displaced dipole: its centre in ECEF (3 entries, m)

# entries of blocks[BLK_THERMAL] (physics/thermal.thermal_block, physics/kernels/thermal.py). The tether's
# temperature (K) and the heat input at the last accepted state (W/m) are the integrated state's last
# two entries (TH_INDEX, TH_INDEX + 1); the loops update them after every accepted step
# (thermal_loop.advance_temperature) and keep the conductivity it gives in TH_FACTOR for the right-hand side
TH_ON = 0                 # 1.0 when tether.thermal is on
TH_FACTOR = 1             # sigma(T) / sigma_ref at the state's temperature (written by the loops)
TH_INDEX = 3              # index of the temperature (K) in the state
TH_ABSORPTIVITY = 4       # solar absorptivity alpha_s
TH_EMISSIVITY = 5         # hemispherical infrared emissivity eps (also the IR absorptivity: grey body)
TH_HEAT_CAPACITY = 6      # rho A c per length (J/(m K))
TH_PERIMETER = 7          # emitting area per length (m): the cross-section's perimeter
TH_WIDTH = 8              # projected width (m): tape width, round diameter
TH_ALPHA_R = 9            # temperature coefficient of resistivity at TH_T_REF (1/K)
TH_T_REF = 10             # temperature of tether.conductivity_S_m (K)
TH_SOLAR = 11             # solar flux at 1 au (W/m^2)
TH_ALBEDO = 12            # Earth's Bond albedo
TH_EARTH_IR = 13          # Earth's outgoing long-wave exitance (W/m^2)
TH_SHADOW = 14            # shadow model (shadow.SHADOW_*)
TH_JD0 = 15               # Julian date of t = 0
TH_RESISTANCE_REF = 16    # resistance per length at TH_T_REF, 1/(sigma_ref A) (ohm/m)
TH_AXIS = 17              # where the heat input reads the tether's direction (thermal_loop.AXIS_*)
TH_SIZE = 18
