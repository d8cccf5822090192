"""Flexible tether on exudyn: the model (a frozen dataclass) and the system builder.

A tether of unstretched length L between a mother satellite and an end mass, in two
discretisations:

``"lumped_mass"``
    A chain of N+1 mass points joined by N axial spring-dampers (tension-only by default).
    The mother satellite and the end mass are rigid bodies (rotation-vector nodes, which
    exudyn integrates as a Lie group); the chain's first and last points are the bodies'
    attachment points, so the end springs pull on the bodies there, and the half-segment
    tether masses at the ends are added to the bodies (so "41 mass points" is N = 40: 39 free
    points and the two bodies). Gravity and J2 act on the bodies at their centres of mass; the
    gravity-gradient torque 3 mu/r^5 r x (I r) on each body is a ``LoadTorqueVector`` updated at
    every step (``BodyTorques``; it changes at the orbit rate, ~5e-4 of itself over a 0.5 s step,
    so holding it over a step is harmless, unlike gravity itself, docs/exudyn-notes.md). The
    tension-only law is N = max(0, k dl + c dl/dt): a slack or fast-retracting element carries no
    force (explicit solvers: a symbolic spring law; implicit: tension.ActiveSet).
``"ancf"``
    N ``ObjectANCFCable`` elements (cubic Hermite, ``NodePointSlope1`` nodes; tension and
    compression: the 3D cable has no axial-force user function). With both attachment points at
    the bodies' centres of mass the mother satellite and the end mass are point masses on the end
    nodes (their inertia plays no role: the tether and central gravity both act through the centre
    of mass). With an attachment offset both are rigid bodies as in the chain, each joined to its
    end node at the attachment point by an ``ObjectJointSpherical`` (an algebraic constraint:
    implicit solver only; a penalty spring instead would either lengthen the tether's compliance,
    k ~ EA/Le, or cut the explicit step, k >> EA/Le), with the gravity-gradient torque on both.

Central gravity is all C++: one ``ObjectConnectorGravity`` from a ground marker at the origin to
each mass point (for ANCF, two per element at the Gauss points: lumping gravity onto the cable
nodes leaves unbalanced slope loads, docs/exudyn-notes.md). J2 and any other distributed load go
through the one GenericODE2 of loads.py.

Initial state: the tether is straight along the local vertical (or tilted by the optional
libration angles) and the whole system turns rigidly with the orbit-normal rate
omega = (r x v) / |r|^2 about the centre of mass, so it starts close to the gravity-gradient
equilibrium. With ``prestretch`` the tether is stretched by the static gravity-gradient tension
T(s) = kappa [m_end x_end + rho A int_s^L x ds'] (x: distance from the centre of mass along the
tether, kappa = 3 n^2 on the local vertical of a circular orbit).
"""
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import exudyn as exu
import exudyn.itemInterface as eii
from exudyn.advancedUtilities import CreateSymbolicUserFunction
from exudyn.rigidBodyUtilities import RigidBodyInertia

from edt_exudyn.constants import MU_EARTH_M3_S2
from edt_exudyn.physics.kernels.layout import GRAVITY_MU
from edt_exudyn.physics.tether.loads import ExtraLoads, LoadPoints, LoadState, add_distributed_loads

Discretisation = Literal["lumped_mass", "ancf"]
Deployment = Literal["up", "down"]
DISCRETISATIONS = ("lumped_mass", "ancf")
DEPLOYMENTS = ("up", "down")

# two-point Gauss rule on [0, 1] (weights 1/2 each): exact for the cubic mass distribution
GAUSS_XI = (0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0))


