"""A robot with springs: torques, counter-torque and efficiency for one or many configurations.

Sign conventions (DESIGN.md section 2), all along ``JointState.effort``:

    gravity_torque   g(q) = dU_g/dq          what actuators hold without springs
    spring_torque    s(q) = -dU_s/dq         what the springs apply
    residual_torque  r(q) = g(q) - s(q)      what actuators must still apply

A spring of tension T between P (body i) and D (body j), L = D - P, l = abs(L), applies at each
joint u on its path (axis z_u, origin o_u)

    s_u = -(T / l) L . (z_u x (D - o_u))     (revolute),     s_u = -(T / l) L . z_u   (prismatic)

since dU_s/dq_u = T (L / l) . dD/dq_u. The zero-free-length split is in ``split``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Iterator, Mapping, Sequence

import numpy as np

from spring_balance_ros.core.attachments import (
    PlanarGeometry, resolve_spring, ResolvedSpring, Spring)
from spring_balance_ros.core.errors import AttachmentError, JointStateError
from spring_balance_ros.core.kinematics import Frames
from spring_balance_ros.core.robot import Payload, Robot
from spring_balance_ros.core.split import build_split_plan, link_lengths, SplitPlan
from spring_balance_ros.core.springs import ZeroFreeLength

DEFAULT_CHUNK = 8192
_LENGTH_FLOOR = 1e-12


@dataclass(frozen=True)
class Evaluation:
    """Everything the core computes for a configuration (1-D arrays) or a batch (leading N).

    Joint-space arrays are ``(..., n)`` in ``joint_names`` order; spring arrays ``(..., S)`` in
    ``spring_names`` order.

    Attributes
    ----------
    gravity_torque, spring_torque, residual_torque
        g, s and r = g - s.
    balancing_torque, internal_torque
        The split of the ZFL springs' torque: ground pair terms (they balance gravity) and
        moving-moving pair terms (internal counter-torque, signed).
    counter_torque
        C_u, the sum of the magnitudes of the moving-moving terms at joint u.
    joint_efficiency
        (B_u + C_u / 2) / (B_u + C_u), B_u the sum of magnitudes of the ground terms; 1 where 0.
    system_efficiency
        (X + M / 2) / (X + M) from the ground (X) and moving-moving (M) pseudo-stiffnesses.
    spring_efficiency
        x / (x + y) per spring (second paper eq. 18-22); NaN where undefined.
    spring_length, spring_tension, spring_energy
        Each spring's l, T and stored energy.
    """

    joint_names: tuple[str, ...]
    spring_names: tuple[str, ...]
    positions: np.ndarray
    gravity_torque: np.ndarray
    spring_torque: np.ndarray
    residual_torque: np.ndarray
    balancing_torque: np.ndarray
    internal_torque: np.ndarray
    counter_torque: np.ndarray
    joint_efficiency: np.ndarray
    system_efficiency: np.ndarray
    spring_efficiency: np.ndarray
    spring_length: np.ndarray
    spring_tension: np.ndarray
    spring_energy: np.ndarray

    ARRAY_FIELDS = (
        'positions', 'gravity_torque', 'spring_torque', 'residual_torque', 'balancing_torque',
        'internal_torque', 'counter_torque', 'joint_efficiency', 'system_efficiency',
        'spring_efficiency', 'spring_length', 'spring_tension', 'spring_energy')

    def row(self, index: int) -> Evaluation:
        """One configuration of a batch."""
        return replace(self, **{name: getattr(self, name)[index] for name in self.ARRAY_FIELDS})

    @classmethod
    def concatenate(cls, parts: Sequence[Evaluation]) -> Evaluation:
        """Join batch evaluations along the batch axis."""
        first = parts[0]
        return replace(first, **{name: np.concatenate([getattr(part, name) for part in parts])
                                 for name in cls.ARRAY_FIELDS})


@dataclass(frozen=True)
class BalanceOptions:
    """Geometry options from the config's ``robot`` section used to place springs."""

    link_lengths: Mapping[str, float] = field(default_factory=dict)
    distal_joints: Mapping[str, str] = field(default_factory=dict)
    tips: Mapping[str, Sequence[float]] = field(default_factory=dict)


