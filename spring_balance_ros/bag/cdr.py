"""Vectorised CDR codec for ``sensor_msgs/msg/JointState`` and ``std_msgs/msg/Float64``.

The rosbag analysis reads and writes millions of small messages; rosbags' generic per-message
(de)serialiser is the bottleneck there. This module does the same job with numpy on whole
batches and produces / accepts exactly the bytes rosbags' ``serialize_cdr`` /
``deserialize_cdr`` do for the ROS 2 Jazzy typestore.

Wire format (plain CDR, XCDR1, as rmw and rosbags use it): a 4-byte encapsulation header
(``00 01`` little endian or ``00 00`` big endian, then two option bytes), then the body, whose
alignment is counted from the end of the header. Strings are a uint32 length that includes the
NUL terminator, then the bytes and the NUL; sequences are a uint32 count (4-aligned), then, when
the count is non-zero, the elements aligned to their size (8 for float64). A JointState is::

    int32 sec, uint32 nanosec, string frame_id,
    string[] name, float64[] position, float64[] velocity, float64[] effort

Decoding relies on the fact that messages of one recording share everything but the numbers:
messages of equal length are stacked into a ``(M, L)`` byte matrix, the first one is parsed,
and every message whose structural bytes (lengths, strings, encapsulation; not padding) equal
the first one's has, by construction, the same layout, so its stamps and arrays are plain
column slices of the matrix. Everything else goes through a careful per-message parser, which
reports malformed messages instead of raising.

Only numpy and the standard library are used here (no rclpy, no ROS message packages).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import struct
from typing import Final

import numpy as np
import numpy.typing as npt

from spring_balance_ros.core.errors import SpringBalanceError

__all__ = [
    'CDR_LITTLE_ENDIAN',
    'MALFORMED_REASONS',
    'CdrError',
    'Float64Batch',
    'JointStateBatch',
    'JointStateGroup',
    'JointStateLayout',
    'JointStateMessage',
    'MalformedMessage',
    'decode_float64',
    'decode_joint_states',
    'decode_string',
    'encode_float64',
    'encode_joint_states',
    'encode_string',
    'joint_state_effort_prefix',
    'split_stamp_ns',
]

#: The stable ``reason`` codes of :class:`MalformedMessage` (for counting skipped messages).
MALFORMED_REASONS: Final = (
    'not bytes',
    'bad encapsulation',
    'truncated',
    'bad string',
    'bad utf-8',
    'trailing bytes',
)

_NS_PER_S: Final = 1_000_000_000
#: CDR encapsulation header of little-endian plain CDR (what rmw_fastrtps_cpp publishes).
CDR_LITTLE_ENDIAN: Final = b'\x00\x01\x00\x00'
#: rosbags accepts (and so do we) up to this many bytes after the last field.
_MAX_TRAILING: Final = 3
#: Template matching in a group of M equal-length messages compares at most this many times M
#: rows in all; past that the rest of the group is parsed one by one (linear), so that batches
#: whose messages mostly differ in structure cannot make the decoder quadratic.
_COMPARE_BUDGET_PER_MESSAGE: Final = 8
_INT32_MIN: Final = -(2**31)
_INT32_MAX: Final = 2**31 - 1
_UINT32_MAX: Final = 2**32 - 1


class CdrError(SpringBalanceError):
    """Bad arguments to the CDR codec (shapes, ranges, types); never raised for bad bytes."""


class _Malformed(Exception):  # noqa: N818 - internal control flow, never escapes the module
    """One message cannot be decoded; carries a reason code and a human-readable detail."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason
        self.detail = detail


# --------------------------------------------------------------------------------------------
# Data classes
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class JointStateLayout:
    """Everything of a JointState except its stamp and its numbers.

    Messages with one layout decode into one dense :class:`JointStateGroup`.

    Attributes
    ----------
    frame_id : str
        ``header.frame_id``.
    names : tuple of str
        ``name``.
    n_position, n_velocity, n_effort : int
        Lengths of ``position``, ``velocity`` and ``effort``.
    """

    frame_id: str
    names: tuple[str, ...]
    n_position: int
    n_velocity: int
    n_effort: int

    @property
    def problem(self) -> str | None:
        """Why the layout breaks the JointState contract, or None when it does not.

        The contract: every array is empty or as long as ``names``, and names are unique.
        Returns one of ``'duplicate names'``, ``'position length mismatch'``,
        ``'velocity length mismatch'``, ``'effort length mismatch'`` or None.
        """
        n_names = len(self.names)
        if len(set(self.names)) != n_names:
            return 'duplicate names'
        for field, count in (
            ('position', self.n_position),
            ('velocity', self.n_velocity),
            ('effort', self.n_effort),
        ):
            if count not in (0, n_names):
                return f'{field} length mismatch'
        return None


