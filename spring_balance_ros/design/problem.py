"""What every design step works on: a robot (with its payload), springs and a workspace.

It comes from a ``BalanceConfig`` (then results can be written back as a config) or from a
``BalanceModel`` (the node's view). The balance of a design is checked on the core's model, over a
grid of the workspace: the largest ``abs(residual_torque)`` per joint.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable, Mapping, Sequence

import numpy as np

from spring_balance_ros.core.attachments import Spring
from spring_balance_ros.core.balance import BalanceModel, BalanceOptions
from spring_balance_ros.core.config import BalanceConfig
from spring_balance_ros.core.robot import Payload, Robot
from spring_balance_ros.core.workspace import grid_axes, grid_configurations, workspace_ranges

CHECK_STEPS_DEG = (5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0)
MAX_CHECK_CONFIGURATIONS = 20000
DEFAULT_RELATIVE_TOLERANCE = 1e-6  # of the largest gravity torque over the check grid
_UNSET = object()


@dataclass(frozen=True)
class BalanceCheck:
    """The balance of springs over the workspace check grid.

    Attributes
    ----------
    max_abs_residual
        Largest ``abs(residual_torque)`` per joint (N m, or N for prismatic joints).
    max_abs_gravity
        Largest ``abs(gravity_torque)`` over all joints (the scale of the default tolerance).
    efficiency_index
        Mean system efficiency over the same configurations.
    configurations, step_deg, sampled
        The grid: its size and step, or ``sampled`` (seeded uniform samples) when even a 90 deg
        grid would exceed ``MAX_CHECK_CONFIGURATIONS``.
    """

    max_abs_residual: np.ndarray
    max_abs_gravity: float
    efficiency_index: float
    configurations: int
    step_deg: float | None
    sampled: bool

    @property
    def worst(self) -> float:
        return float(np.max(self.max_abs_residual, initial=0.0))

    def describe(self) -> str:
        if self.sampled:
            return f'{self.configurations} sampled configurations'
        return f'{self.configurations} configurations, every {self.step_deg:g} deg'


@dataclass(frozen=True, eq=False)
class DesignProblem:
    """A robot with springs over a workspace, optionally backed by its config."""

    robot: Robot
    options: BalanceOptions
    springs: tuple[Spring, ...]
    workspace_deg: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    config: BalanceConfig | None = None

    @classmethod
    def from_source(
        cls,
        source: BalanceConfig | BalanceModel | DesignProblem,
        *,
        workspace_deg: Mapping[str, tuple[float, float]] | None = None,
        payload: Payload | None | object = _UNSET,
    ) -> DesignProblem:
        """From a config, a model (workspace: ``workspace_deg`` or URDF limits) or a problem.

        ``payload`` replaces the payload when given (``None`` removes it).
        """
        if isinstance(source, DesignProblem):
            problem = source
            if workspace_deg is not None:
                problem = replace(problem, workspace_deg=dict(workspace_deg))
        elif isinstance(source, BalanceConfig):
            config = source
            if payload is not _UNSET:
                config = config.with_payload(payload)  # type: ignore[arg-type]
                payload = _UNSET
            robot = config.build_model().robot  # the model validates names against the URDF
            problem = cls(robot, config.options, tuple(config.springs),
                          dict(workspace_deg if workspace_deg is not None
                               else config.workspace_deg), config)
        else:
            problem = cls(source.robot, source.options, tuple(source.springs),
                          dict(workspace_deg or {}), None)
        if payload is not _UNSET:
            problem = problem.with_payload(payload)  # type: ignore[arg-type]
        return problem

    @property
    def payload(self) -> Payload | None:
        return self.robot.payload

    def model(self, springs: Sequence[Spring] | None = None) -> BalanceModel:
        return BalanceModel(self.robot, self.springs if springs is None else springs,
                            options=self.options)

    def with_springs(self, springs: Sequence[Spring]) -> DesignProblem:
        config = None if self.config is None else self.config.with_springs(springs)
        return replace(self, springs=tuple(springs), config=config)

    def with_payload(self, payload: Payload | None) -> DesignProblem:
        config = None if self.config is None else self.config.with_payload(payload)
        return replace(self, robot=self.robot.with_payload(payload), config=config)

    # -- workspace -----------------------------------------------------------------------------

    def ranges(self) -> np.ndarray:
        return workspace_ranges(self.model([]), self.workspace_deg)

    def grid(self, step_deg: float) -> np.ndarray:
        prismatic = np.array([joint.kind == 'prismatic' for joint in self.robot.actuated_joints])
        return grid_configurations(grid_axes(self.ranges(), step_deg=step_deg,
                                             prismatic=prismatic))

    def check_configurations(
        self, *, step_deg: float | None = None,
        max_configurations: int = MAX_CHECK_CONFIGURATIONS, seed: int = 0,
    ) -> tuple[np.ndarray, float | None, bool]:
        """The check grid: ``(Q, step_deg, sampled)``.

        With ``step_deg`` None, the finest of ``CHECK_STEPS_DEG`` within ``max_configurations``;
        uniform seeded samples when even 90 deg is too many.
        """
        if step_deg is not None:
            return self.grid(step_deg), step_deg, False
        ranges = self.ranges()
        prismatic = np.array([joint.kind == 'prismatic' for joint in self.robot.actuated_joints])
        for step in CHECK_STEPS_DEG:
            count = int(np.prod([len(axis) for axis in grid_axes(
                ranges, step_deg=step, prismatic=prismatic)]))
            if count <= max_configurations:
                return self.grid(step), step, False
        rng = np.random.default_rng(seed)
        samples = rng.uniform(ranges[:, 0], ranges[:, 1],
                              size=(max_configurations, ranges.shape[0]))
        return samples, None, True

    def check(self, springs: Sequence[Spring] | None = None, *,
              step_deg: float | None = None,
              max_configurations: int = MAX_CHECK_CONFIGURATIONS,
              progress: Callable[[int, int], None] | None = None) -> BalanceCheck:
        """The largest residual of ``springs`` (default: the problem's) over the check grid.

        ``max_configurations`` bounds the grid chosen when ``step_deg`` is None; ``progress`` is
        called with (done, total) configurations.
        """
        model = self.model(springs)
        positions, step, sampled = self.check_configurations(
            step_deg=step_deg, max_configurations=max_configurations)
        residual = np.zeros(len(model.joint_names))
        gravity = efficiency = 0.0
        done = 0
        for evaluation in model.iter_batches(positions):
            residual = np.maximum(residual, np.abs(evaluation.residual_torque).max(axis=0))
            gravity = max(gravity, float(np.abs(evaluation.gravity_torque).max()))
            efficiency += float(evaluation.system_efficiency.sum())
            done += evaluation.positions.shape[0]
            if progress is not None:
                progress(done, positions.shape[0])
        return BalanceCheck(residual, gravity, efficiency / max(positions.shape[0], 1),
                            positions.shape[0], step, sampled)

    def efficiency_index(self, springs: Sequence[Spring] | None = None, *,
                         step_deg: float) -> float:
        """Mean system efficiency over the workspace grid every ``step_deg`` (second paper)."""
        model = self.model(springs)
        positions = self.grid(step_deg)
        total = sum(float(evaluation.system_efficiency.sum())
                    for evaluation in model.iter_batches(positions))
        return total / positions.shape[0]

    def default_tolerance(self, check: BalanceCheck) -> float:
        """``DEFAULT_RELATIVE_TOLERANCE`` times the largest gravity torque (at least 1 N m)."""
        return DEFAULT_RELATIVE_TOLERANCE * max(1.0, check.max_abs_gravity)