@dataclass(frozen=True)
class FlexibleTetherModel:
    """A tether between a mother satellite and an end mass, SI units.

    Body frames: at the start, body x points along the tether from the mother satellite towards
    the end mass and body z along the orbit normal. Attachment points are in these body frames,
    relative to each body's centre of mass (e.g. ``end_attachment_m=(-0.3, 0, 0)`` puts the end
    mass 0.3 m beyond the tether's end). Inertias are principal moments about body x, y, z (3 values)
    or the full tensor in the body frame (3 x 3), about the body's centre of mass.

    ``axial_damping_ratio`` is the damping ratio of the first axial mode (the two bodies on the
    tether's spring EA/L); it sets the Kelvin-Voigt coefficient c = 2 zeta EA / omega_1 of
    N = EA eps + c eps_t, so higher modes are damped more (zeta_k = c omega_k / (2 EA)).
    """
    mother_mass_kg: float
    end_mass_kg: float
    length_m: float
    area_m2: float
    density_kg_m3: float = 2700.0          # aluminium, paper Table 1
    youngs_modulus_Pa: float = 70e9        # aluminium
    axial_damping_ratio: float = 0.0
    bending_stiffness_N_m2: float = 0.0    # ANCF only; ~1.5e-5 for the 2 cm x 50 um tape
    elements: int = 10
    discretisation: Discretisation = "lumped_mass"
    deployment: Deployment = "up"
    prestretch: bool = True
    tension_only: bool = True              # lumped_mass only
    mother_inertia_kg_m2: tuple = (100.0, 100.0, 100.0)
    end_inertia_kg_m2: tuple = (1.0, 1.0, 1.0)
    mother_attachment_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    end_attachment_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def rigid_ends(self):
        """The end bodies are rigid bodies (always for the chain; ANCF with an attachment offset)."""
        return self.discretisation == "lumped_mass" or bool(any(self.mother_attachment_m)
                                                             or any(self.end_attachment_m))

    def __post_init__(self):
        for name in ("mother_mass_kg", "end_mass_kg", "length_m", "area_m2", "density_kg_m3",
                     "youngs_modulus_Pa"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"`{name}` must be a positive number, got {value!r}")
        for name in ("axial_damping_ratio", "bending_stiffness_N_m2"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"`{name}` must be zero or positive, got {value!r}")
        if not (isinstance(self.elements, (int, np.integer)) and self.elements >= 1):
            raise ValueError(f"`elements` must be an integer >= 1, got {self.elements!r}")
        if self.discretisation not in DISCRETISATIONS:
            raise ValueError(f"`discretisation` must be one of {DISCRETISATIONS}, got {self.discretisation!r}")
        if self.deployment not in DEPLOYMENTS:
            raise ValueError(f"`deployment` must be one of {DEPLOYMENTS}, got {self.deployment!r}")
        for name in ("mother_inertia_kg_m2", "end_inertia_kg_m2"):
            tensor = inertia_tensor(getattr(self, name))
            eig = np.linalg.eigvalsh(tensor) if tensor is not None and np.allclose(tensor, tensor.T) else None
            if eig is None or eig[0] <= 0.0 or 2.0 * eig.max() > eig.sum() * (1.0 + 1e-12):
                raise ValueError(f"`{name}` must be three positive principal moments or a symmetric positive "
                                 f"3 x 3 tensor meeting the triangle inequality, got {getattr(self, name)!r}")
        for name in ("mother_attachment_m", "end_attachment_m"):
            if np.shape(getattr(self, name)) != (3,):
                raise ValueError(f"`{name}` must have 3 components, got {getattr(self, name)!r}")

    @property
    def mass_per_length_kg_m(self):
        return self.density_kg_m3 * self.area_m2

    @property
    def axial_stiffness_N(self):
        """EA (N)."""
        return self.youngs_modulus_Pa * self.area_m2

    @property
    def element_length_m(self):
        """Unstretched element length L/N (m)."""
        return self.length_m / self.elements

    @property
    def tether_mass_kg(self):
        return self.mass_per_length_kg_m * self.length_m

    @property
    def total_mass_kg(self):
        return self.mother_mass_kg + self.end_mass_kg + self.tether_mass_kg

    @property
    def axial_damping_N_s(self):
        """Kelvin-Voigt coefficient c (N s) of N = EA eps + c eps_t, from ``axial_damping_ratio``."""
        omega_1 = np.sqrt(self.axial_stiffness_N / self.length_m
                          * (1.0 / self.mother_mass_kg + 1.0 / self.end_mass_kg))
        return 2.0 * self.axial_damping_ratio * self.axial_stiffness_N / omega_1


def inertia_tensor(value):
    """3 x 3 inertia tensor of 3 principal moments or a nested 3 x 3 sequence (None if neither)."""
    a = np.asarray(value, dtype=float)
    if a.shape == (3,):
        return np.diag(a)
    return a if a.shape == (3, 3) else None


@dataclass(frozen=True)
class TetherSensors:
    """Sensor numbers (read with mbs.GetSensorValues), each tuple ordered from mother to end."""
    point_position: tuple[int, ...]    # N+1 tether points (lumped: nodes; ANCF: CoordinatesTotal)
    point_velocity: tuple[int, ...]    # N+1 (ANCF: Coordinates_t, slopes rates included)
    body_position: tuple[int, int]     # centres of mass of mother and end body
    body_velocity: tuple[int, int]
    tension: tuple[int, ...]           # N axial forces (chain; ANCF: none, solve._read recovers them)
    body_rotation: tuple = ()          # rigid ends: rotation matrices (body to inertial) of mother and end


