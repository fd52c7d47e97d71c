"""Writing the analysis out: the node's topics into a new MCAP bag, and rows into a CSV file.

:class:`OutputBag` is a rosbag2 (MCAP, rosbags' writer, ROS 2 Jazzy message definitions) with
the node's topics under ``/spring_balance/``: for each evaluated input message, one message per
output topic with the input's log time and header. :class:`CsvWriter` streams one row per
evaluated message. :func:`write_raw_bag` writes already serialised messages of one topic (the
simulator and the tests use it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Final, TextIO

import numpy as np
import numpy.typing as npt
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.typesys import get_typestore, Stores

from spring_balance_ros.bag.topics import OUTPUT_NAMESPACE, OUTPUT_TOPICS, output_topic_name
from spring_balance_ros.core.balance import Evaluation
from spring_balance_ros.core.errors import SpringBalanceError

__all__ = [
    'CSV_FIELDS',
    'CsvWriter',
    'OutputBag',
    'OutputError',
    'write_raw_bag',
]

#: rosbag2 metadata version written (Jazzy's).
BAG_VERSION: Final = 9
#: Per-joint columns of the CSV, each as ``<field>.<joint>``, then ``system_efficiency``.
CSV_FIELDS: Final = ('position', 'gravity_torque', 'spring_torque', 'residual_torque',
                     'counter_torque', 'joint_efficiency')
_EVALUATION_FIELD: Final = {'position': 'positions'}
_STORAGES: Final = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


class OutputError(SpringBalanceError):
    """An output cannot be created (it exists already, or the folder is not writable)."""


def _open_writer(path: Path, storage: str) -> Writer:
    if path.exists():
        raise OutputError(f'{path}: exists already; not overwriting a bag')
    try:
        writer = Writer(path, version=BAG_VERSION, storage_plugin=_STORAGES[storage])
        writer.open()
    except (WriterError, OSError) as err:
        raise OutputError(f'{path}: cannot create the bag: {err}') from None
    return writer


class OutputBag:
    """A new MCAP rosbag2 holding the node's output topics.

    Parameters
    ----------
    path : str or Path
        The bag directory to create (it must not exist).
    namespace : str
        Where the topics go (default ``/spring_balance``).

    Raises
    ------
    OutputError
        When the bag cannot be created.
    """

    def __init__(self, path: str | Path, *, namespace: str = OUTPUT_NAMESPACE) -> None:
        self.path = Path(path)
        typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = _open_writer(self.path, 'mcap')
        self.fields = tuple(topic.field for topic in OUTPUT_TOPICS)
        self.topics = tuple(output_topic_name(field, namespace=namespace)
                            for field in self.fields)
        self._connections = tuple(
            self._writer.add_connection(name, topic.msgtype, typestore=typestore)
            for name, topic in zip(self.topics, OUTPUT_TOPICS, strict=True))
        self.count = 0

    def write(self, log_time: npt.ArrayLike, messages: Mapping[str, Sequence[bytes]]) -> None:
        """Write one message per output topic for each input message.

        Parameters
        ----------
        log_time : array_like of int, shape (N,)
            The input messages' log times (ns); every output message gets its input's.
        messages : mapping of field to sequence of N bytes
            What :func:`spring_balance_ros.bag.topics.evaluation_messages` returns.
        """
        times = np.asarray(log_time, dtype=np.int64).tolist()
        columns = [messages[field] for field in self.fields]
        write = self._writer.write
        pairs = tuple(zip(self._connections, columns, strict=True))
        for k, stamp in enumerate(times):  # time order, the topics of one input together
            for connection, column in pairs:
                write(connection, stamp, column[k])
        self.count += len(times)

    def close(self) -> None:
        """Finish the bag (index, footer and metadata.yaml)."""
        self._writer.close()

    def __enter__(self) -> OutputBag:
        """Return the bag."""
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Close the bag (also on errors: what was written stays readable)."""
        self.close()


def write_raw_bag(
    path: str | Path,
    topic: str,
    msgtype: str,
    log_time: npt.ArrayLike,
    data: Sequence[bytes],
    *,
    storage: str = 'mcap',
) -> Path:
    """Write serialised messages of one topic into a new rosbag2 directory.

    Parameters
    ----------
    path : str or Path
        The bag directory to create.
    topic, msgtype : str
        Topic name and ROS 2 type (defined by the Jazzy typestore).
    log_time : array_like of int, shape (N,)
        Log times in nanoseconds.
    data : sequence of N bytes
        The CDR messages (written as they are, malformed or not).
    storage : {'mcap', 'sqlite3'}
        The storage plugin.

    Returns
    -------
    Path
        ``path``.
    """
    if storage not in _STORAGES:
        raise OutputError(f'unknown storage {storage!r} (mcap or sqlite3)')
    path = Path(path)
    writer = _open_writer(path, storage)
    try:
        connection = writer.add_connection(topic, msgtype,
                                           typestore=get_typestore(Stores.ROS2_JAZZY))
        write = writer.write
        for stamp, raw in zip(np.asarray(log_time, dtype=np.int64).tolist(), data, strict=True):
            write(connection, stamp, raw)
    finally:
        writer.close()
    return path


class CsvWriter:
    """One CSV row per evaluated message.

    Columns: ``input`` (index of the input), ``log_time_ns``, ``stamp_sec``,
    ``stamp_nanosec``, then ``<field>.<joint>`` for each of :data:`CSV_FIELDS` and joint, then
    ``system_efficiency``.

    Parameters
    ----------
    stream : text stream
        Where to write (opened by the caller).
    joint_names : sequence of str
        The model joints.
    header : bool
        Write the header line first.
    """

    def __init__(self, stream: TextIO, joint_names: Sequence[str], *, header: bool = True
                 ) -> None:
        self.stream = stream
        self.joint_names = tuple(joint_names)
        if header:
            stream.write(','.join(self.header(self.joint_names)) + '\n')

    @staticmethod
    def header(joint_names: Sequence[str]) -> list[str]:
        """Return the column names."""
        return ['input', 'log_time_ns', 'stamp_sec', 'stamp_nanosec',
                *(f'{field}.{joint}' for field in CSV_FIELDS for joint in joint_names),
                'system_efficiency']

    def write(self, input_index: int, log_time: npt.ArrayLike, stamp_sec: npt.ArrayLike,
              stamp_nanosec: npt.ArrayLike, evaluation: Evaluation) -> None:
        """Append one row per evaluation row."""
        count = np.shape(evaluation.system_efficiency)[0]
        if count == 0:
            return
        integers = np.column_stack([
            np.full(count, input_index, dtype=np.int64),
            np.asarray(log_time, dtype=np.int64),
            np.asarray(stamp_sec, dtype=np.int64),
            np.asarray(stamp_nanosec, dtype=np.int64),
        ])
        floats = np.column_stack([getattr(evaluation, _EVALUATION_FIELD.get(field, field))
                                  for field in CSV_FIELDS]
                                 + [evaluation.system_efficiency])
        text_int = [','.join(map(str, row)) for row in integers.tolist()]
        text_float = [','.join(map(repr, row)) for row in floats.tolist()]
        self.stream.write(''.join(f'{a},{b}\n' for a, b in zip(text_int, text_float,
                                                                 strict=True)))
