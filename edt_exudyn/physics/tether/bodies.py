"""Live end bodies of the lumped chain: gravity-gradient torque and attitude outputs.

Each rigid body (mother satellite, end mass) carries a ``LoadTorqueVector`` (builder.py) set at
every step to the gravity-gradient torque tau = 3 mu/|r|^5 r x (I r) (physics/kernels/tether_loads.py,
I the inertia tensor turned into the inertial frame). It changes at the orbit rate and the body's
own rate, ~5e-4 of itself over a 0.5 s step on EM1's orbit, so holding it over a step is harmless
(gravity itself is not held: it changes by ~1e-3 of itself per step and feeds the orbit). The
Lorentz force acts on the tether and reaches the bodies at their attachment points, so it torques
them through the offsets; drag acts at the mother's centre of mass (no torque, no centre of
pressure in the model files).
"""
from __future__ import annotations

import numpy as np

from edt_exudyn.physics.kernels.tether_loads import gravity_gradient_torque, rotation_matrix
from edt_exudyn.physics.tether.builder import inertia_tensor


class BodyTorques:
    """Pre-step hook: the gravity-gradient torque on both rigid bodies (module docstring)."""

    def __init__(self, handles):
        model = handles.model
        self.loads = handles.torque_loads
        self.mu = handles.mu_m3_s2
        self.inertia = [np.ascontiguousarray(inertia_tensor(i)) for i in (model.mother_inertia_kg_m2,
                                                                        model.end_inertia_kg_m2)]
        reference = handles.load_points.reference_blocks_m
        self.reference = np.ascontiguousarray(reference)
        last = reference.shape[0] - 2
        self.blocks = ((0, 1), (last, last + 1))     # (position, rotation vector) blocks of each body
        self.torques = np.zeros((2, 3))
        self.frame = handles.frame     # relative coordinates: the bodies are at the frame's origin plus q

    @staticmethod
    def needed(handles):
        """False when both inertias are isotropic: r x (I r) = 0, no torque at any attitude."""
        model = handles.model
        return any(not np.allclose(t, t[0, 0] * np.eye(3)) for t in
                   (inertia_tensor(model.mother_inertia_kg_m2), inertia_tensor(model.end_inertia_kg_m2)))

    def __call__(self, mbs, t, q, q_t):
        blocks = self.reference + q.reshape(-1, 3)
        for k, (pos, rot) in enumerate(self.blocks):
            r = blocks[pos] if self.frame is None else blocks[pos] + self.frame.position
            tau = gravity_gradient_torque(r, rotation_matrix(blocks[rot]), self.inertia[k], self.mu)
            self.torques[k] = tau
            mbs.SetLoadParameter(self.loads[k], "loadVector", list(tau))


def orbital_quaternions(rotations, cm_position, cm_velocity):
    """Attitude of each body relative to the orbital frame of the centre of mass (e_r, e_t, e_n)
    as unit quaternions (w, x, y, z), w >= 0; rotations (n, 2, 3, 3) body to inertial."""
    e_r = cm_position / np.linalg.norm(cm_position, axis=1, keepdims=True)
    h = np.cross(cm_position, cm_velocity)
    e_n = h / np.linalg.norm(h, axis=1, keepdims=True)
    e_t = np.cross(e_n, e_r)
    frame = np.stack([e_r, e_t, e_n], axis=2)                 # orbital to inertial, columns
    relative = np.einsum("nji,nbjk->nbik", frame, rotations)  # body to orbital
    return _quaternion(relative)


def _quaternion(m):
    """Unit quaternions (..., 4) as (w, x, y, z) of rotation matrices (..., 3, 3)."""
    from scipy.spatial.transform import Rotation
    xyzw = Rotation.from_matrix(m.reshape(-1, 3, 3)).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1).reshape(m.shape[:-2] + (4,))
    return q * np.where(q[..., :1] < 0.0, -1.0, 1.0)
