"""The static bowed shape of the tether under its initial loads (``tether.initial_shape = "equilibrium"``).

The shape is the equilibrium of a string in the frame that moves with the centre of mass and turns
with the orbit-normal rate omega = (r x v) / |r|^2 (the rotating orbital frame), with the chord
held at the straight start's direction (the initial libration angles):

    F_j - m_j [a_c + omega x (omega x d_j) + alpha x d_j] = 0     at every point j,

d_j the point's position from the centre of mass, F_j all the forces on it (the tension of its two
segments, EA (l / l0 - 1) along each; central gravity, exact at the point, and the non-central
gravity; the Lorentz force and drag of the loads at the instant, the tether moving rigidly with
omega), a_c = sum F / M the centre of mass's acceleration and alpha the angular acceleration of
the rigid mode that the net torque about the centre of mass would give it (I alpha = the torque,
the component along the chord left out, where a line of points has no inertia). So the shape is in
equilibrium relative to the rigid motion: started from it, the string and axial modes are not
excited, while the orbit and the libration go on as the loads drive them (the Lorentz torque tilts
the tether over the first minutes whatever its shape). The gravity gradient is in the exact
differential of central gravity plus the centrifugal term (on a circular orbit the tidal field
3 n^2 x along the local vertical, -n^2 z across the orbit plane and none along track).

Discretisation: a chain of mass points joined by elastic segments (tension only matters: a taut
equilibrium is required). The lumped-mass tether is that chain itself; an ANCF tether of N
elements takes the node positions of a chain of 4 N segments and, as slopes, its tangents (second
order differences; their length is the stretch 1 + T / EA), so its bending stiffness is left out
(bending length sqrt(EI / T) ~ 1 cm on EM1's tape against 200 m elements). The end bodies are
points at their centres of mass, joined rigidly to the tether's ends at the attachment offsets
with the attitude of the straight start (their own rotation to the tension's line is not solved).

Solved by a fixed-point iteration from the straight line (``equilibrium_offsets``) and checked
with the point balances (``residual_forces``: every point's out-of-balance force below 1e-4 of the
largest tension; without attachment offsets it is ~1e-9). No taut equilibrium (a load larger than the gravity-
gradient tension can hold, e.g. a light end mass under the full Lorentz load) raises
``StaticsError``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ANCF_SUBDIVISION = 4         # chain segments per ANCF element
RESIDUAL_TOLERANCE = 1e-4    # largest point residual / largest tension accepted (a lateral attachment
                             # offset leaves ~3e-5: the bodies' attitude is held, see above)
MAX_ITERATIONS = 500
CONVERGED = 1e-12            # largest change of a point per iteration / tether length


class StaticsError(ValueError):
    """No taut static equilibrium was found (the message says why)."""


@dataclass(frozen=True)
class StaticChain:
    """The statics' chain: masses (M+1,) of the tether points, rest lengths (M,), EA, the bodies'
    masses (2,) and their offsets (2, 3) from the end points to their centres (inertial)."""
    point_mass_kg: np.ndarray
    rest_length_m: np.ndarray
    axial_stiffness_N: float
    body_mass_kg: np.ndarray
    body_offset_m: np.ndarray


def chain_of(model, rotation, subdivision):
    """StaticChain of a FlexibleTetherModel with ``subdivision`` segments per element."""
    m_seg = model.elements * subdivision
    le = model.length_m / m_seg
    rho_a = model.mass_per_length_kg_m
    point_mass = np.full(m_seg + 1, rho_a * le)
    point_mass[[0, -1]] = rho_a * le / 2
    offsets = -np.array([rotation @ np.asarray(model.mother_attachment_m, float),
                         rotation @ np.asarray(model.end_attachment_m, float)])
    return StaticChain(point_mass, np.full(m_seg, le), model.axial_stiffness_N,
                       np.array([model.mother_mass_kg, model.end_mass_kg]), offsets)


def _frame_acceleration(d, force, mass, omega, chord):
    """a_c, omega x (omega x d) and alpha of the rigid mode (module docstring)."""
    total = mass.sum()
    a_c = force.sum(axis=0) / total
    centripetal = np.cross(omega, np.cross(omega, d))
    torque = np.cross(d, force - mass[:, None] * centripetal).sum(axis=0)
    inertia = (mass * np.einsum("ij,ij->i", d, d)).sum() * np.eye(3) - np.einsum("i,ij,ik->jk", mass, d, d)
    across = np.eye(3) - np.outer(chord, chord)            # no angular acceleration about the chord
    reduced = across @ inertia @ across + np.outer(chord, chord)
    alpha = across @ np.linalg.solve(reduced, across @ torque)
    return a_c, centripetal, alpha


def _effective_loads(offsets, chain, r_cm, v_cm, mu, point_loads, perturbing_gravity):
    """Every point's external force minus its share of the frame's acceleration (M+1, 3), the
    bodies folded into the end points (module docstring; tensions not included)."""
    h = np.cross(r_cm, v_cm)
    omega = h / np.dot(r_cm, r_cm)
    d = np.vstack([offsets, offsets[[0, -1]] + chain.body_offset_m])   # tether points, then the bodies
    mass = np.r_[chain.point_mass_kg, chain.body_mass_kg]
    every = r_cm + d
    # gravity minus its value at r_cm (which moves the frame and the points alike)
    force = -mu * mass[:, None] * (every / np.linalg.norm(every, axis=1, keepdims=True) ** 3
                                   - r_cm / np.linalg.norm(r_cm) ** 3)
    if perturbing_gravity is not None:
        force += perturbing_gravity(every, mass)
    force[:-2] += point_loads(every[:-2], v_cm + np.cross(omega, d[:-2]))
    chord = offsets[-1] - offsets[0]
    a_c, centripetal, alpha = _frame_acceleration(d, force, mass, omega, chord / np.linalg.norm(chord))
    out = force - mass[:, None] * (a_c + centripetal + np.cross(alpha, d))
    out[0] += out[-2]
    out[-3] += out[-1]
    return out[:-2]


def residual_forces(offsets, chain, r_cm, v_cm, mu, point_loads, perturbing_gravity=None):
    """Out-of-balance force (N) at every point (M+1, 3), the bodies' loads on their end points, and
    the segments' tensions (M,), of the tether points at ``offsets`` (M+1, 3) from r_cm (inertial;
    offsets rather than positions keep the segments' lengths exact to ~1e-13 m). ``point_loads(x, v)``
    gives the forces (M+1, 3) on the tether points at x moving with v, ``perturbing_gravity(x, m)``
    the non-central gravity forces on points x of masses m (bodies included). The tensions are
    internal: they change neither a_c nor the torque, so they add to the effective loads."""
    out = _effective_loads(offsets, chain, r_cm, v_cm, mu, point_loads, perturbing_gravity)
    segment = np.diff(offsets, axis=0)
    length = np.linalg.norm(segment, axis=1)
    tension = chain.axial_stiffness_N * (length / chain.rest_length_m - 1.0)
    pull = (tension / length)[:, None] * segment
    out[:-1] += pull
    out[1:] -= pull
    return out, tension


def _rotation_onto(a, b):
    """Rotation matrix turning unit vector a onto unit vector b (the shortest turn)."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-300:
        return np.eye(3)
    k = axis / s
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * kx + (1.0 - c) * (kx @ kx)


