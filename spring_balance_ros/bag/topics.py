"""The node's output topics, and evaluation rows turned into their serialised messages.

The live node publishes, for every JointState it evaluates, ``~/gravity_torque``,
``~/spring_torque``, ``~/residual_torque``, ``~/counter_torque`` and ``~/joint_efficiency`` as
``sensor_msgs/msg/JointState`` (``name`` = the model joints in model order, the values in
``effort``, ``position`` and ``velocity`` empty, the header -- stamp and frame_id -- copied from
the input) and ``~/system_efficiency`` as ``std_msgs/msg/Float64``; and, latched (transient
local), ``~/attachments``: a ``std_msgs/msg/String`` with the YAML of the springs in use. The bag
tool writes exactly those messages under :data:`OUTPUT_NAMESPACE` (the attachments once per bag,
:func:`attachments_message`).

:func:`evaluation_messages` is the single place where that conversion happens. The node can
call it too and publish the bytes as they are (rclpy's ``Publisher.publish`` accepts a
serialised message), which makes the live and offline outputs equal by construction.

Only numpy, the standard library and the core are used here (no rclpy).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from spring_balance_ros.bag.cdr import encode_float64, encode_joint_states, encode_string
from spring_balance_ros.core.attachments import Spring
from spring_balance_ros.core.balance import Evaluation
from spring_balance_ros.core.config import springs_to_yaml

__all__ = [
    'ATTACHMENTS',
    'FLOAT64',
    'JOINT_STATE',
    'JOINT_STATE_FIELDS',
    'OUTPUT_NAMESPACE',
    'OUTPUT_TOPICS',
    'STRING',
    'SYSTEM_EFFICIENCY',
    'OutputTopic',
    'attachments_message',
    'evaluation_messages',
    'output_topic_name',
]

JOINT_STATE: Final = 'sensor_msgs/msg/JointState'
FLOAT64: Final = 'std_msgs/msg/Float64'
STRING: Final = 'std_msgs/msg/String'
#: Where the bag tool writes the node's topics (the node's default name is ``spring_balance``).
OUTPUT_NAMESPACE: Final = '/spring_balance'
#: Evaluation fields published as JointState, each on the topic of the same name.
JOINT_STATE_FIELDS: Final = (
    'gravity_torque',
    'spring_torque',
    'residual_torque',
    'counter_torque',
    'joint_efficiency',
)
#: The Evaluation field published as Float64.
SYSTEM_EFFICIENCY: Final = 'system_efficiency'
#: The node's latched String topic with the YAML of the springs in use.
ATTACHMENTS: Final = 'attachments'


@dataclass(frozen=True)
class OutputTopic:
    """One output topic.

    Attributes
    ----------
    field : str
        The Evaluation field it carries, which is also its name relative to the node.
    msgtype : str
        Its ROS 2 message type.
    """

    field: str
    msgtype: str


#: Every output topic, in the order messages are written for one input message.
OUTPUT_TOPICS: Final = (
    *(OutputTopic(field, JOINT_STATE) for field in JOINT_STATE_FIELDS),
    OutputTopic(SYSTEM_EFFICIENCY, FLOAT64),
)


def output_topic_name(field: str, *, namespace: str = OUTPUT_NAMESPACE) -> str:
    """Return the absolute topic name of output ``field`` (e.g. ``/spring_balance/...``)."""
    return f'{namespace.rstrip("/")}/{field}'


def evaluation_messages(
    evaluation: Evaluation,
    stamp_sec: npt.ArrayLike,
    stamp_nanosec: npt.ArrayLike,
    frame_id: str | Sequence[str],
    *,
    rows: npt.ArrayLike | None = None,
) -> dict[str, list[bytes]]:
    """Serialise evaluation rows into the node's output messages (little-endian CDR).

    Parameters
    ----------
    evaluation : Evaluation
        One configuration (1-D arrays, as ``BalanceModel.evaluate`` returns) or a batch.
    stamp_sec, stamp_nanosec : array_like of int, shape (N,) or scalar
        ``header.stamp`` of the input message of each row.
    frame_id : str or sequence of N str
        ``header.frame_id`` of the input message(s).
    rows : array_like of int, optional
        Use only these rows of a batch evaluation (default: all of them).

    Returns
    -------
    dict of str to list of bytes
        For each field of :data:`OUTPUT_TOPICS`, in that order, one message per row, byte for
        byte what rosbags' (and rmw's) CDR serialiser produces for the message the node builds.
    """
    single = np.ndim(evaluation.system_efficiency) == 0
    names = tuple(evaluation.joint_names)

    def matrix(field: str) -> npt.NDArray[np.float64]:
        values = np.asarray(getattr(evaluation, field), dtype=np.float64)
        values = values.reshape(1, -1) if single else values
        return values if rows is None else values[rows]

    out: dict[str, list[bytes]] = {}
    for field in JOINT_STATE_FIELDS:
        out[field] = encode_joint_states(stamp_sec, stamp_nanosec, frame_id, names, matrix(field))
    efficiency = np.asarray(evaluation.system_efficiency, dtype=np.float64).reshape(-1)
    out[SYSTEM_EFFICIENCY] = encode_float64(efficiency if rows is None else efficiency[rows])
    return out


def attachments_message(springs: Sequence[Spring]) -> bytes:
    """Serialise the node's ``~/attachments`` message for these springs (little-endian CDR).

    A ``std_msgs/msg/String`` whose ``data`` is :func:`~spring_balance_ros.core.config.
    springs_to_yaml` of the springs: what the node publishes for the same springs.
    """
    return encode_string(springs_to_yaml(springs))