class BalanceModel:
    """A robot and its springs, built once; evaluation allocates only its results.

    Parameters
    ----------
    robot
        The robot (with its gravity and payload).
    springs
        The springs, in the order of every spring array.
    options
        Link lengths, distal joints and tips for planar attachments and pseudo-stiffness.
    """

    def __init__(
        self, robot: Robot, springs: Sequence[Spring], *, options: BalanceOptions | None = None
    ) -> None:
        self.robot = robot
        self.springs = tuple(springs)
        self.options = options or BalanceOptions()
        names = [spring.name for spring in self.springs]
        duplicates = sorted({name for name in names if names.count(name) > 1})
        if duplicates:
            raise AttachmentError(f'duplicate spring name(s): {", ".join(duplicates)}')
        self.spring_names = tuple(names)
        self.joint_names = robot.joint_names
        neutral = robot.tree.forward(np.zeros((1, robot.model.nv)))
        geometry = PlanarGeometry(robot, neutral, self.options.distal_joints, self.options.tips)
        self.resolved: tuple[ResolvedSpring, ...] = tuple(
            resolve_spring(robot, spring, geometry) for spring in self.springs)
        try:
            lengths = link_lengths(robot, [item for item in self.resolved
                                           if isinstance(item.spring.law, ZeroFreeLength)],
                                   neutral.origin[0], self.options.link_lengths)
        except ValueError as err:
            raise AttachmentError(str(err)) from err
        self.link_length_by_body = lengths
        self.plan: SplitPlan = build_split_plan(robot, self.resolved, lengths)
        self._prepare_arrays()
        self.peak_counter_torque = self._peak_counter_torque(neutral)

    # -- derived models ------------------------------------------------------------------------

    def with_payload(self, payload: Payload | None) -> BalanceModel:
        """The same springs on the robot carrying ``payload``."""
        return BalanceModel(self.robot.with_payload(payload), self.springs, options=self.options)

    def with_springs(self, springs: Sequence[Spring]) -> BalanceModel:
        """The same robot with other springs."""
        return BalanceModel(self.robot, springs, options=self.options)

    @property
    def split_excluded(self) -> Mapping[str, str]:
        """Springs left out of the split (non-ZFL, prismatic path), with the reason."""
        return self.plan.excluded

    @property
    def spring_efficiency_reasons(self) -> dict[str, str]:
        """Why a spring's efficiency is NaN, by spring name (only springs where it is)."""
        reasons = dict(self.plan.excluded)
        for name, value in self.plan.efficiency_class.items():
            if ' ' in value:  # a reason, not a class name
                reasons[name] = value
        return reasons

    # -- set-up ---------------------------------------------------------------------------------

    def _prepare_arrays(self) -> None:
        resolved = self.resolved
        count = len(resolved)
        self._attachment_bodies = np.array(
            [item.proximal_body for item in resolved] + [item.distal_body for item in resolved],
            dtype=np.intp)
        self._attachment_locals = np.array(
            [item.proximal_local for item in resolved] + [item.distal_local for item in resolved],
            dtype=float).reshape(2 * count, 3)
        entries = [(index, body) for index, item in enumerate(resolved) for body in item.path[1:]]
        self._entry_spring = np.array([entry[0] for entry in entries], dtype=np.intp)
        self._entry_body = np.array([entry[1] for entry in entries], dtype=np.intp)
        self._entry_prismatic = self.robot.tree.prismatic[self._entry_body]
        scatter = np.zeros((len(entries), self.robot.model.nv))
        scatter[np.arange(len(entries)), self.robot.tree.velocity_index[self._entry_body]] = 1.0
        self._entry_scatter = scatter
        self._zfl = np.array([isinstance(item.spring.law, ZeroFreeLength) for item in resolved])
        self._zfl_stiffness = np.array([getattr(item.spring.law, 'stiffness', 0.0)
                                        for item in resolved])
        self._velocity_bodies = np.argsort(self.robot.tree.velocity_index[1:]) + 1
        plan = self.plan
        self._pair_moving = ~plan.pair_ground
        self._pair_spans = plan.pair_span
        self._efficiency_defined = np.array(
            [name in plan.efficiency_class and ' ' not in plan.efficiency_class[name]
             for name in self.spring_names])

    def _peak_counter_torque(self, neutral: Frames) -> np.ndarray:
        """Z_u = sum over moving-moving pairs spanning u of k abs(w_t) abs(w_t') (constant)."""
        plan = self.plan
        if plan.pair_count == 0:
            return np.zeros(len(self.joint_names))
        segments = self._segments(neutral, *self._attachment_points(neutral))[0]
        norms = np.linalg.norm(segments, axis=-1)
        magnitude = plan.pair_stiffness * norms[plan.pair_first] * norms[plan.pair_second]
        magnitude = magnitude * self._pair_moving
        return (magnitude @ plan.pair_span) @ np.abs(self.robot.mimic_matrix)

    # -- evaluation ----------------------------------------------------------------------------

    def _attachment_points(self, frames: Frames) -> tuple[np.ndarray, np.ndarray]:
        points = frames.points(self._attachment_bodies, self._attachment_locals)
        count = len(self.resolved)
        return points[:, :count], points[:, count:]

    def _segments(self, frames: Frames, proximal: np.ndarray, distal: np.ndarray) -> np.ndarray:
        points = np.concatenate([frames.origin, proximal, distal], axis=1)
        return points[:, self.plan.segment_end] - points[:, self.plan.segment_start]

    def positions_from_names(self, names: Sequence[str], positions: Sequence[float]) -> np.ndarray:
        """Model-order positions from a name-keyed message (see ``Robot.positions_from_names``)."""
        return self.robot.positions_from_names(names, positions)

    def evaluate(self, positions: Sequence[float]) -> Evaluation:
        """Evaluate one configuration (positions in ``joint_names`` order).

        Gravity comes from Pinocchio's ``computeGeneralizedGravity``; the rest as in the batch.
        """
        q = np.asarray(positions, dtype=float)
        if q.shape != (len(self.joint_names),):
            raise JointStateError(
                f'expected {len(self.joint_names)} positions ({", ".join(self.joint_names)}), '
                f'got shape {q.shape}')
        evaluation = self._evaluate_rows(q[None, :], gravity=self.robot.gravity_torque(q)[None])
        return evaluation.row(0)

    def evaluate_batch(
        self, positions: np.ndarray, *, chunk: int = DEFAULT_CHUNK
    ) -> Evaluation:
        """Evaluate ``(N, n)`` configurations, ``chunk`` rows at a time."""
        return Evaluation.concatenate(list(self.iter_batches(positions, chunk=chunk)))

    def iter_batches(self, positions: np.ndarray, *, chunk: int = DEFAULT_CHUNK
                     ) -> Iterator[Evaluation]:
        """Evaluate ``(N, n)`` configurations as a stream of chunk evaluations."""
        batch = np.asarray(positions, dtype=float)
        if batch.ndim != 2 or batch.shape[1] != len(self.joint_names):
            raise JointStateError(
                f'expected an (N, {len(self.joint_names)}) array of positions, got {batch.shape}')
        if batch.shape[0] == 0:
            yield self._evaluate_rows(batch, gravity=None)
            return
        for start in range(0, batch.shape[0], chunk):
            yield self._evaluate_rows(batch[start:start + chunk], gravity=None)

    def _evaluate_rows(self, q: np.ndarray, *, gravity: np.ndarray | None) -> Evaluation:
        robot = self.robot
        plan = self.plan
        full = robot.full_positions(q)
        frames = robot.tree.forward(full)
        if gravity is None:
            gravity = robot.reduce_torque(robot.tree.gravity_torque(
                frames, robot.body_masses, robot.body_levers, robot.gravity))
        count = q.shape[0]
        proximal, distal = self._attachment_points(frames)
        spring_vector = distal - proximal
        length = np.linalg.norm(spring_vector, axis=-1)
        tension = np.empty_like(length)
        energy = np.empty_like(length)
        for index, item in enumerate(self.resolved):
            tension[:, index] = item.spring.law.tension(length[:, index])
            energy[:, index] = item.spring.law.energy(length[:, index])
        per_length = np.where(self._zfl, self._zfl_stiffness,
                              tension / np.maximum(length, _LENGTH_FLOOR))

        # spring torque at every (spring, path joint) entry, scattered onto model joints
        axis = frames.axis[:, self._entry_body]
        vector = spring_vector[:, self._entry_spring]
        lever = distal[:, self._entry_spring] - frames.origin[:, self._entry_body]
        moment = np.where(self._entry_prismatic, np.einsum('nex,nex->ne', vector, axis),
                          np.einsum('nex,nex->ne', vector, np.cross(axis, lever)))
        spring_full = (-per_length[:, self._entry_spring] * moment) @ self._entry_scatter
        spring_torque = robot.reduce_torque(spring_full)

        joints = len(self.joint_names)
        if plan.pair_count:
            segments = self._segments(frames, proximal, distal)
            first = segments[:, plan.pair_first]
            second = segments[:, plan.pair_second]
            joint_axes = frames.axis[:, self._velocity_bodies]
            cross = np.cross(first, second)
            term_torque = (np.einsum('npx,nux->npu', cross, joint_axes)
                           * (plan.pair_stiffness[:, None] * plan.pair_span)[None])
            if robot.has_mimic:
                term_torque = term_torque @ robot.mimic_matrix
            ground = plan.pair_ground
            balancing = term_torque[:, ground].sum(axis=1)
            internal = term_torque[:, ~ground].sum(axis=1)
            ground_magnitude = np.abs(term_torque[:, ground]).sum(axis=1)
            counter = np.abs(term_torque[:, ~ground]).sum(axis=1)
            pseudo = np.abs(plan.pair_stiffness * np.einsum('npx,npx->np', first, second)
                            / plan.pair_normaliser)
            ground_pseudo = pseudo[:, ground].sum(axis=1)
            moving_pseudo = pseudo[:, ~ground].sum(axis=1)
            spring_x = pseudo @ plan.efficiency_x
            spring_y = pseudo @ plan.efficiency_y
        else:
            balancing = internal = ground_magnitude = counter = np.zeros((count, joints))
            ground_pseudo = moving_pseudo = np.zeros(count)
            spring_x = spring_y = np.zeros((count, len(self.springs)))
        joint_efficiency = _efficiency(ground_magnitude, counter)
        system_efficiency = _efficiency(ground_pseudo, moving_pseudo)
        spring_efficiency = np.where(
            self._efficiency_defined,
            np.divide(spring_x, spring_x + spring_y, out=np.ones_like(spring_x),
                      where=(spring_x + spring_y) > 0.0),
            np.nan)
        return Evaluation(
            joint_names=self.joint_names,
            spring_names=self.spring_names,
            positions=q,
            gravity_torque=gravity,
            spring_torque=spring_torque,
            residual_torque=gravity - spring_torque,
            balancing_torque=balancing,
            internal_torque=internal,
            counter_torque=counter,
            joint_efficiency=joint_efficiency,
            system_efficiency=system_efficiency,
            spring_efficiency=spring_efficiency,
            spring_length=length,
            spring_tension=tension,
            spring_energy=energy,
        )

    def energy(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gravitational and elastic energy ``(N,)`` each, for finite-difference checks."""
        q = np.atleast_2d(np.asarray(positions, dtype=float))
        robot = self.robot
        frames = robot.tree.forward(robot.full_positions(q))
        centres = frames.points(np.arange(robot.tree.body_count), robot.body_levers)
        gravitational = -np.einsum('nbx,x,b->n', centres, robot.gravity, robot.body_masses)
        proximal, distal = self._attachment_points(frames)
        length = np.linalg.norm(distal - proximal, axis=-1)
        elastic = np.zeros(q.shape[0])
        for index, item in enumerate(self.resolved):
            elastic += item.spring.law.energy(length[:, index])
        return gravitational, elastic


def _efficiency(balancing: np.ndarray, counter: np.ndarray) -> np.ndarray:
    """(B + C / 2) / (B + C), and 1 where B + C = 0."""
    total = balancing + counter
    return np.divide(balancing + 0.5 * counter, total, out=np.ones_like(total),
                     where=total > 0.0)
