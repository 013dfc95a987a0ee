"""C integer semantics for the firmware model (C99 on a 32-bit target).

Every quantity of the controller is an `int32_t`.  Python integers do not
overflow, so each product or sum that could is passed through `i32`, which
raises `Int32OverflowError` where C would have undefined behaviour; the tests drive
the model with hypothesis and require that it never raises.  Division
truncates toward zero (C99 6.5.5), unlike Python's `//`.  Right shifts are
only ever applied to non-negative values (a shift of a negative value is
implementation-defined in C).
"""

from __future__ import annotations

INT32_MIN = -(1 << 31)
INT32_MAX = (1 << 31) - 1


class Int32OverflowError(ArithmeticError):
    """An intermediate value left int32: undefined behaviour in the C twin."""


def i32(x: int) -> int:
    if not INT32_MIN <= x <= INT32_MAX:
        raise Int32OverflowError(f"{x} does not fit int32")
    return x


def mul(a: int, b: int) -> int:
    return i32(a * b)


def div(a: int, b: int) -> int:
    """a / b as C computes it: the quotient truncated toward zero."""
    q = abs(a) // abs(b)
    return i32(q if (a < 0) == (b < 0) else -q)


def shr(a: int, n: int) -> int:
    """a >> n for a >= 0 only."""
    if a < 0:
        raise Int32OverflowError(f"right shift of the negative value {a}")
    return a >> n


def sat(x: int, lo: int, hi: int) -> int:
    return lo if x < lo else hi if x > hi else x