def equilibrium_offsets(chain, straight_offsets, r_cm, v_cm, mu, point_loads, perturbing_gravity=None):
    """Tether points (M+1, 3) of the static equilibrium as offsets from r_cm, from the straight
    line ``straight_offsets`` (its centre of mass at r_cm, its chord the direction kept); raises
    StaticsError.

    Fixed-point iteration of the string's own structure: with the effective loads f_j of the
    current shape, the balance of points 0..j gives segment j's tension vector -sum_{i<=j} f_i
    (the last point's balance is the vanishing total), its direction the segment's and its length
    the elastic law l0 (1 + T / EA); the new shape is then put back on the centre of mass and its
    chord turned onto the kept direction. The loads depend on the shape weakly (the Lorentz force
    through the segment directions), so the iteration contracts.
    """
    u = straight_offsets[-1] - straight_offsets[0]
    u = u / np.linalg.norm(u)
    mass = np.r_[chain.point_mass_kg, chain.body_mass_kg]
    offsets = straight_offsets.copy()
    scale = chain.rest_length_m.sum()
    for _ in range(MAX_ITERATIONS):
        f = _effective_loads(offsets, chain, r_cm, v_cm, mu, point_loads, perturbing_gravity)
        tension_vector = -np.cumsum(f[:-1], axis=0)
        tension = np.linalg.norm(tension_vector, axis=1)
        direction = tension_vector / np.maximum(tension, 1e-300)[:, None]
        if np.any(direction @ u < 0.5):
            raise StaticsError("no taut static equilibrium under the initial loads (the tension's line folds "
                               f"back: smallest tension {tension.min():.3g} N)")
        steps = (chain.rest_length_m * (1.0 + tension / chain.axial_stiffness_N))[:, None] * direction
        new = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
        new = new @ _rotation_onto((new[-1] - new[0]) / np.linalg.norm(new[-1] - new[0]), u).T
        every = np.vstack([new, new[[0, -1]] + chain.body_offset_m])
        new -= mass @ every / mass.sum()
        change = np.abs(new - offsets).max()
        offsets = new
        if change < CONVERGED * scale:
            break
    else:
        raise StaticsError(f"no static equilibrium under the initial loads: the iteration did not settle "
                           f"(last change {change:.3g} m)")
    out, tension = residual_forces(offsets, chain, r_cm, v_cm, mu, point_loads, perturbing_gravity)
    if not (np.all(tension > 0.0) and np.abs(out).max() < RESIDUAL_TOLERANCE * tension.max()):
        raise StaticsError(f"no taut static equilibrium under the initial loads (smallest segment tension "
                           f"{tension.min():.3g} N, largest residual {np.abs(out).max():.3g} N)")
    return offsets


