"""The firmware's integer helpers reproduce C99 on a 32-bit target."""

from __future__ import annotations

import math
from fractions import Fraction

import pytest
from hypothesis import given
from hypothesis import strategies as st

from firmware_model.cint import INT32_MAX, INT32_MIN, Int32OverflowError, div, i32, mul, shr

int32 = st.integers(INT32_MIN, INT32_MAX)


@given(a=int32, b=int32.filter(lambda b: b != 0))
def test_division_truncates_toward_zero_as_c99_does(a, b):
    if a == INT32_MIN and b == -1:
        return
    q = div(a, b)
    assert q == math.trunc(Fraction(a, b))
    assert a - q * b == int(math.fmod(a, b))  # C99 6.5.5: (a / b) * b + a % b == a, remainder takes a's sign


def test_int32_min_divided_by_minus_one_overflows():
    with pytest.raises(Int32OverflowError):
        div(INT32_MIN, -1)


@given(a=int32, b=int32)
def test_a_product_outside_int32_raises_and_one_inside_is_exact(a, b):
    if INT32_MIN <= a * b <= INT32_MAX:
        assert mul(a, b) == a * b
    else:
        with pytest.raises(Int32OverflowError):
            mul(a, b)


def test_a_right_shift_of_a_negative_value_is_refused():
    assert shr(7, 1) == 3
    with pytest.raises(Int32OverflowError):
        shr(-1, 1)


@pytest.mark.parametrize("x", [INT32_MIN, INT32_MIN + 1, -1, 0, 1, INT32_MAX - 1, INT32_MAX])
def test_every_int32_value_including_both_ends_is_accepted_as_it_is(x):
    assert i32(x) == x


@pytest.mark.parametrize("x", [INT32_MIN - 1, INT32_MAX + 1, 1 << 40])
def test_a_value_one_past_either_end_of_int32_overflows(x):
    with pytest.raises(Int32OverflowError):
        i32(x)


@pytest.mark.parametrize(("a", "b"), [(INT32_MIN, 1), (INT32_MAX, 1), (INT32_MIN, -2), (-INT32_MAX, -1)])
def test_a_quotient_or_product_at_either_end_of_int32_is_exact(a, b):
    assert div(a, b) == math.trunc(Fraction(a, b))
    assert mul(a, 1) == a and mul(1, a) == a


@pytest.mark.parametrize(
    ("call", "needle"),
    [
        (lambda: div(INT32_MIN, -1), "2147483648 does not fit int32"),
        (lambda: mul(1 << 16, 1 << 15), "2147483648 does not fit int32"),
        (lambda: shr(-4, 1), "right shift of the negative value -4"),
        (lambda: i32(INT32_MAX + 1), "2147483648 does not fit int32"),
    ],
)
def test_an_overflow_names_the_value_that_does_not_fit(call, needle):
    with pytest.raises(Int32OverflowError, match=needle):
        call()


@pytest.mark.parametrize(("x", "held"), [(-5, -3), (-3, -3), (-2, -2), (0, 0), (6, 6), (7, 7), (8, 7), (1 << 40, 7)])
def test_saturation_holds_a_value_to_its_bounds_and_leaves_one_within_them(x, held):
    from firmware_model.cint import sat

    assert sat(x, -3, 7) == held
