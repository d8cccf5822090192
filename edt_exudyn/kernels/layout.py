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
"""

POS = slice(0, 3)
VEL = slice(3, 6)
STATE_SIZE = 6

BLK_FORCE = 0
BLK_GRAVITY = 1
BLK_MAGNETIC = 2
BLK_IONOSPHERE = 3
BLK_ATMOSPHERE = 4
BLK_ELECTRICAL = 5
N_BLOCKS = 6

# entries of blocks[BLK_FORCE]
FORCE_GMST0 = 0           # Earth angle at the epoch (rad)
FORCE_OMEGA = 1           # Earth rotation rate (rad/s)
FORCE_DRAG_ON = 2         # 1.0 when satellite drag is on
FORCE_DRAG_COEF = 3       # C_D * A_s / M_s (m^2/kg)
FORCE_LORENTZ_ON = 4      # 1.0 when the ALV Lorentz force is on
FORCE_TETHER_SIGN = 5     # +1 tether up (u_t = r/|r|), -1 down
FORCE_SYSTEM_MASS = 6     # total mass carried by the orbit (kg)
FORCE_TETHER_DRAG_ON = 7  # 1.0 when tether drag is on
FORCE_TETHER_DRAG_AREA = 8  # tether projected-area width times length (m^2)
FORCE_WGS84_A = 9
FORCE_WGS84_F = 10
FORCE_SIZE = 11