@dataclass(frozen=True)
class TetherHandles:
    """What ``build`` created. Node and object numbers are exudyn indices (ints)."""
    model: FlexibleTetherModel
    mu_m3_s2: float
    nodes: tuple[int, ...]             # every node, mother to end (the GenericODE2's order)
    coordinate_index: tuple[int, ...]  # first ODE2 coordinate of each node in ``nodes``
    body_nodes: tuple[int, int]        # rigid-body nodes (model.rigid_ends); else the end cable nodes
    bodies: tuple[int, int]            # rigid bodies / mass points of mother and end mass
    elements: tuple[int, ...]          # N springs or cable elements, mother to end
    load_points: LoadPoints
    load_object: int | None            # the GenericODE2 (None without Python loads)
    load_state: LoadState              # its call counter and Ctrl-C flag
    sensors: TetherSensors
    point_mass_kg: np.ndarray          # (N+1,) tether mass carried by each point's position
    slope_moment_kg_m: np.ndarray      # (N+1,) ANCF: int rho A S_slope ds; zeros for lumped
    body_mass_kg: np.ndarray           # (2,) incl. the half end segments for lumped
    system_container: object           # keeps the exudyn system alive
    keep_alive: tuple = ()             # symbolic user functions must outlive the system
    ode2_index: np.ndarray = None      # system ODE2 indices of the nodes' coordinates, in ``nodes`` order
    torque_loads: tuple = ()           # rigid ends: gravity-gradient LoadTorqueVector of mother and end
    # relative_frame.ComFrame when exudyn's coordinates are relative to the centre of mass (build's ``frame``)
    frame: object = None

    def center_of_mass(self, body_positions, point_positions, point_slopes=None):
        """System centre of mass (..., 3) from bodies (..., 2, 3), points (..., N+1, 3), ANCF slopes."""
        return _center_of_mass(self.body_mass_kg, self.point_mass_kg, self.slope_moment_kg_m,
                               body_positions, point_positions, point_slopes)


def _center_of_mass(body_mass, point_mass, slope_moment, bodies, points, slopes):
    """Mass-weighted mean of bodies and tether points, exact for both discretisations.

    For ANCF, int rho A r ds over a cubic Hermite element is rho A Le [(r0 + r1)/2 + Le (r0' - r1')/12],
    hence the slope moments at the two free ends (they cancel at shared nodes).
    """
    total = (np.einsum("b,...bi->...i", body_mass, bodies) + np.einsum("k,...ki->...i", point_mass, points))
    if slopes is not None:
        total = total + np.einsum("k,...ki->...i", slope_moment, slopes)
    return total / (body_mass.sum() + point_mass.sum())


def _hermite(xi, le):
    """ANCF cable weights of (position 0, slope 0, position 1, slope 1) at xi = x/Le in [0, 1]."""
    return np.array([1 - 3 * xi**2 + 2 * xi**3, le * (xi - 2 * xi**2 + xi**3),
                     3 * xi**2 - 2 * xi**3, le * (xi**3 - xi**2)])


def _tension_only_force(mbs, t, itemNumber, deltaL, deltaL_t, stiffness, damping, force):
    # converted to an exudyn symbolic function (C++, no Python call): N = max(0, k dl + c dl/dt)
    axial = stiffness * deltaL + damping * deltaL_t
    return axial * (exu.symbolic.sign(axial) + 1.0) * 0.5