@dataclass(frozen=True, eq=False)
class JointStateGroup:
    """The messages of a batch that share one layout, as dense read-only arrays.

    Attributes
    ----------
    layout : JointStateLayout
        The shared layout.
    index : ndarray of int64, shape (M,)
        Positions of these messages in the decoded batch, ascending.
    position : ndarray of float64, shape (M, layout.n_position)
    velocity : ndarray of float64, shape (M, layout.n_velocity)
    effort : ndarray of float64, shape (M, layout.n_effort)
    """

    layout: JointStateLayout
    index: npt.NDArray[np.int64]
    position: npt.NDArray[np.float64]
    velocity: npt.NDArray[np.float64]
    effort: npt.NDArray[np.float64]

    def __len__(self) -> int:
        """Return the number of messages in the group."""
        return int(self.index.shape[0])


@dataclass(frozen=True)
class MalformedMessage:
    """A message that could not be decoded.

    Attributes
    ----------
    index : int
        Its position in the decoded batch.
    reason : str
        One of :data:`MALFORMED_REASONS` (stable, for counting).
    detail : str
        A human-readable explanation with offsets and values.
    """

    index: int
    reason: str
    detail: str


@dataclass(frozen=True, eq=False)
class JointStateMessage:
    """One decoded JointState (see :meth:`JointStateBatch.message`)."""

    stamp_sec: int
    stamp_nanosec: int
    frame_id: str
    names: tuple[str, ...]
    position: npt.NDArray[np.float64]
    velocity: npt.NDArray[np.float64]
    effort: npt.NDArray[np.float64]

    @property
    def stamp_ns(self) -> int:
        """Return the stamp as ``sec * 1e9 + nanosec``."""
        return self.stamp_sec * _NS_PER_S + self.stamp_nanosec


@dataclass(frozen=True, eq=False)
class JointStateBatch:
    """A decoded batch of JointState messages, grouped by layout.

    Per message ``i``: ``layout[i]`` is its group in ``groups`` (-1 when malformed) and
    ``row[i]`` its row in that group's arrays. In the normal case there is a single group whose
    arrays are the dense ``(N, J)`` matrices of the whole batch. Malformed messages have stamp
    0 and are listed in ``malformed``.

    Attributes
    ----------
    stamp_sec : ndarray of int32, shape (N,)
        ``header.stamp.sec``.
    stamp_nanosec : ndarray of uint32, shape (N,)
        ``header.stamp.nanosec``.
    stamp_ns : ndarray of int64, shape (N,)
        ``sec * 1e9 + nanosec``.
    layout : ndarray of int32, shape (N,)
        Index into ``groups``, -1 for a malformed message.
    row : ndarray of int64, shape (N,)
        Row in the group's arrays, -1 for a malformed message.
    groups : tuple of JointStateGroup
        One per distinct layout, ordered by first appearance.
    malformed : tuple of MalformedMessage
        The messages that could not be decoded, by index.
    """

    stamp_sec: npt.NDArray[np.int32]
    stamp_nanosec: npt.NDArray[np.uint32]
    stamp_ns: npt.NDArray[np.int64]
    layout: npt.NDArray[np.int32]
    row: npt.NDArray[np.int64]
    groups: tuple[JointStateGroup, ...]
    malformed: tuple[MalformedMessage, ...]

    def __len__(self) -> int:
        """Return the number of messages (malformed included)."""
        return int(self.layout.shape[0])

    @property
    def valid(self) -> npt.NDArray[np.bool_]:
        """Return the boolean mask of the messages that decoded."""
        return self.layout >= 0

    @property
    def frame_id(self) -> npt.NDArray[np.object_]:
        """Return ``header.frame_id`` per message (object array; None where malformed)."""
        table = np.empty(len(self.groups) + 1, dtype=object)
        table[: len(self.groups)] = [group.layout.frame_id for group in self.groups]
        return table[self.layout]

    @property
    def names(self) -> npt.NDArray[np.object_]:
        """Return ``name`` per message as tuples (object array; None where malformed)."""
        table = np.empty(len(self.groups) + 1, dtype=object)
        for gid, group in enumerate(self.groups):
            table[gid] = group.layout.names
        return table[self.layout]

    def message(self, index: int) -> JointStateMessage | None:
        """Return message ``index`` as a :class:`JointStateMessage`, None if malformed.

        Parameters
        ----------
        index : int
            Position in the batch (negative counts from the end).
        """
        n = len(self)
        if not -n <= index < n:
            raise CdrError(f'message index {index} out of range for a batch of {n}')
        index %= n
        gid = int(self.layout[index])
        if gid < 0:
            return None
        group = self.groups[gid]
        row = int(self.row[index])
        return JointStateMessage(
            stamp_sec=int(self.stamp_sec[index]),
            stamp_nanosec=int(self.stamp_nanosec[index]),
            frame_id=group.layout.frame_id,
            names=group.layout.names,
            position=group.position[row],
            velocity=group.velocity[row],
            effort=group.effort[row],
        )


