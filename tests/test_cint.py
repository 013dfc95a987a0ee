"""The firmware's integer helpers reproduce C99 on a 32-bit target."""

from __future__ import annotations

import math
from fractions import Fraction

import pytest
from hypothesis import given
from hypothesis import strategies as st

from firmware_model.cint import INT32_MAX, INT32_MIN, Int32OverflowError, div, mul, shr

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
    from firmware_model.cint import i32

    assert i32(x) == x


@pytest.mark.parametrize("x", [INT32_MIN - 1, INT32_MAX + 1, 1 << 40])
def test_a_value_one_past_either_end_of_int32_overflows(x):
    from firmware_model.cint import i32

    with pytest.raises(Int32OverflowError):
        i32(x)