def _line_geometry(model, r_cm, v_cm, libration_deg, mu):
    """Frame, tether line coordinates (stretched) and slope factors of the initial state."""
    e_r = r_cm / np.linalg.norm(r_cm)
    h = np.cross(r_cm, v_cm)
    e_n = h / np.linalg.norm(h)
    e_t = np.cross(e_n, e_r)
    omega = h / np.dot(r_cm, r_cm)
    theta, phi = np.radians(libration_deg)
    up = np.cos(phi) * (np.cos(theta) * e_r + np.sin(theta) * e_t) + np.sin(phi) * e_n
    d = up if model.deployment == "up" else -up
    y = np.cross(e_n, d)
    y /= np.linalg.norm(y)
    rotation = np.column_stack([d, y, np.cross(d, y)])   # body frames at the start

    # tidal stiffness along d: gravity gradient mu/r^3 (3 e_r e_r - I) plus centrifugal
    # omega^2 (I - e_n e_n); 3 n^2 on the local vertical of a circular orbit
    mu_r3 = mu / np.linalg.norm(r_cm) ** 3
    kappa = mu_r3 * (3.0 * np.dot(d, e_r) ** 2 - 1.0) + np.dot(omega, omega) * (1.0 - np.dot(d, e_n) ** 2)

    big_l, rho_a, ea = model.length_m, model.mass_per_length_kg_m, model.axial_stiffness_N
    s0 = np.linspace(0.0, big_l, model.elements + 1)
    # centre of mass along the line (unstretched; the stretch moves it by ~1e-7 L)
    s_c = (-model.mother_mass_kg * model.mother_attachment_m[0]
           + model.end_mass_kg * (big_l - model.end_attachment_m[0])
           + model.tether_mass_kg * big_l / 2) / model.total_mass_kg
    x_end = big_l - model.end_attachment_m[0] - s_c
    tension = kappa * (model.end_mass_kg * x_end + 0.5 * rho_a * ((big_l - s_c) ** 2 - (s0 - s_c) ** 2))
    if model.prestretch:
        stretch = kappa / ea * (model.end_mass_kg * x_end * s0 + 0.5 * rho_a * (
            (big_l - s_c) ** 2 * s0 - ((s0 - s_c) ** 3 + s_c ** 3) / 3.0))
        slope_factor = 1.0 + tension / ea
    else:
        stretch = np.zeros_like(s0)
        slope_factor = np.ones_like(s0)
    return d, rotation, omega, s0 + stretch, slope_factor


def build(model, r_cm_eci, v_cm_eci, *, libration_deg=(0.0, 0.0), gravity_block=None,
          earth_angle_rad=0.0, extra_loads: ExtraLoads | None = None, gravity_expansion="exact",
          initial_shape=None, frame=None):
    """Build the exudyn system of ``model`` with its centre of mass at ``r_cm_eci``, ``v_cm_eci``.

    Parameters
    ----------
    model : FlexibleTetherModel
    r_cm_eci, v_cm_eci : array_like, shape (3,)
        Inertial position (m) and velocity (m/s) of the system's centre of mass.
    libration_deg : (float, float)
        Initial in-plane and out-of-plane angles (deg) of the tether from the local vertical
        (in-plane positive towards the along-track direction, out-of-plane towards the orbit
        normal, for the upper end); the system starts with the orbit rate only.
    gravity_block : ndarray, optional
        Gravity field from ``edt_exudyn.physics.gravity.gravity_block`` ("kepler", "j2", "harmonics").
        Its central term is exudyn's (C++); the rest is a Python load (loads.py) on every
        load point. None: central gravity only, with mu = ``constants.MU_EARTH_M3_S2``.
    earth_angle_rad : float
        Earth rotation angle at t = 0 (GMST of the epoch), for the harmonics.
    extra_loads : callable, optional
        ``extra_loads(t_s, positions (n, 3), velocities (n, 3)) -> forces (n, 3)`` on the
        ``handles.load_points``, evaluated with gravity at every right-hand-side evaluation.
        Load points, mother to end: lumped, the N+1 chain points (the bodies' centres at the
        ends); ANCF, each node followed by its element's two Gauss points (3N+1 points).
    gravity_expansion : {"exact", "linear"}
        How the non-central gravity is evaluated on the load points (loads.py).
    initial_shape : (ndarray, ndarray or None), optional
        The tether points (N+1, 3) as offsets from the centre of mass (inertial; e.g. the static
        equilibrium of statics.py) and, for ANCF, the slopes (N+1, 3) there, instead of the
        straight line; the bodies keep the straight start's attitude and hang at their offsets.
    frame : relative_frame.ComFrame, optional
        Coordinates relative to the centre of mass, no gravity connector (``_relative_start``).

    Returns
    -------
    mbs : exudyn.MainSystem
        Assembled and ready for ``simulate``.
    handles : TetherHandles
    """
    r_cm = np.asarray(r_cm_eci, dtype=float)
    v_cm = np.asarray(v_cm_eci, dtype=float)
    if r_cm.shape != (3,) or v_cm.shape != (3,):
        raise ValueError(f"`r_cm_eci` and `v_cm_eci` must have shape (3,), got {r_cm.shape} and {v_cm.shape}")
    if not (np.all(np.isfinite(r_cm)) and np.all(np.isfinite(v_cm))):
        raise ValueError("All components of `r_cm_eci` and `v_cm_eci` must be finite.")
    if np.linalg.norm(np.cross(r_cm, v_cm)) == 0.0:
        raise ValueError("`r_cm_eci` and `v_cm_eci` must not be parallel (no orbit plane)")

    mu_m3_s2 = MU_EARTH_M3_S2 if gravity_block is None else float(gravity_block[GRAVITY_MU])
    start = _start(model, r_cm, v_cm, libration_deg, mu_m3_s2, initial_shape)
    start = start if frame is None else _relative_start(start, extra_loads)
    assembly = _Assembly(model, start, mu_m3_s2, central_gravity=frame is None)
    parts = _chain(assembly) if model.discretisation == "lumped_mass" else _ancf(assembly)
    mbs = assembly.mbs
    node_reference = [np.asarray(mbs.GetNodeParameter(n, "referenceCoordinates"), float) for n in parts.nodes]
    reference = np.concatenate(node_reference)
    load_points = LoadPoints(node_numbers=tuple(parts.nodes), interpolation=parts.interpolation,
                             reference_blocks_m=reference.reshape(-1, 3), mass_kg=parts.load_mass,
                             tether_length_m=parts.load_length, tether_nodes=parts.tether_nodes,
                             segment_receivers=parts.receivers, receiver_xi=parts.receiver_xi)
    load_state = LoadState()
    if frame is not None:       # the relative loads' interpolation and masses, before the load object takes them
        frame.bind(load_points, model)
    load_object = add_distributed_loads(mbs, load_points, gravity_block=gravity_block,
                                        earth_angle_rad=earth_angle_rad, extra_loads=extra_loads,
                                        gravity_expansion=gravity_expansion, state=load_state)
    mbs.Assemble()
    ode2_index = np.concatenate([int(mbs.GetNodeODE2Index(n)) + np.arange(r.size)
                                 for n, r in zip(parts.nodes, node_reference)])
    handles = TetherHandles(
        model=model, mu_m3_s2=mu_m3_s2, nodes=tuple(parts.nodes),
        coordinate_index=tuple(int(mbs.GetNodeODE2Index(n)) for n in parts.nodes),
        body_nodes=tuple(parts.body_nodes), bodies=tuple(parts.body_objects), elements=tuple(parts.elements),
        load_points=load_points, load_object=None if load_object is None else int(load_object),
        load_state=load_state,
        sensors=parts.sensors, point_mass_kg=start.point_mass, slope_moment_kg_m=start.slope_moment,
        body_mass_kg=start.body_mass, system_container=assembly.system_container, keep_alive=parts.keep_alive,
        ode2_index=ode2_index.astype(np.int64), torque_loads=parts.torque_loads, frame=frame)
    return mbs, handles