@dataclass(frozen=True, eq=False)
class Float64Batch:
    """A decoded batch of std_msgs/Float64.

    Attributes
    ----------
    data : ndarray of float64, shape (N,)
        The values; NaN where malformed.
    valid : ndarray of bool, shape (N,)
        Which messages decoded.
    malformed : tuple of MalformedMessage
        The messages that could not be decoded, by index.
    """

    data: npt.NDArray[np.float64]
    valid: npt.NDArray[np.bool_]
    malformed: tuple[MalformedMessage, ...]

    def __len__(self) -> int:
        """Return the number of messages (malformed included)."""
        return int(self.data.shape[0])


# --------------------------------------------------------------------------------------------
# Layout arithmetic shared by the encoder and the decoder
# --------------------------------------------------------------------------------------------


def _align(pos: int, alignment: int) -> int:
    """Align absolute offset ``pos`` to ``alignment`` counted from the end of the header."""
    return 4 + ((pos - 4 + alignment - 1) & -alignment)


@dataclass(frozen=True, eq=False)
class _Skeleton:
    """The byte structure of one layout.

    ``template`` holds the full message with zero stamp, zero numbers and zero padding;
    ``structure`` the offsets of the bytes fixed by the layout (encapsulation, lengths,
    strings), i.e. not the options bytes, the stamp, the numbers or the padding; ``offsets`` the
    start of the position / velocity / effort data.
    """

    template: npt.NDArray[np.uint8]
    structure: npt.NDArray[np.intp]
    offsets: tuple[int, int, int]
    size: int


def _skeleton(layout: JointStateLayout, *, little: bool = True) -> _Skeleton:
    """Build the byte skeleton of ``layout`` exactly as rosbags serialises it."""
    order = '<' if little else '>'
    out = bytearray(CDR_LITTLE_ENDIAN if little else b'\x00\x00\x00\x00')
    structure = [0, 1]
    out += bytes(8)  # stamp, at 4 (8-aligned)

    def put_length(value: int) -> None:
        pad = _align(len(out), 4) - len(out)
        out.extend(bytes(pad))
        structure.extend(range(len(out), len(out) + 4))
        out.extend(struct.pack(order + 'I', value))

    def put_string(text: str) -> None:
        encoded = text.encode()
        put_length(len(encoded) + 1)
        structure.extend(range(len(out), len(out) + len(encoded) + 1))
        out.extend(encoded)
        out.append(0)

    put_string(layout.frame_id)
    put_length(len(layout.names))
    for name in layout.names:
        put_string(name)
    offsets = []
    for count in (layout.n_position, layout.n_velocity, layout.n_effort):
        put_length(count)
        if count:
            out.extend(bytes(_align(len(out), 8) - len(out)))
        offsets.append(len(out))
        out.extend(bytes(8 * count))
    return _Skeleton(
        template=np.frombuffer(bytes(out), dtype=np.uint8),
        structure=np.asarray(structure, dtype=np.intp),
        offsets=(offsets[0], offsets[1], offsets[2]),
        size=len(out),
    )


# --------------------------------------------------------------------------------------------
# Per-message parser (the slow, careful path and the source of templates)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Parsed:
    layout: JointStateLayout
    little: bool
    stamp_sec: int
    stamp_nanosec: int
    offsets: tuple[int, int, int]


