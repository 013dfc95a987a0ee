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
    x = a * b
    if INT32_MIN <= x <= INT32_MAX:  # i32() inlined: the model's hottest lines
        return x
    raise Int32OverflowError(f"{x} does not fit int32")


def div(a: int, b: int) -> int:
    """a / b as C computes it: the quotient truncated toward zero."""
    q = a // b  # floors: one above the truncated quotient's magnitude when the signs differ and b does not divide a
    if q < 0 and q * b != a:
        q += 1
    if not INT32_MIN <= q <= INT32_MAX:  # INT32_MIN / -1
        raise Int32OverflowError(f"{q} does not fit int32")
    return q


def shr(a: int, n: int) -> int:
    """a >> n for a >= 0 only."""
    if a < 0:
        raise Int32OverflowError(f"right shift of the negative value {a}")
    return a >> n


def sat(x: int, lo: int, hi: int) -> int:
    return lo if x < lo else hi if x > hi else x