def _relative_start(start, extra_loads):
    """The start as offsets from its centre of mass, at rest at the origin of a non-rotating frame that
    follows it (relative_frame.py): the whole gravity and the frame's inertial load then go through
    ``extra_loads``, which must be given."""
    if extra_loads is None:
        raise ValueError("a centre-of-mass `frame` needs `extra_loads` (they carry the relative gravity)")
    return replace(start, r_cm=np.zeros(3), v_cm=np.zeros(3), points=start.points - start.r_cm,
                               bodies=start.bodies - start.r_cm)


@dataclass(frozen=True)
class _Start:
    """The initial configuration: the tether's points and slopes, the bodies' centres (inertial, m),
    the attitude (rotation, the angular velocity omega), and the masses that define the centre of
    mass (the same weights as TetherHandles.center_of_mass)."""

    r_cm: np.ndarray
    v_cm: np.ndarray
    rotation: np.ndarray
    omega: np.ndarray
    points: np.ndarray
    slopes: np.ndarray
    bodies: np.ndarray
    attachments: tuple
    point_mass: np.ndarray
    slope_moment: np.ndarray
    body_mass: np.ndarray


def _start(model, r_cm, v_cm, libration_deg, mu_m3_s2, initial_shape) -> _Start:
    """The straight (or ``initial_shape``'s) start, shifted so that its centre of mass is ``r_cm``."""
    d, rotation, omega, s, slope_factor = _line_geometry(model, r_cm, v_cm, libration_deg, mu_m3_s2)
    n_el, le, rho_a = model.elements, model.element_length_m, model.mass_per_length_kg_m
    lumped = model.discretisation == "lumped_mass"
    attachments = (np.asarray(model.mother_attachment_m, float), np.asarray(model.end_attachment_m, float))
    if lumped:
        point_mass = np.r_[0.0, np.full(n_el - 1, rho_a * le), 0.0]
        slope_moment = np.zeros(n_el + 1)
        body_mass = np.array([model.mother_mass_kg, model.end_mass_kg]) + rho_a * le / 2
    else:
        point_mass = np.r_[rho_a * le / 2, np.full(n_el - 1, rho_a * le), rho_a * le / 2]
        slope_moment = np.zeros(n_el + 1)
        slope_moment[[0, -1]] = rho_a * le**2 / 12 * np.array([1.0, -1.0])
        body_mass = np.array([model.mother_mass_kg, model.end_mass_kg])
    # positions relative to the mother's attachment point, then shifted onto r_cm
    points = s[:, None] * d
    slopes = slope_factor[:, None] * d
    if initial_shape is not None:
        points = np.array(initial_shape[0], dtype=float)
        if not lumped:
            slopes = np.array(initial_shape[1], dtype=float)
    bodies = np.array([points[0] - rotation @ attachments[0], points[-1] - rotation @ attachments[1]])
    shift = r_cm - _center_of_mass(body_mass, point_mass, slope_moment, bodies, points,
                                   None if lumped else slopes)
    return _Start(r_cm, v_cm, rotation, omega, points + shift, slopes, bodies + shift, attachments,
                  point_mass, slope_moment, body_mass)


