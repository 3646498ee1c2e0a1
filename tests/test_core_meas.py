"""Measurement-step primitives of the C core (engineer C): dq_atan2_fast_ba (the heading,
dip and TRIAD atan2) and dq_asin_ba on top of it — bit-exact against the Python models in
dipahrs.fixedpoint and within their documented error bounds of the exact functions, edge
cases included (zero vector, axes, ±π wrap, octant and π/4-rotation boundaries, extremes)."""
import math

import pytest
from hypothesis import given, settings as hsettings, strategies as st

from dipahrs import fixedpoint as fx

fw = pytest.importorskip("dipahrs.firmware")
FFI, LIB = fw.load()

I32 = st.integers(-(2 ** 31), 2 ** 31 - 1)
SMALL = st.integers(-2000, 2000)
ATAN2_BOUND = 2e-6          # rad, documented in qmath.h and docs/FIXED_POINT.md


def _ba_to_rad(a):
    return a * math.pi / 2 ** 31


def _wrap(d):
    return (d + math.pi) % (2 * math.pi) - math.pi


def _check_atan2(y, x):
    a = LIB.dq_atan2_fast_ba(y, x)
    assert a == fx.atan2_fast_ba(y, x), (y, x)
    assert -(2 ** 31) <= a < 2 ** 31
    if x or y:
        err = abs(_wrap(_ba_to_rad(a) - math.atan2(y, x)))
        assert err < ATAN2_BOUND, (y, x, err)
    return a


@given(st.one_of(I32, SMALL), st.one_of(I32, SMALL))
def test_atan2_fast_bit_exact_and_error_bound(y, x):
    _check_atan2(y, x)


@hsettings(max_examples=300)
@given(st.floats(-math.pi, math.pi), st.integers(2 ** 16, 2 ** 30))
def test_atan2_fast_error_bound_over_all_angles(ang, r):
    y, x = int(round(r * math.sin(ang))), int(round(r * math.cos(ang)))
    a = _check_atan2(y, x)
    if r >= 2 ** 24:
        assert abs(_wrap(_ba_to_rad(a) - math.atan2(y, x))) < ATAN2_BOUND


def test_atan2_fast_edges():
    assert LIB.dq_atan2_fast_ba(0, 0) == 0                    # (0, 0) → 0
    assert LIB.dq_atan2_fast_ba(0, 5) == 0
    assert LIB.dq_atan2_fast_ba(5, 0) == 2 ** 30              # +π/2
    assert LIB.dq_atan2_fast_ba(-5, 0) == -(2 ** 30)
    assert LIB.dq_atan2_fast_ba(0, -5) == -(2 ** 31)          # π returned as −π
    assert LIB.dq_atan2_fast_ba(7, 7) == 2 ** 29              # π/4 exactly (rotated: t = 0)
    for v in (-(2 ** 31), 2 ** 31 - 1, 1, -1):
        for w in (-(2 ** 31), 2 ** 31 - 1, 1, -1, 0):
            _check_atan2(v, w)
            _check_atan2(w, v)


def test_atan2_fast_wraps_at_pi():
    # just above and below the negative x axis: +π − ε and −π + ε, no jump elsewhere
    above = LIB.dq_atan2_fast_ba(1000, -(2 ** 28))
    below = LIB.dq_atan2_fast_ba(-1000, -(2 ** 28))
    assert above > 2 ** 31 - 2 ** 20 and below < -(2 ** 31) + 2 ** 20
    assert (above - below) % 2 ** 32 > 2 ** 32 - 2 ** 21      # a small step across ±π


@pytest.mark.parametrize("r", [2 ** 27, 2 ** 27 + 12345, 2 ** 29 - 1])
def test_atan2_fast_octant_and_rotation_boundaries(r):
    # 5·num = 2·den (the π/4 rotation's threshold), num = den, and |y| = |x| ± 1
    for num in (2 * r // 5, 2 * r // 5 + 1, r - 1, r, r + 1):
        for sy in (1, -1):
            for sx in (1, -1):
                _check_atan2(sy * num, sx * r)
                _check_atan2(sx * r, sy * num)


def test_atan2_fast_is_monotone_in_the_first_octant():
    prev = -1
    for k in range(0, 2 ** 20 + 1, 997):
        a = LIB.dq_atan2_fast_ba(k, 2 ** 20)
        assert a >= prev
        prev = a


@given(st.one_of(st.integers(-(2 ** 30) - 5, 2 ** 30 + 5), st.sampled_from([0, 2 ** 30, -(2 ** 30), 1, -1])))
def test_asin_on_fast_atan2_bit_exact_and_error_bound(s):
    a = LIB.dq_asin_ba(s)
    assert a == fx.asin_ba(s)
    sc = max(-1.0, min(1.0, s / 2 ** 30))
    bound = 5e-5 if abs(s) > 2 ** 30 - 2 ** 12 else 3e-6
    assert abs(_ba_to_rad(a) - math.asin(sc)) < bound