def _parse(data: bytes) -> _Parsed:
    """Parse one JointState; raise :class:`_Malformed` with the first problem found."""
    size = len(data)
    if size < 4:
        raise _Malformed('truncated', f'{size} bytes, shorter than the CDR header')
    if data[0] != 0 or data[1] not in (0, 1):
        raise _Malformed('bad encapsulation', f'encapsulation {data[:2].hex()} is not plain CDR')
    little = data[1] == 1
    u32 = struct.Struct('<I' if little else '>I')
    if size < 12:
        raise _Malformed('truncated', f'{size} bytes, too short for the stamp')
    sec, nanosec = struct.unpack_from('<iI' if little else '>iI', data, 4)
    pos = 12

    def length_at(where: str) -> int:
        nonlocal pos
        pos = _align(pos, 4)
        if pos + 4 > size:
            raise _Malformed('truncated', f'message ends before the {where} length at {pos}')
        (value,) = u32.unpack_from(data, pos)
        pos += 4
        return value

    def string_at(where: str) -> str:
        nonlocal pos
        length = length_at(where)
        if length < 1:
            raise _Malformed('bad string', f'{where} has length 0 (no NUL) at {pos - 4}')
        end = pos + length
        if end > size:
            raise _Malformed(
                'truncated', f'{where} of length {length} at {pos - 4} runs past the end'
            )
        if data[end - 1] != 0:
            raise _Malformed('bad string', f'{where} at {pos - 4} lacks its NUL terminator')
        try:
            text = data[pos:end - 1].decode()
        except UnicodeDecodeError as exc:
            raise _Malformed('bad utf-8', f'{where} at {pos - 4}: {exc.reason}') from None
        pos = end
        return text

    frame_id = string_at('frame_id')
    n_names = length_at('name')
    if pos + 5 * n_names > size:
        raise _Malformed('truncated', f'{n_names} names cannot fit in {size} bytes')
    names = tuple(string_at(f'name[{k}]') for k in range(n_names))
    counts = []
    offsets = []
    for field in ('position', 'velocity', 'effort'):
        count = length_at(field)
        if count:
            pos = _align(pos, 8)
        if pos + 8 * count > size:
            raise _Malformed(
                'truncated', f'{field} of {count} values at {pos} runs past the end'
            )
        counts.append(count)
        offsets.append(pos)
        pos += 8 * count
    if size - pos > _MAX_TRAILING:
        raise _Malformed('trailing bytes', f'{size - pos} bytes after the last field')
    return _Parsed(
        layout=JointStateLayout(frame_id, names, counts[0], counts[1], counts[2]),
        little=little,
        stamp_sec=sec,
        stamp_nanosec=nanosec,
        offsets=(offsets[0], offsets[1], offsets[2]),
    )


def _structure(parsed: _Parsed) -> npt.NDArray[np.intp]:
    """Offsets of the structural bytes of a parsed message (see :class:`_Skeleton`)."""
    skeleton = _skeleton(parsed.layout, little=parsed.little)
    # The parser and the skeleton must agree on where the numbers are; they are two
    # independent walks over the same rules.
    assert skeleton.offsets == parsed.offsets, (skeleton.offsets, parsed.offsets)
    return skeleton.structure


# --------------------------------------------------------------------------------------------
# Decoding
# --------------------------------------------------------------------------------------------


#: Runs of structural words closer than this are compared as one slice (the mask hides the
#: bytes in between); fewer, wider numpy operations are faster than many narrow ones.
_MERGE_GAP_WORDS: Final = 2


def _same_structure(
    rows: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.uint8],
    structure: npt.NDArray[np.intp],
) -> npt.NDArray[np.bool_]:
    """Which rows (C-contiguous, one message each) equal ``reference`` on the ``structure`` bytes.

    The comparison runs on 32-bit words (bytes when the row length is not a multiple of 4),
    masked, over a few contiguous column slices rather than a fancy-indexed gather.
    """
    size = rows.shape[1]
    dtype = np.uint32 if size % 4 == 0 else np.uint8
    mask = np.zeros(size, dtype=np.uint8)
    mask[structure] = 0xFF
    mask_words = mask.view(dtype)
    expected = (np.ascontiguousarray(reference) & mask).view(dtype)
    words = rows.view(dtype)
    used = np.flatnonzero(mask_words)
    if used.size == 0:  # pragma: no cover - the encapsulation bytes are always structural
        return np.ones(rows.shape[0], dtype=bool)
    breaks = np.flatnonzero(np.diff(used) > _MERGE_GAP_WORDS + 1)
    starts = used[np.concatenate(([0], breaks + 1))].tolist()
    stops = (used[np.concatenate((breaks, [used.size - 1]))] + 1).tolist()
    differs = np.zeros(rows.shape[0], dtype=bool)
    for start, stop in zip(starts, stops, strict=True):
        block = words[:, start:stop] & mask_words[start:stop]
        differs |= (block != expected[start:stop]).any(axis=1)
    return ~differs


def _lengths(raw: Sequence[bytes | memoryview]) -> npt.NDArray[np.int64]:
    """Return ``len`` of every item, raising :class:`CdrError` for items that are not bytes."""
    try:
        return np.fromiter(map(len, raw), dtype=np.int64, count=len(raw))
    except TypeError:
        for k, item in enumerate(raw):
            try:
                memoryview(item)  # type: ignore[arg-type]
            except TypeError:
                raise CdrError(
                    f'raw[{k}] is a {type(item).__name__}, not bytes-like'
                ) from None
        raise