@dataclass(frozen=True)
class _Parts:
    """What the chain or the ANCF cable added to the system, for the load points and the handles."""

    nodes: list
    body_nodes: list
    body_objects: list
    elements: list
    interpolation: np.ndarray
    load_mass: np.ndarray
    load_length: np.ndarray
    tether_nodes: np.ndarray
    receivers: np.ndarray
    receiver_xi: np.ndarray
    sensors: TetherSensors
    torque_loads: tuple = ()
    keep_alive: tuple = ()


class _Assembly:
    """The exudyn system being built: the ground, and the items every part adds the same way
    (a node's gravity, a sensor, a rigid end body)."""

    def __init__(self, model, start: _Start, mu_m3_s2: float, central_gravity=True):
        self.model, self.start, self.mu_m3_s2 = model, start, mu_m3_s2
        self.central_gravity = central_gravity     # False: relative coordinates, gravity in the load object
        self.system_container = exu.SystemContainer()
        self.mbs = self.system_container.AddSystem()
        self.origin = self.mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=self.mbs.AddObject(eii.ObjectGround())))

    def velocity(self, r):
        """The rigid start's velocity at ``r``: the centre of mass's plus omega x (r - r_cm)."""
        return self.start.v_cm + np.cross(self.start.omega, r - self.start.r_cm)

    def add_gravity(self, marker, mass):
        if not self.central_gravity:
            return
        self.mbs.AddObject(eii.ObjectConnectorGravity(markerNumbers=[self.origin, marker],
                                                      gravitationalConstant=self.mu_m3_s2, mass0=1.0, mass1=mass))

    def node_marker(self, node, mass):
        marker = self.mbs.AddMarker(eii.MarkerNodePosition(nodeNumber=node))
        self.add_gravity(marker, mass)

    def sensor(self, **kwargs):
        kind = eii.SensorBody if "bodyNumber" in kwargs else (
            eii.SensorNode if "nodeNumber" in kwargs else eii.SensorObject)
        return int(self.mbs.AddSensor(kind(writeToFile=False, **kwargs)))

    def body_sensors(self, body_objects, variable):
        return tuple(self.sensor(bodyNumber=b, outputVariableType=variable) for b in body_objects)

    def rigid_bodies(self):
        """Mother and end mass as rigid bodies: nodes, bodies, attachment markers, torque loads."""
        mbs, model, start = self.mbs, self.model, self.start
        body_nodes, body_objects, attach_markers, torques = [], [], [], []
        for position, mass, inertia, attachment in zip(
                start.bodies, start.body_mass, (model.mother_inertia_kg_m2, model.end_inertia_kg_m2),
                start.attachments):
            created = mbs.CreateRigidBody(
                referencePosition=position, referenceRotationMatrix=start.rotation,
                initialVelocity=self.velocity(position), initialAngularVelocity=start.omega,
                inertia=RigidBodyInertia(mass=mass, inertiaTensor=inertia_tensor(inertia)),
                nodeType=exu.NodeType.RotationRotationVector, show=False, returnDict=True)
            body_nodes.append(int(created["nodeNumber"]))
            body_objects.append(int(created["bodyNumber"]))
            self.node_marker(created["nodeNumber"], mass)
            attach_markers.append(mbs.AddMarker(eii.MarkerBodyPosition(
                bodyNumber=created["bodyNumber"], localPosition=list(attachment))))
            rigid = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=created["bodyNumber"], localPosition=[0, 0, 0]))
            torques.append(int(mbs.AddLoad(eii.LoadTorqueVector(markerNumber=rigid, loadVector=[0.0, 0.0, 0.0],
                                                                  bodyFixed=False))))
        return body_nodes, body_objects, attach_markers, tuple(torques)


