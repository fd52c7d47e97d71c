"""Batch forward kinematics and gravity torque of a fixed-base tree of 1-DOF joints, in numpy.

Pinocchio evaluates one configuration at a time; analysing a workspace grid or a recording needs
millions. ``JointTree`` holds the model's constant geometry as arrays and evaluates ``N``
configurations at once. Body ``b`` is moved by Pinocchio joint ``b``; body 0 is the ground.

For body b with parent p, placement (R_pl, t_pl) and unit axis u (joint frame):

    R_b = R_p R_pl Rot(u, q_b)                 (revolute, Rodrigues: I + sin q K + (1 - cos q) K^2)
    o_b = o_p + R_p t_pl  (+ R_p R_pl u q_b, prismatic)
    z_b = R_p R_pl u                           (world axis)

Gravity torque (g the gravity vector, c_k the world CoM and m_k the mass of body k):

    U_g = -sum_k m_k g . c_k
    dU_g/dq_b = -(g x z_b) . sum_{k in subtree(b)} m_k (c_k - o_b)     (revolute)
    dU_g/dq_b = -(g . z_b) sum_{k in subtree(b)} m_k                    (prismatic)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pinocchio as pin


def skew(vector: np.ndarray) -> np.ndarray:
    """Cross-product matrix K with K v = vector x v."""
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass(frozen=True)
class Frames:
    """World frames of every body for N configurations.

    Attributes
    ----------
    rotation
        ``(N, B, 3, 3)`` body orientations (body 0: identity).
    origin
        ``(N, B, 3)`` joint origins (body 0: zero).
    axis
        ``(N, B, 3)`` world joint axes (body 0: zero).
    """

    rotation: np.ndarray
    origin: np.ndarray
    axis: np.ndarray

    def points(self, bodies: np.ndarray, local_points: np.ndarray) -> np.ndarray:
        """World positions ``(N, K, 3)`` of K points fixed in ``bodies`` at ``local_points``."""
        rotation = self.rotation[:, bodies]
        return self.origin[:, bodies] + np.einsum('nkij,kj->nki', rotation, local_points)


@dataclass(frozen=True)
class JointTree:
    """Constant geometry of a Pinocchio model, as arrays for batch evaluation.

    Attributes
    ----------
    parents
        Parent body of each body (``parents[0] = 0``).
    velocity_index
        Column of each body's joint in the full joint-position vector (``-1`` for body 0).
    prismatic
        Whether each body's joint is prismatic (else revolute or continuous).
    placement_rotation, placement_translation, local_axis
        Joint placement in the parent's frame and joint axis in its own frame.
    subtree
        ``(B, B)`` matrix, ``subtree[b, k] = 1`` when body k is b or one of its descendants.
    """

    parents: np.ndarray
    velocity_index: np.ndarray
    prismatic: np.ndarray
    placement_rotation: np.ndarray
    placement_translation: np.ndarray
    local_axis: np.ndarray
    subtree: np.ndarray

    @classmethod
    def from_model(cls, model: pin.Model, *, kinds: Sequence[str]) -> JointTree:
        """Read the geometry of ``model`` (``kinds``: the URDF type of joints 1..n)."""
        bodies = model.njoints
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        parents = np.array(model.parents, dtype=np.intp)
        velocity_index = np.full(bodies, -1, dtype=np.intp)
        prismatic = np.zeros(bodies, dtype=bool)
        placement_rotation = np.tile(np.eye(3), (bodies, 1, 1))
        placement_translation = np.zeros((bodies, 3))
        local_axis = np.zeros((bodies, 3))
        for body in range(1, bodies):
            velocity_index[body] = model.joints[body].idx_v
            prismatic[body] = kinds[body - 1] == 'prismatic'
            motion = np.array(data.joints[body].S).reshape(6)
            axis = motion[:3] if prismatic[body] else motion[3:]
            local_axis[body] = axis / np.linalg.norm(axis)
            placement_rotation[body] = model.jointPlacements[body].rotation
            placement_translation[body] = model.jointPlacements[body].translation
        subtree = np.zeros((bodies, bodies))
        for body in range(bodies):
            ancestor = body
            while True:
                subtree[ancestor, body] = 1.0
                if ancestor == 0:
                    break
                ancestor = parents[ancestor]
        return cls(parents, velocity_index, prismatic, placement_rotation,
                   placement_translation, local_axis, subtree)

    @property
    def body_count(self) -> int:
        return int(self.parents.shape[0])

    def supports(self, body: int) -> list[int]:
        """Bodies from the ground (excluded) down to ``body`` (included), root first."""
        chain = []
        while body != 0:
            chain.append(body)
            body = int(self.parents[body])
        return chain[::-1]

    def forward(self, full_positions: np.ndarray) -> Frames:
        """World frames for ``(N, nv)`` joint positions (all model joints, mimic filled)."""
        positions = np.atleast_2d(np.asarray(full_positions, dtype=float))
        count = positions.shape[0]
        bodies = self.body_count
        rotation = np.empty((count, bodies, 3, 3))
        origin = np.empty((count, bodies, 3))
        axis = np.zeros((count, bodies, 3))
        rotation[:, 0] = np.eye(3)
        origin[:, 0] = 0.0
        for body in range(1, bodies):
            parent = self.parents[body]
            value = positions[:, self.velocity_index[body]]
            parent_rotation = rotation[:, parent]
            placed = parent_rotation @ self.placement_rotation[body]
            axis_world = placed @ self.local_axis[body]
            axis[:, body] = axis_world
            origin[:, body] = origin[:, parent] + parent_rotation @ self.placement_translation[body]
            if self.prismatic[body]:
                origin[:, body] += axis_world * value[:, None]
                rotation[:, body] = placed
                continue
            cross = skew(self.local_axis[body])
            sine = np.sin(value)[:, None, None]
            versine = (1.0 - np.cos(value))[:, None, None]
            rotation[:, body] = placed + sine * (placed @ cross) + versine * (placed @ (cross @ cross))
        return Frames(rotation, origin, axis)

    def gravity_torque(
        self, frames: Frames, masses: np.ndarray, levers: np.ndarray, gravity: np.ndarray
    ) -> np.ndarray:
        """Gravity torque ``(N, nv)`` on every model joint.

        ``masses`` (B,) and ``levers`` (B, 3) are each body's mass and CoM in its joint frame.
        """
        centres = frames.points(np.arange(self.body_count), levers)
        weighted = centres * masses[None, :, None]
        subtree_moment = np.einsum('bk,nkx->nbx', self.subtree, weighted)
        subtree_mass = self.subtree @ masses
        arm = subtree_moment - subtree_mass[None, :, None] * frames.origin
        gravity_cross_axis = np.cross(gravity[None, None, :], frames.axis)
        revolute = -np.einsum('nbx,nbx->nb', gravity_cross_axis, arm)
        prismatic = -subtree_mass[None, :] * (frames.axis @ gravity)
        per_body = np.where(self.prismatic[None, :], prismatic, revolute)
        tau = np.empty((per_body.shape[0], self.body_count - 1))
        tau[:, self.velocity_index[1:]] = per_body[:, 1:]
        return tau