def _join(raw: Sequence[bytes | memoryview], index: npt.NDArray[np.int64] | None) -> bytes:
    """Concatenate ``raw`` (or the items at ``index``) into one buffer."""
    positions = range(len(raw)) if index is None else index.tolist()
    items = raw if index is None else [raw[k] for k in positions]
    try:
        return b''.join(items)
    except (TypeError, BufferError):  # not bytes-like, or e.g. a non-contiguous memoryview
        pass
    views = []
    for k, item in zip(positions, items, strict=True):
        try:
            views.append(bytes(memoryview(item)))  # type: ignore[arg-type]
        except TypeError:
            raise CdrError(f'raw[{k}] is a {type(item).__name__}, not bytes-like') from None
    return b''.join(views)


def _float_columns(
    rows: npt.NDArray[np.uint8], offset: int, count: int, order: str
) -> npt.NDArray[np.float64]:
    """Read ``count`` float64 per row starting at byte column ``offset``, as a new array."""
    if count == 0:
        return np.empty((rows.shape[0], 0), dtype=np.float64)
    view = rows[:, offset:offset + 8 * count].view(order + 'f8')
    return np.array(view, dtype=np.float64, order='C')


@dataclass(frozen=True, eq=False)
class _Piece:
    index: npt.NDArray[np.int64]
    position: npt.NDArray[np.float64]
    velocity: npt.NDArray[np.float64]
    effort: npt.NDArray[np.float64]


def _readonly(array: npt.NDArray[np.generic]) -> npt.NDArray[np.generic]:
    array.setflags(write=False)
    return array


def decode_joint_states(raw: Sequence[bytes | memoryview]) -> JointStateBatch:
    """Decode serialised ``sensor_msgs/msg/JointState`` messages in one vectorised pass.

    Parameters
    ----------
    raw : sequence of bytes-like
        CDR data, one item per message, as rosbags' reader yields it.

    Returns
    -------
    JointStateBatch
        Stamps per message, the messages grouped by layout into dense arrays, and the
        malformed ones with a reason. Never raises because of the bytes themselves.

    Raises
    ------
    CdrError
        When an item of ``raw`` is not bytes-like.
    """
    n = len(raw)
    lengths = _lengths(raw)
    stamp_sec = np.zeros(n, dtype=np.int32)
    stamp_nanosec = np.zeros(n, dtype=np.uint32)
    pieces: dict[JointStateLayout, list[_Piece]] = {}
    malformed: list[MalformedMessage] = []

    def add_single(k: int) -> None:
        data = raw[k]
        if not isinstance(data, bytes):
            data = bytes(data)
        try:
            parsed = _parse(data)
        except _Malformed as exc:
            malformed.append(MalformedMessage(k, exc.reason, exc.detail))
            return
        stamp_sec[k] = parsed.stamp_sec
        stamp_nanosec[k] = parsed.stamp_nanosec
        layout = parsed.layout
        dtype = np.dtype('<f8' if parsed.little else '>f8')
        arrays = [
            np.frombuffer(data, dtype=dtype, count=count, offset=offset)
            .astype(np.float64)
            .reshape(1, count)
            for count, offset in zip(
                (layout.n_position, layout.n_velocity, layout.n_effort),
                parsed.offsets,
                strict=True,
            )
        ]
        pieces.setdefault(layout, []).append(
            _Piece(np.array([k], dtype=np.int64), arrays[0], arrays[1], arrays[2])
        )

    order = np.argsort(lengths, kind='stable')
    sorted_lengths = lengths[order]
    cuts = (np.flatnonzero(sorted_lengths[1:] != sorted_lengths[:-1]) + 1).tolist()
    for start, stop in zip([0, *cuts], [*cuts, n], strict=True):
        if start == stop:
            continue
        index = order[start:stop]
        size = int(sorted_lengths[start])
        m = stop - start
        buffer = _join(raw, None if m == n else index)
        matrix = np.frombuffer(buffer, dtype=np.uint8).reshape(m, size)
        remaining = np.arange(m)
        budget = _COMPARE_BUDGET_PER_MESSAGE * m
        while remaining.size:
            first = int(remaining[0])
            budget -= remaining.size
            if budget < 0:
                for k in index[remaining].tolist():
                    add_single(k)
                break
            try:
                parsed = _parse(buffer[first * size:(first + 1) * size])
            except _Malformed as exc:
                malformed.append(MalformedMessage(int(index[first]), exc.reason, exc.detail))
                remaining = remaining[1:]
                continue
            structure = _structure(parsed)
            candidates = matrix if remaining.size == m else matrix[remaining]
            match = _same_structure(candidates, matrix[first], structure)
            hit = remaining[match]
            remaining = remaining[~match]
            rows = matrix if hit.size == m else matrix[hit]
            byte_order = '<' if parsed.little else '>'
            targets = index[hit]
            stamp_sec[targets] = rows[:, 4:8].view(byte_order + 'i4')[:, 0]
            stamp_nanosec[targets] = rows[:, 8:12].view(byte_order + 'u4')[:, 0]
            layout = parsed.layout
            arrays = [
                _float_columns(rows, offset, count, byte_order)
                for count, offset in zip(
                    (layout.n_position, layout.n_velocity, layout.n_effort),
                    parsed.offsets,
                    strict=True,
                )
            ]
            pieces.setdefault(layout, []).append(
                _Piece(targets.astype(np.int64), arrays[0], arrays[1], arrays[2])
            )

    layout_of = np.full(n, -1, dtype=np.int32)
    row_of = np.full(n, -1, dtype=np.int64)
    groups: list[JointStateGroup] = []
    ordered = sorted(pieces.items(), key=lambda item: min(int(p.index[0]) for p in item[1]))
    for gid, (layout, parts) in enumerate(ordered):
        if len(parts) == 1:
            part = parts[0]
            index, position, velocity, effort = (
                part.index, part.position, part.velocity, part.effort
            )
        else:
            index = np.concatenate([p.index for p in parts])
            permutation = np.argsort(index, kind='stable')
            index = index[permutation]
            position = np.concatenate([p.position for p in parts])[permutation]
            velocity = np.concatenate([p.velocity for p in parts])[permutation]
            effort = np.concatenate([p.effort for p in parts])[permutation]
        layout_of[index] = gid
        row_of[index] = np.arange(index.shape[0])
        groups.append(
            JointStateGroup(
                layout=layout,
                index=_readonly(index),
                position=_readonly(position),
                velocity=_readonly(velocity),
                effort=_readonly(effort),
            )
        )
    malformed.sort(key=lambda item: item.index)
    stamp_ns = stamp_sec.astype(np.int64) * _NS_PER_S + stamp_nanosec.astype(np.int64)
    return JointStateBatch(
        stamp_sec=_readonly(stamp_sec),
        stamp_nanosec=_readonly(stamp_nanosec),
        stamp_ns=_readonly(stamp_ns),
        layout=_readonly(layout_of),
        row=_readonly(row_of),
        groups=tuple(groups),
        malformed=tuple(malformed),
    )


