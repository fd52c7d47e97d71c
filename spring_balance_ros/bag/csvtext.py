"""CSV text of integer and float64 tables, vectorised: Python's ``str`` and ``repr``, fast.

:func:`format_rows` writes each row as its integers (``str``) then its floats (``repr``: the
shortest decimal that parses back to the very same double), comma-separated -- the same text,
byte for byte, as joining ``str`` and ``repr`` of every value, in half the time or less, because
the digits of a whole table are found with numpy instead of one ``repr`` call per value.

How a float's shortest digits are found. With ``a = abs(x) = m 2**e`` (``0.5 <= m < 1``) and
``10**q <= a < 10**(q + 1)``, ``y = a 10**(16 - q)`` is ``a`` in units of its 17th significant
digit, computed in x87 extended precision (64-bit significand: ``y`` is within 0.0055 units of
the exact value, 0.011 where the power of ten is itself rounded, beyond 10**27).
``N = rint(y)`` and ``f = y - N`` give, with integer arithmetic on ``N``, the distance of ``a``
to the nearest decimal of P significant digits for every P; that decimal reads back as ``a``
exactly when the distance is below half the gap between ``a`` and its neighbouring doubles,
``2**(e - 54)`` (17 digits always do). The shortest such P is found by bisection (the condition
is monotone in P), and among the decimals of that length the nearest is ``repr``'s choice.
Every value whose decision falls within a safe margin of the error bound -- near a tie or a gap
boundary, about 1 % of them -- or that is a power of two (unequal gaps below and above) without
an exact short decimal, not finite or subnormal, is formatted by ``repr`` itself. Without an
extended ``long double`` (some platforms have none) everything is.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

__all__ = ['format_rows']

#: Bytes per value: the longest ``repr`` (24, as in ``-2.2250738585072014e-308``) and the
#: separator.
_WIDTH: Final = 25
_ZERO, _DOT, _MINUS, _PLUS, _E = (ord(c) for c in '0.-+e')
_COMMA, _NEWLINE = ord(','), ord('\n')
#: Rows formatted at a time.
_BLOCK_ROWS: Final = 1024
#: x87 extended precision (or better) is what the error bounds assume.
_EXTENDED: Final = np.finfo(np.longdouble).nmant >= 63
#: 10**k in extended precision for the exponents that normal doubles need (exact for
#: 0 <= k <= 27), parsed from text so that each is correctly rounded.
_K_MIN: Final = -310
_POW10 = np.array([f'1e{k}' for k in range(_K_MIN, 345)]).astype(np.longdouble)
_POW10_INT: Final = 10 ** np.arange(19, dtype=np.int64)
_POW10_FLOAT: Final = np.array([f'1e{k}' for k in range(-300, 309)]).astype(np.float64)
#: Margins (units of the 17th digit) around a decision inside which ``repr`` decides: more
#: than the error of ``y`` (below 1e17, rounded to 64 bits: 0.0055) with an exact power of
#: ten, and with a rounded one (two roundings).
_MARGIN_EXACT: Final = 0.006
_MARGIN_ROUNDED: Final = 0.012
_SMALLEST_NORMAL: Final = float(np.finfo(np.float64).smallest_normal)
#: '0000' to '9999' as little-endian uint32 quadruples of ASCII digits.
_QUADS = np.array([int.from_bytes(f'{k:04d}'.encode('ascii'), 'little') for k in range(10000)],
                  dtype=np.uint32)


def format_rows(integers: npt.ArrayLike, floats: npt.ArrayLike) -> str:
    r"""Return CSV lines: per row ``str`` of its integers, then ``repr`` of its floats.

    Parameters
    ----------
    integers : array_like of int, shape (N, I)
        Integer columns (int64).
    floats : array_like of float, shape (N, F)
        Float columns (float64).

    Returns
    -------
    str
        N lines, each ending in a newline; the same text as
        ``','.join([*map(str, int_row), *map(repr, float_row)]) + '\\n'`` for every row.
    """
    ints = np.asarray(integers, dtype=np.int64)
    values = np.asarray(floats, dtype=np.float64)
    rows = ints.shape[0]
    if values.shape[0] != rows:
        raise ValueError(f'{rows} rows of integers and {values.shape[0]} of floats')
    if rows == 0:
        return ''
    if not _EXTENDED:
        return python_rows(ints, values)
    # a block at a time: its temporaries stay in the processor's caches
    return ''.join(_block(ints[start:start + _BLOCK_ROWS], values[start:start + _BLOCK_ROWS])
                   for start in range(0, rows, _BLOCK_ROWS))


def _block(ints: npt.NDArray[np.int64], values: npt.NDArray[np.float64]) -> str:
    rows = ints.shape[0]
    columns = ints.shape[1] + values.shape[1]
    cells = np.empty((rows, columns, _WIDTH), dtype=np.uint8)
    length = np.empty((rows, columns), dtype=np.int64)
    cells[:, :ints.shape[1]], length[:, :ints.shape[1]] = _integer_cells(ints)
    cells[:, ints.shape[1]:], length[:, ints.shape[1]:] = _float_cells(values)
    # the separator after each value: commas, a newline after the last of a row
    flat_cells = cells.reshape(-1, _WIDTH)
    flat_length = length.reshape(-1)
    flat_cells[np.arange(flat_length.shape[0]), flat_length] = _COMMA
    cells[np.arange(rows), -1, length[:, -1]] = _NEWLINE
    used = np.arange(_WIDTH, dtype=np.uint8) <= flat_length.astype(np.uint8)[:, None]
    return flat_cells[used].tobytes().decode('ascii')


def python_rows(integers: npt.ArrayLike, floats: npt.ArrayLike) -> str:
    """:func:`format_rows` with ``str`` and ``repr`` per value (the reference; slow)."""
    ints = np.asarray(integers, dtype=np.int64).tolist()
    values = np.asarray(floats, dtype=np.float64).tolist()
    return ''.join(','.join([*map(str, a), *map(repr, b)]) + '\n'
                   for a, b in zip(ints, values, strict=True))


def _digits(number: npt.NDArray[np.int64]) -> npt.NDArray[np.uint8]:
    """Return the 20 ASCII digits of each non-negative int64, zero-padded on the left."""
    groups = np.empty((5, number.shape[0]), dtype=np.uint32)
    rest = number
    for k in range(4, -1, -1):
        above = rest // 10000
        np.take(_QUADS, rest - above * 10000, out=groups[k])
        rest = above
    return np.ascontiguousarray(groups.T).view(np.uint8)


def _groups(key: npt.NDArray[np.int64]) -> tuple[npt.NDArray[np.intp], list[tuple[int, int, int]]]:
    """Sort ``key`` (0 to 255): the order, and each key with its [start, end) in that order."""
    small = key.astype(np.uint8)
    order = np.argsort(small, kind='stable')  # a radix sort
    ordered = small[order]
    if not key.shape[0]:
        return order, []
    cuts = np.flatnonzero(ordered[1:] != ordered[:-1]) + 1
    starts = [0, *cuts.tolist()]
    ends = [*cuts.tolist(), key.shape[0]]
    return order, [(int(ordered[start]), start, end) for start, end in zip(starts, ends)]


def _unsort(cells: npt.NDArray[np.uint8], order: npt.NDArray[np.intp]) -> npt.NDArray[np.uint8]:
    """The rows of ``cells`` (in ``order``) back in their own order."""
    inverse = np.empty_like(order)
    inverse[order] = np.arange(order.shape[0])
    return np.take(cells, inverse, axis=0)


def _integer_cells(ints: npt.NDArray[np.int64]
                   ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.int64]]:
    """``str`` of each integer: (rows, columns, width) bytes and the lengths."""
    flat = ints.reshape(-1)
    count = flat.shape[0]
    negative = (flat < 0).astype(np.int64)
    magnitude = np.abs(flat)  # the one int64 without a positive twin stays negative
    size = np.ones(count, dtype=np.int64)
    for k in range(1, 19):
        size += magnitude >= _POW10_INT[k]
    length = size + negative
    key = np.where(magnitude >= 0, negative * 32 + size, 63)
    order, groups = _groups(key)
    digits = _digits(np.maximum(magnitude[order], 0))
    cells = np.empty((count, _WIDTH), dtype=np.uint8)
    for value, start, end in groups:
        block = cells[start:end]
        sign, width = divmod(value, 32)
        if value == 63:
            block[:, :20] = np.frombuffer(str(-2**63).encode('ascii'), dtype=np.uint8)
            continue
        if sign:
            block[:, 0] = _MINUS
        block[:, sign:sign + width] = digits[start:end, 20 - width:]
    length[key == 63] = 20
    return _unsort(cells, order).reshape(*ints.shape, _WIDTH), length.reshape(ints.shape)


def _shortest(a: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.int64], ...]:
    """Shortest round-trip digits of positive normal doubles.

    Returns
    -------
    digits : ndarray of int64
        The P digits followed by 17 - P zeros (a 17-digit number; 10**16 for one digit 1).
    size : ndarray of int64
        P, 1 to 17.
    exponent : ndarray of int64
        q, the power of ten of the first digit.
    unsure : ndarray of bool
        Where the margins were not met: format these with ``repr``.
    """
    mantissa, binary = np.frexp(a)
    exponent = np.floor(np.log10(a)).astype(np.int64)
    wide = a.astype(np.longdouble)
    scaled = wide * _POW10[16 - exponent - _K_MIN]
    nearest = np.rint(scaled)
    number = nearest.astype(np.int64)
    for _ in range(2):  # log10 may be one off next to a power of ten
        step = (number >= 10**17).astype(np.int64) - (number < 10**16)
        fix = np.flatnonzero(step)
        if not fix.shape[0]:
            break
        exponent[fix] += step[fix]
        scaled[fix] = wide[fix] * _POW10[16 - exponent[fix] - _K_MIN]
        nearest[fix] = np.rint(scaled[fix])
        number[fix] = nearest[fix].astype(np.int64)
    unsure = (number >= 10**17) | (number < 10**16) | (exponent < -292)
    fraction = (scaled - nearest).astype(np.float64)  # in [-0.5, 0.5]
    power = 16 - exponent
    exact_power = (power >= 0) & (power <= 27)
    margin = np.where(exact_power, _MARGIN_EXACT, _MARGIN_ROUNDED)
    # half the gap to the neighbouring doubles, in units of the 17th digit
    gap = np.ldexp(_POW10_FLOAT[np.clip(power, -300, 308) + 300], binary - 54)
    two = mantissa == 0.5  # a power of two: the gap below is half the gap above
    gap[two] *= 0.5

    def test(index: npt.NDArray[np.intp] | slice, unit: npt.NDArray[np.int64] | int
             ) -> npt.NDArray[np.bool_]:
        """Whether rounding to fewer digits (``unit``: 10**dropped) reads back."""
        rest = number[index] % unit
        part = fraction[index]
        side = (2 * rest - unit).astype(np.float64) + 2.0 * part  # > 0: round up
        distance = np.where(side > 0.0, (unit - rest).astype(np.float64) - part,
                            np.abs(rest.astype(np.float64) + part))
        room = gap[index]
        edge = margin[index]
        close = (np.abs(side) < 2.0 * edge) | (np.abs(distance - room) < edge)
        if isinstance(index, slice):
            unsure[close] = True
        else:
            unsure[index[close]] = True
        return distance < room

    # the most digits dropped that still read back: 0 always do (17 digits)
    count = a.shape[0]
    dropped = np.zeros(count, dtype=np.int64)
    candidates = np.flatnonzero(test(slice(None), 10))
    dropped[candidates] = 1
    search = candidates[test(candidates, 100)]
    low = np.full(search.shape[0], 2, dtype=np.int64)  # reads back
    high = np.full(search.shape[0], 16, dtype=np.int64)
    while search.shape[0]:
        middle = (low + high + 1) // 2
        fine = test(search, _POW10_INT[middle])
        low = np.where(fine, middle, low)
        high = np.where(fine, high, middle - 1)
        done = low >= high
        dropped[search[done]] = low[done]
        search, low, high = search[~done], low[~done], high[~done]
    unit = _POW10_INT[dropped]
    rest = number % unit
    up = (2 * rest - unit).astype(np.float64) + 2.0 * fraction > 0.0
    digits = (number - rest) + unit * up
    size = 17 - dropped
    carry = digits >= 10**17  # 9.99.. rounded up to 10: one digit, next power of ten
    digits[carry] = 10**16
    exponent += carry
    unsure |= (dropped == 0) & (np.abs(np.abs(fraction) - 0.5) < margin)  # a tie at 17
    # powers of two: only exact short decimals (which are unique) are taken
    exact = (fraction == 0.0) & (rest == 0) & exact_power & (size <= 15)
    unsure |= two & ~exact
    return digits, size, exponent, unsure


def _float_cells(values: npt.NDArray[np.float64]
                 ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.int64]]:
    """``repr`` of each float: (rows, columns, width) bytes and the lengths."""
    flat = values.reshape(-1)
    count = flat.shape[0]
    a = np.abs(flat)
    negative = np.signbit(flat).astype(np.int64)
    normal = (a >= _SMALLEST_NORMAL) & np.isfinite(a)
    digits = np.zeros(count, dtype=np.int64)  # 0.0: the digit 0, as 0 10**0
    size = np.ones(count, dtype=np.int64)
    exponent = np.zeros(count, dtype=np.int64)
    other = ~normal & (a != 0.0)
    index = np.flatnonzero(normal)
    if index.shape[0]:
        found, found_size, found_exponent, unsure = _shortest(a[index])
        digits[index], size[index], exponent[index] = found, found_size, found_exponent
        other[index[unsure]] = True
    point = exponent + 1  # digits before the decimal point, in positional form
    positional = (exponent >= -4) & (exponent <= 15)
    leading = positional & (point <= 0)  # 0.000ddd
    # the layout: ddd.ddd with `point` digits first (1 to 16), 0.ddd after 0 to 3 zeros
    # (17 to 20), or d.ddde+XX (21); the rows of each layout and sign are written together
    layout = np.where(positional, np.where(leading, 17 - point, point), 21)
    order, groups = _groups(negative * 32 + layout)
    ascii_digits = _digits(digits[order])[:, 3:]  # 17 digits, left-aligned
    cells = np.empty((count, _WIDTH), dtype=np.uint8)
    for value, start, end in groups:
        block = cells[start:end]
        shown = ascii_digits[start:end]
        sign, kind = divmod(value, 32)
        if sign:
            block[:, 0] = _MINUS
        if kind <= 16:
            block[:, sign:sign + kind] = shown[:, :kind]
            block[:, sign + kind] = _DOT
            block[:, sign + kind + 1:sign + 18] = shown[:, kind:]
        elif kind <= 20:
            zeros = kind - 17
            block[:, sign:sign + 2 + zeros] = _ZERO
            block[:, sign + 1] = _DOT
            block[:, sign + 2 + zeros:sign + 19 + zeros] = shown
        else:
            block[:, sign] = shown[:, 0]
            block[:, sign + 1] = _DOT
            block[:, sign + 2:sign + 18] = shown[:, 1:]
    cells = _unsort(cells, order)
    length = negative + np.where(leading, 2 - point + size,
                                 point + 1 + np.maximum(size - point, 1))
    scientific = np.flatnonzero(~positional)
    if scientific.shape[0]:
        p = size[scientific]
        e_at = negative[scientific] + p + (p > 1)
        power = exponent[scientific]
        magnitude = np.abs(power)
        three = magnitude >= 100
        cells[scientific, e_at] = _E
        cells[scientific, e_at + 1] = np.where(power < 0, _MINUS, _PLUS)
        hundreds, tens = magnitude // 100, magnitude % 100
        cells[scientific[three], e_at[three] + 2] = _ZERO + hundreds[three]
        at = e_at + 2 + three
        cells[scientific, at] = _ZERO + tens // 10
        cells[scientific, at + 1] = _ZERO + tens % 10
        length[scientific] = at + 2
    rows = np.flatnonzero(other)
    if rows.shape[0]:
        texts = [repr(value) for value in flat[rows].tolist()]
        block = b''.join(text.encode('ascii').ljust(_WIDTH, b'0') for text in texts)
        cells[rows] = np.frombuffer(block, dtype=np.uint8).reshape(-1, _WIDTH)
        length[rows] = [len(text) for text in texts]
    return cells.reshape(*values.shape, _WIDTH), length.reshape(values.shape)