def _chain(assembly: _Assembly) -> _Parts:
    """The lumped-mass chain: rigid end bodies, inner mass points, spring-dampers between them
    (tension-only when the model says so). Load points: the N+1 chain points."""
    mbs, model, start = assembly.mbs, assembly.model, assembly.start
    n_el, le, rho_a = model.elements, model.element_length_m, model.mass_per_length_kg_m
    ov = exu.OutputVariableType
    body_nodes, body_objects, attach_markers, torque_loads = assembly.rigid_bodies()
    inner = []
    for k in range(1, n_el):
        node = mbs.AddNode(eii.NodePoint(referenceCoordinates=list(start.points[k]),
                                         initialVelocities=list(assembly.velocity(start.points[k]))))
        mbs.AddObject(eii.ObjectMassPoint(mass=rho_a * le, nodeNumber=node))
        assembly.node_marker(node, rho_a * le)
        inner.append(int(node))
    markers = [attach_markers[0]] + [mbs.AddMarker(eii.MarkerNodePosition(nodeNumber=n)) for n in inner] \
        + [attach_markers[1]]
    elements = [int(mbs.AddObject(eii.ObjectConnectorSpringDamper(
        markerNumbers=[markers[k], markers[k + 1]], referenceLength=le,
        stiffness=model.axial_stiffness_N / le, damping=model.axial_damping_N_s / le)))
        for k in range(n_el)]
    keep_alive = ()
    if model.tension_only:
        symbolic = CreateSymbolicUserFunction(mbs, _tension_only_force, "springForceUserFunction",
                                              itemTypeName="ObjectConnectorSpringDamper")
        for element in elements:
            mbs.SetObjectParameter(element, "springForceUserFunction", symbolic)
        keep_alive = (symbolic,)
    # blocks: mother (position, rotation), inner positions, end (position, rotation)
    interpolation = np.zeros((n_el + 1, n_el + 3))
    interpolation[np.arange(n_el + 1), np.r_[0, np.arange(2, n_el + 1), n_el + 1]] = 1.0

    def along_chain(variable):   # the attachment points on the bodies, then the inner nodes
        ends = [assembly.sensor(bodyNumber=b, localPosition=list(a), outputVariableType=variable)
                for b, a in zip(body_objects, start.attachments)]
        return (ends[0], *(assembly.sensor(nodeNumber=n, outputVariableType=variable) for n in inner), ends[1])

    sensors = TetherSensors(
        point_position=along_chain(ov.Position), point_velocity=along_chain(ov.Velocity),
        body_position=assembly.body_sensors(body_objects, ov.Position),
        body_velocity=assembly.body_sensors(body_objects, ov.Velocity),
        tension=tuple(assembly.sensor(objectNumber=e, outputVariableType=ov.ForceLocal) for e in elements),
        body_rotation=assembly.body_sensors(body_objects, ov.RotationMatrix))
    return _Parts(nodes=[body_nodes[0]] + inner + [body_nodes[1]], body_nodes=body_nodes, body_objects=body_objects,
                  elements=elements, interpolation=interpolation,
                  load_mass=np.r_[start.body_mass[0], start.point_mass[1:-1], start.body_mass[1]],
                  load_length=np.r_[le / 2, np.full(n_el - 1, le), le / 2], tether_nodes=np.arange(n_el + 1),
                  receivers=np.column_stack([np.arange(n_el), np.arange(1, n_el + 1)]),
                  receiver_xi=np.array([0.0, 1.0]), sensors=sensors, torque_loads=torque_loads,
                  keep_alive=keep_alive)