def decode_float64(raw: Sequence[bytes | memoryview]) -> Float64Batch:
    """Decode serialised ``std_msgs/msg/Float64`` messages in one vectorised pass.

    Parameters
    ----------
    raw : sequence of bytes-like
        CDR data, one item per message.

    Returns
    -------
    Float64Batch
        The values (NaN where malformed) and the malformed messages with a reason.

    Raises
    ------
    CdrError
        When an item of ``raw`` is not bytes-like.
    """
    n = len(raw)
    lengths = _lengths(raw)
    data = np.full(n, np.nan, dtype=np.float64)
    valid = np.zeros(n, dtype=bool)
    malformed: list[MalformedMessage] = []
    for size in np.unique(lengths).tolist():
        index = np.flatnonzero(lengths == size)
        if size < 12 or size > 12 + _MAX_TRAILING:
            reason = 'truncated' if size < 12 else 'trailing bytes'
            detail = f'{size} bytes; a Float64 message has 12'
            malformed.extend(MalformedMessage(k, reason, detail) for k in index.tolist())
            continue
        buffer = _join(raw, None if index.size == n else index)
        matrix = np.frombuffer(buffer, dtype=np.uint8).reshape(index.size, size)
        little = (matrix[:, 0] == 0) & (matrix[:, 1] == 1)
        big = (matrix[:, 0] == 0) & (matrix[:, 1] == 0)
        for mask, byte_order in ((little, '<'), (big, '>')):
            if mask.any():
                data[index[mask]] = matrix[mask, 4:12].view(byte_order + 'f8')[:, 0]
                valid[index[mask]] = True
        for k in index[~(little | big)].tolist():
            malformed.append(
                MalformedMessage(k, 'bad encapsulation', 'encapsulation is not plain CDR')
            )
    malformed.sort(key=lambda item: item.index)
    return Float64Batch(
        data=_readonly(data), valid=_readonly(valid), malformed=tuple(malformed)
    )


# --------------------------------------------------------------------------------------------
# Encoding
# --------------------------------------------------------------------------------------------