def tangents(points, rest_length_m):
    """Slopes dr/ds (ds unstretched) at every chain point (M+1, 3): second-order differences."""
    le = rest_length_m[0]
    slopes = np.empty_like(points)
    slopes[1:-1] = (points[2:] - points[:-2]) / (2 * le)
    slopes[0] = (-3 * points[0] + 4 * points[1] - points[2]) / (2 * le)
    slopes[-1] = (3 * points[-1] - 4 * points[-2] + points[-3]) / (2 * le)
    return slopes


def equilibrium_shape(model, r_cm, v_cm, libration_deg, mu, point_loads, perturbing_gravity=None):
    """(points (N+1, 3), slopes (N+1, 3) or None) of the model's static equilibrium as offsets from
    the centre of mass r_cm (builder.build ``initial_shape``); point_loads and perturbing_gravity as
    in residual_forces, on the statics' chain (its M+1 points, mother to far end)."""
    from edt_exudyn.physics.tether.builder import _line_geometry
    direction, rotation, _, _, _ = _line_geometry(model, r_cm, v_cm, libration_deg, mu)
    lumped = model.discretisation == "lumped_mass"
    sub = 1 if lumped else ANCF_SUBDIVISION
    chain = chain_of(model, rotation, sub)
    line = np.cumsum(np.r_[0.0, chain.rest_length_m])[:, None] * direction
    every = np.vstack([line, line[[0, -1]] + chain.body_offset_m])
    mass = np.r_[chain.point_mass_kg, chain.body_mass_kg]
    straight = line - mass @ every / mass.sum()
    offsets = equilibrium_offsets(chain, straight, r_cm, v_cm, mu, point_loads, perturbing_gravity)
    if lumped:
        return offsets, None
    return offsets[::sub], tangents(offsets, chain.rest_length_m)[::sub]