def _ancf(assembly: _Assembly) -> _Parts:
    """The ANCF cable: slope nodes and cable elements, gravity on each element's Gauss points,
    end bodies as mass points on the end nodes or, with an attachment offset, rigid bodies
    joined to them. Load points: each node followed by its element's two Gauss points."""
    mbs, model, start = assembly.mbs, assembly.model, assembly.start
    n_el, le, rho_a = model.elements, model.element_length_m, model.mass_per_length_kg_m
    ov = exu.OutputVariableType
    points, slopes = start.points, start.slopes
    cable = [int(mbs.AddNode(eii.NodePointSlope1(
        referenceCoordinates=list(points[k]) + list(slopes[k]),
        initialVelocities=list(assembly.velocity(points[k])) + list(np.cross(start.omega, slopes[k])))))
        for k in range(n_el + 1)]
    elements = [int(mbs.AddObject(eii.ObjectANCFCable(
        nodeNumbers=[cable[k], cable[k + 1]], length=le, massPerLength=rho_a,
        axialStiffness=model.axial_stiffness_N, axialDamping=model.axial_damping_N_s,
        bendingStiffness=model.bending_stiffness_N_m2))) for k in range(n_el)]
    for element in elements:
        for xi in GAUSS_XI:
            gauss_point = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=element, localPosition=[xi * le, 0, 0]))
            assembly.add_gravity(gauss_point, rho_a * le / 2)
    torque_loads = ()
    if model.rigid_ends:      # rigid bodies, each joined to its end node at the attachment point
        body_nodes, body_objects, attach_markers, torque_loads = assembly.rigid_bodies()
        for marker, end_node in zip(attach_markers, (cable[0], cable[-1])):
            mbs.AddObject(eii.ObjectJointSpherical(markerNumbers=[
                marker, mbs.AddMarker(eii.MarkerNodePosition(nodeNumber=end_node))]))
        nodes = [body_nodes[0]] + cable + [body_nodes[1]]
    else:
        nodes = cable
        body_nodes = [cable[0], cable[-1]]
        body_objects = [int(mbs.AddObject(eii.ObjectMassPoint(mass=m, nodeNumber=n)))
                        for m, n in zip(start.body_mass, body_nodes)]
        for node, mass in zip(body_nodes, start.body_mass):
            assembly.node_marker(node, mass)
    point_position = tuple(assembly.sensor(nodeNumber=n, outputVariableType=ov.CoordinatesTotal) for n in cable)
    point_velocity = tuple(assembly.sensor(nodeNumber=n, outputVariableType=ov.Coordinates_t) for n in cable)
    rigid = model.rigid_ends
    sensors = TetherSensors(
        point_position=point_position, point_velocity=point_velocity,
        body_position=assembly.body_sensors(body_objects, ov.Position) if rigid else (point_position[0],
                                                                                     point_position[-1]),
        body_velocity=assembly.body_sensors(body_objects, ov.Velocity) if rigid else (point_velocity[0],
                                                                                     point_velocity[-1]),
        tension=(),           # recovered from the nodes at each sample (tension.element_tensions)
        body_rotation=assembly.body_sensors(body_objects, ov.RotationMatrix) if rigid else ())
    interpolation, load_mass, load_length = _ancf_load_points(n_el, le, rho_a, start.body_mass, rigid)
    return _Parts(nodes=nodes, body_nodes=body_nodes, body_objects=body_objects, elements=elements,
                  interpolation=interpolation, load_mass=load_mass, load_length=load_length,
                  tether_nodes=3 * np.arange(n_el + 1),
                  receivers=np.column_stack([3 * np.arange(n_el) + 1, 3 * np.arange(n_el) + 2]),
                  receiver_xi=np.array(GAUSS_XI), sensors=sensors, torque_loads=torque_loads)


def _ancf_load_points(n_el, le, rho_a, body_mass, rigid_ends):
    """The ANCF load points' interpolation from the node blocks, masses (kg) and tether lengths (m).

    Blocks: (position, slope) per cable node (after the mother's (position, rotation) with rigid
    ends); points: node k at 3k, then the two Gauss points of element k (gravity-like loads act
    on the Gauss points; the end points carry the bodies: with rigid ends they are the bodies'
    centres, as in the chain)."""
    first = 2 if rigid_ends else 0
    interpolation = np.zeros((3 * n_el + 1, 2 * n_el + 2 + 2 * first))
    for k in range(n_el + 1):
        interpolation[3 * k, first + 2 * k] = 1.0
    if rigid_ends:
        interpolation[0, :] = 0.0
        interpolation[0, 0] = 1.0
        interpolation[-1, :] = 0.0
        interpolation[-1, -2] = 1.0
    for k in range(n_el):
        for g, xi in enumerate(GAUSS_XI):
            interpolation[3 * k + 1 + g, first + 2 * k:first + 2 * k + 4] = _hermite(xi, le)
    load_mass = np.zeros(3 * n_el + 1)
    load_mass[[0, -1]] = body_mass
    load_length = np.zeros(3 * n_el + 1)
    for g in (1, 2):
        load_mass[g::3] = rho_a * le / 2
        load_length[g::3] = le / 2
    return interpolation, load_mass, load_length