def split_stamp_ns(
    stamp_ns: npt.ArrayLike,
) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.uint32]]:
    """Split nanosecond stamps into ``(sec, nanosec)`` with ``0 <= nanosec < 1e9``.

    Raises
    ------
    CdrError
        When a stamp does not fit ``builtin_interfaces/Time`` (int32 seconds).
    """
    ns = np.asarray(stamp_ns)
    if ns.dtype.kind not in 'iu':
        raise CdrError(f'stamp_ns must be integers, got {ns.dtype}')
    sec, nanosec = np.divmod(ns.astype(np.int64), _NS_PER_S)
    if sec.size and (sec.min() < _INT32_MIN or sec.max() > _INT32_MAX):
        raise CdrError('stamp_ns out of the int32 seconds range of builtin_interfaces/Time')
    return sec.astype(np.int32), nanosec.astype(np.uint32)


def _stamp_field(
    name: str, value: npt.ArrayLike, n: int, low: int, high: int
) -> npt.NDArray[np.int64]:
    array = np.asarray(value)
    if array.size and array.dtype.kind not in 'iu':
        raise CdrError(f'{name} must be integers, got {array.dtype}')
    try:
        array = np.broadcast_to(array, (n,)).astype(np.int64)
    except ValueError:
        raise CdrError(f'{name} has shape {np.shape(value)}, expected ({n},)') from None
    if n and (array.min() < low or array.max() > high):
        raise CdrError(f'{name} out of range [{low}, {high}]')
    return array


def _value_matrix(
    name: str, value: npt.ArrayLike | None, n: int | None, n_names: int
) -> npt.NDArray[np.float64]:
    if value is None:
        assert n is not None
        return np.empty((n, 0), dtype=np.float64)
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CdrError(f'{name} is not numeric: {exc}') from None
    if array.ndim != 2:
        raise CdrError(f'{name} must be 2-D (messages x joints), got shape {array.shape}')
    if n is not None and array.shape[0] != n:
        raise CdrError(f'{name} has {array.shape[0]} rows for {n} messages')
    if array.shape[1] not in (0, n_names):
        raise CdrError(
            f'{name} has {array.shape[1]} columns for {n_names} names (must be 0 or equal)'
        )
    return array


def _check_text(name: str, value: object) -> str:
    if not isinstance(value, str):
        raise CdrError(f'{name} must be a str, got {type(value).__name__}')
    try:
        value.encode()
    except UnicodeEncodeError as exc:
        raise CdrError(f'{name} is not encodable as UTF-8: {exc.reason}') from None
    return value


def _split_rows(matrix: npt.NDArray[np.uint8]) -> list[bytes]:
    size = matrix.shape[1]
    buffer = matrix.tobytes()
    return [buffer[start:start + size] for start in range(0, len(buffer), size)]


def _encode_run(
    layout: JointStateLayout,
    sec: npt.NDArray[np.int64],
    nanosec: npt.NDArray[np.int64],
    values: tuple[npt.NDArray[np.float64], ...],
) -> list[bytes]:
    n = sec.shape[0]
    skeleton = _skeleton(layout)
    if n == 0:
        return []
    out = np.empty((n, skeleton.size), dtype=np.uint8)
    out[:] = skeleton.template
    out[:, 4:8] = sec.astype('<i4').view(np.uint8).reshape(n, 4)
    out[:, 8:12] = nanosec.astype('<u4').view(np.uint8).reshape(n, 4)
    for offset, array in zip(skeleton.offsets, values, strict=True):
        width = 8 * array.shape[1]
        if width:
            block = np.ascontiguousarray(array, dtype='<f8')
            out[:, offset:offset + width] = block.view(np.uint8).reshape(n, width)
    return _split_rows(out)


