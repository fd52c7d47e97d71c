"""Workspace grids and the indices computed over them.

The efficiency index (second paper section 5) is the mean of the system efficiency over a grid of
the workspace, by default every 5 degrees with both ends included; the largest residual over the
same grid says how well the springs balance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from spring_balance_ros.core.balance import BalanceModel
from spring_balance_ros.core.errors import ConfigError

DEFAULT_STEP_DEG = 5.0
DEFAULT_PRISMATIC_STEPS = 21


@dataclass(frozen=True)
class WorkspaceSummary:
    """Indices over a workspace grid.

    Attributes
    ----------
    configurations
        Number of grid points.
    efficiency_index
        Mean system efficiency.
    max_abs_residual
        Largest abs(residual torque) per joint.
    max_abs_residual_at
        Grid configuration (joint units) where the largest residual over all joints occurs.
    """

    configurations: int
    efficiency_index: float
    max_abs_residual: np.ndarray
    max_abs_residual_at: np.ndarray
    max_counter_torque: np.ndarray


def workspace_ranges(
    model: BalanceModel, workspace_deg: Mapping[str, tuple[float, float]]
) -> np.ndarray:
    """``(n, 2)`` ranges of the actuated joints: radians (revolute) or metres (prismatic).

    Configured ranges are in degrees for revolute and continuous joints and metres for prismatic
    ones; otherwise the URDF limits; a continuous joint without a range spans [-180, 180] deg.
    """
    ranges = np.empty((len(model.joint_names), 2))
    for index, joint in enumerate(model.robot.actuated_joints):
        if joint.name in workspace_deg:
            low, high = workspace_deg[joint.name]
            ranges[index] = (low, high) if joint.kind == 'prismatic' else np.radians((low, high))
        elif np.isfinite(joint.lower) and np.isfinite(joint.upper):
            ranges[index] = (joint.lower, joint.upper)
        elif joint.kind == 'continuous':
            ranges[index] = (-np.pi, np.pi)
        else:
            raise ConfigError(
                f'joint {joint.name!r} has no limits in the URDF; give workspace.{joint.name}')
    return ranges


def grid_axes(ranges: np.ndarray, *, step_deg: float = DEFAULT_STEP_DEG,
              prismatic: np.ndarray | None = None) -> list[np.ndarray]:
    """Grid values of each joint: ``step_deg`` apart with both ends included."""
    axes = []
    step = np.radians(step_deg)
    for index, (low, high) in enumerate(ranges):
        if prismatic is not None and prismatic[index]:
            axes.append(np.linspace(low, high, DEFAULT_PRISMATIC_STEPS))
            continue
        count = int(np.floor((high - low) / step + 1e-9)) + 1
        values = low + step * np.arange(count)
        if high - values[-1] > 1e-9:
            values = np.append(values, high)
        axes.append(values)
    return axes


def grid_configurations(axes: list[np.ndarray]) -> np.ndarray:
    """All combinations of the grid axes, ``(N, n)``, the last joint varying fastest."""
    mesh = np.meshgrid(*axes, indexing='ij')
    return np.stack([values.reshape(-1) for values in mesh], axis=1)


def summarise_workspace(
    model: BalanceModel,
    workspace_deg: Mapping[str, tuple[float, float]],
    *,
    step_deg: float = DEFAULT_STEP_DEG,
    progress: Callable[[int, int], None] | None = None,
) -> WorkspaceSummary:
    """Efficiency index, largest residual and counter-torque over the workspace grid."""
    ranges = workspace_ranges(model, workspace_deg)
    prismatic = np.array([joint.kind == 'prismatic' for joint in model.robot.actuated_joints])
    configurations = grid_configurations(grid_axes(ranges, step_deg=step_deg, prismatic=prismatic))
    total = configurations.shape[0]
    efficiency_sum = 0.0
    joints = len(model.joint_names)
    max_residual = np.zeros(joints)
    max_counter = np.zeros(joints)
    worst_value = -1.0
    worst_at = configurations[0]
    done = 0
    for evaluation in model.iter_batches(configurations):
        efficiency_sum += float(evaluation.system_efficiency.sum())
        residual = np.abs(evaluation.residual_torque)
        max_residual = np.maximum(max_residual, residual.max(axis=0))
        max_counter = np.maximum(max_counter, evaluation.counter_torque.max(axis=0))
        row = int(np.argmax(residual.max(axis=1)))
        if residual[row].max() > worst_value:
            worst_value = float(residual[row].max())
            worst_at = evaluation.positions[row]
        done += evaluation.positions.shape[0]
        if progress is not None:
            progress(done, total)
    return WorkspaceSummary(
        configurations=total,
        efficiency_index=efficiency_sum / total,
        max_abs_residual=max_residual,
        max_abs_residual_at=np.array(worst_at),
        max_counter_torque=max_counter,
    )