def encode_joint_states(
    stamp_sec: npt.ArrayLike,
    stamp_nanosec: npt.ArrayLike,
    frame_id: str | Sequence[str],
    names: Sequence[str],
    effort: npt.ArrayLike,
    *,
    position: npt.ArrayLike | None = None,
    velocity: npt.ArrayLike | None = None,
) -> list[bytes]:
    """Serialise ``sensor_msgs/msg/JointState`` messages, byte for byte as rosbags does.

    Parameters
    ----------
    stamp_sec, stamp_nanosec : array_like of int, shape (N,) or scalar
        ``header.stamp`` (int32 seconds, uint32 nanoseconds); see :func:`split_stamp_ns`.
    frame_id : str or sequence of N str
        ``header.frame_id``, one for all messages or one per message.
    names : sequence of str
        ``name``, shared by all messages.
    effort : array_like of float, shape (N, J) or (N, 0)
        ``effort``; N, the number of messages, is taken from it.
    position, velocity : array_like of float, shape (N, J) or (N, 0), optional
        ``position`` and ``velocity``; empty when omitted.

    Returns
    -------
    list of bytes
        One little-endian CDR message per row, equal to rosbags' ``serialize_cdr`` output.

    Raises
    ------
    CdrError
        On shapes that do not match, stamps out of range, or non-string names / frame ids.
    """
    if isinstance(names, str) or not isinstance(names, Sequence):
        raise CdrError(f'names must be a sequence of str, got {type(names).__name__}')
    names = tuple(_check_text(f'names[{k}]', name) for k, name in enumerate(names))
    j = len(names)
    effort_m = _value_matrix('effort', effort, None, j)
    n = effort_m.shape[0]
    position_m = _value_matrix('position', position, n, j)
    velocity_m = _value_matrix('velocity', velocity, n, j)
    sec = _stamp_field('stamp_sec', stamp_sec, n, _INT32_MIN, _INT32_MAX)
    nanosec = _stamp_field('stamp_nanosec', stamp_nanosec, n, 0, _UINT32_MAX)
    counts = (position_m.shape[1], velocity_m.shape[1], effort_m.shape[1])

    if isinstance(frame_id, str):
        layout = JointStateLayout(_check_text('frame_id', frame_id), names, *counts)
        return _encode_run(layout, sec, nanosec, (position_m, velocity_m, effort_m))

    if not isinstance(frame_id, Sequence) or len(frame_id) != n:
        raise CdrError(f'frame_id must be a str or a sequence of {n} str')
    runs: dict[str, list[int]] = {}
    for k, text in enumerate(frame_id):
        runs.setdefault(_check_text(f'frame_id[{k}]', text), []).append(k)
    out: list[bytes] = [b''] * n
    for text, members in runs.items():
        rows = np.asarray(members, dtype=np.int64)
        layout = JointStateLayout(text, names, *counts)
        encoded = _encode_run(
            layout,
            sec[rows],
            nanosec[rows],
            (position_m[rows], velocity_m[rows], effort_m[rows]),
        )
        for k, data in zip(members, encoded, strict=True):
            out[k] = data
    return out


def encode_string(text: str) -> bytes:
    """Serialise a ``std_msgs/msg/String`` (little-endian CDR), byte for byte as rosbags does."""
    encoded = text.encode('utf-8') + b'\x00'
    return CDR_LITTLE_ENDIAN + struct.pack('<I', len(encoded)) + encoded


def decode_string(raw: bytes) -> str | None:
    """Decode a CDR ``std_msgs/msg/String`` of either byte order (None when malformed)."""
    if len(raw) < 9 or raw[0] != 0 or raw[1] not in (0, 1):
        return None
    (length,) = struct.unpack_from('<I' if raw[1] == 1 else '>I', raw, 4)
    if length < 1 or 8 + length > len(raw):
        return None
    try:
        return raw[8:8 + length - 1].decode()
    except UnicodeDecodeError:
        return None


def joint_state_effort_prefix(frame_id: str, names: Sequence[str]) -> bytes:
    """The bytes of a JointState before its ``effort`` values, with a zero stamp.

    The message has empty ``position`` and ``velocity`` and one effort per name; append the
    efforts as little-endian float64 (and put the stamp at bytes 4 to 12) for the whole message,
    as rosbags serialises it.
    """
    names = tuple(names)
    skeleton = _skeleton(JointStateLayout(frame_id, names, 0, 0, len(names)))
    return skeleton.template[:skeleton.offsets[2]].tobytes()


def encode_float64(values: npt.ArrayLike) -> list[bytes]:
    """Serialise ``std_msgs/msg/Float64`` messages, byte for byte as rosbags does.

    Parameters
    ----------
    values : array_like of float, shape (N,)
        ``data`` per message.

    Returns
    -------
    list of bytes
        One 12-byte little-endian CDR message per value.

    Raises
    ------
    CdrError
        When ``values`` is not a 1-D numeric array.
    """
    try:
        array = np.asarray(values, dtype='<f8')
    except (TypeError, ValueError) as exc:
        raise CdrError(f'values is not numeric: {exc}') from None
    if array.ndim != 1:
        raise CdrError(f'values must be 1-D, got shape {array.shape}')
    n = array.shape[0]
    out = np.empty((n, 12), dtype=np.uint8)
    out[:, :4] = np.frombuffer(CDR_LITTLE_ENDIAN, dtype=np.uint8)
    out[:, 4:] = np.ascontiguousarray(array).view(np.uint8).reshape(n, 8)
    return _split_rows(out)
