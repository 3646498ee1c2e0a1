"""Rotation primitives of engineer B (dipahrs/qmath.h, the 'rotations, 32×16 sums' block):
bit-exact against their Python integer models (dipahrs.fixedpoint) and within stated error
bounds of the exact (float) functions."""
import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from dipahrs import fixedpoint as fx

fw = pytest.importorskip("dipahrs.firmware")
FFI, LIB = fw.load()

I32 = st.integers(-(2 ** 31), 2 ** 31 - 1)
I16 = st.integers(-(2 ** 15), 2 ** 15 - 1)
EDGE32 = st.sampled_from([-(2 ** 31), -(2 ** 31) + 1, -(2 ** 30), -65537, -65536, -1, 0, 1, 65535,
                          2 ** 30, 2 ** 31 - 1])
EDGE16 = st.sampled_from([-(2 ** 15), -(2 ** 15) + 1, -1, 0, 1, 2 ** 15 - 1])


def _i32(v):
    return FFI.new("int32_t[]", list(v))


def _i16(v):
    return FFI.new("int16_t[]", list(v))


def _unit_quat(draw_vals):
    q = np.array(draw_vals, float)
    n = np.linalg.norm(q)
    if n < 1e-3:
        q, n = np.array([1.0, 0, 0, 0]), 1.0
    return [int(round(x / n * 2 ** 30)) for x in q]


QUAT = st.lists(st.floats(-1, 1), min_size=4, max_size=4).map(_unit_quat)
VEC = st.lists(st.integers(-(2 ** 29) + 1, 2 ** 29 - 1), min_size=3, max_size=3)


def _rot_float(q):
    w, x, y, z = (v / 2 ** 30 for v in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


# ------------------------------------------------------------------ dq_dot_s32_s16

@given(st.lists(st.tuples(st.one_of(I32, EDGE32), st.one_of(I16, EDGE16)), min_size=1, max_size=4),
       st.integers(0, 15), st.integers(1, 31))
def test_dot_s32_s16_bit_exact(terms, neg, sh):
    a = [x for x, _ in terms]
    b = [y for _, y in terms]
    got = LIB.dq_dot_s32_s16(_i32(a), _i16(b), len(a), neg, sh)
    assert got == fx.dot_s32_s16(a, b, neg, sh)
    exact = sum(-x * y if (neg >> i) & 1 else x * y for i, (x, y) in enumerate(terms))
    if abs(exact) < 2 ** 47 - 2 ** 31:     # no accumulator wrap: the correctly rounded sum
        assert got == fx.sat32((exact + (1 << (sh - 1))) >> sh)


def test_dot_s32_s16_saturates_and_wraps_as_modelled():
    a, b = [2 ** 31 - 1] * 4, [-(2 ** 15)] * 4
    for sh in (1, 15, 16, 17, 31):
        assert LIB.dq_dot_s32_s16(_i32(a), _i16(b), 4, 0, sh) == fx.dot_s32_s16(a, b, 0, sh)
    assert LIB.dq_dot_s32_s16(_i32([2 ** 31 - 1]), _i16([2 ** 15 - 1]), 1, 0, 1) == 2 ** 31 - 1
    assert LIB.dq_dot_s32_s16(_i32([2 ** 31 - 1]), _i16([2 ** 15 - 1]), 1, 1, 1) == -(2 ** 31)


# ------------------------------------------------------------------ dq_block_s16

@given(st.lists(st.one_of(I32, EDGE32), min_size=1, max_size=4))
def test_block_s16_bit_exact_and_bound(x):
    m = FFI.new("int16_t[4]")
    k = LIB.dq_block_s16(_i32(x), len(x), m)
    ek, em = fx.block_s16(x)
    assert (k, list(m)[:len(x)]) == (ek, em)
    for v, mi in zip(x, em):
        if abs(mi) < 32767:
            assert abs(v - mi * 2 ** k) <= 2 ** k / 2
        else:
            assert abs(v - mi * 2 ** k) <= 1.5 * 2 ** k
    assert max(abs(v) for v in em) < 2 ** 15


# ------------------------------------------------------------------ Q15 rotation matrices

@given(st.one_of(QUAT, st.lists(st.one_of(I32, EDGE32), min_size=4, max_size=4)))
def test_rotmat_q15_bit_exact(q):
    r = FFI.new("int16_t[9]")
    LIB.dq_rotmat_q15(_i32(q), r)
    assert list(r) == fx.rotmat_q15(q)


@given(QUAT)
def test_rotmat_q15_within_bound_of_exact(q):
    """Each entry within 1.6e-4 of R(q): the Q15 rounding of q (2^-16 per component, up to 2^-15
    where a component near ±1 is clamped to 32767), through 2·(two products), plus the final
    Q15 rounding of the entry (2^-16) and its 1.0 clamp."""
    r = FFI.new("int16_t[9]")
    LIB.dq_rotmat_q15(_i32(q), r)
    err = np.abs(np.array(list(r), float).reshape(3, 3) / 2 ** 15 - _rot_float(q))
    assert err.max() <= 1.6e-4


@given(QUAT, st.one_of(VEC, st.lists(st.one_of(I32, EDGE32), min_size=3, max_size=3)))
def test_rotate_q15_bit_exact(q, v):
    r = FFI.new("int16_t[9]")
    out = FFI.new("int32_t[3]")
    LIB.dq_rotmat_q15(_i32(q), r)
    rr = list(r)
    LIB.dq_rotate_q15(r, _i32(v), out)
    assert list(out) == fx.rotate_q15(rr, v)
    LIB.dq_rotate_t_q15(r, _i32(v), out)
    assert list(out) == fx.rotate_t_q15(rr, v)


@given(QUAT, VEC)
def test_rotate_q15_direction_error_bound(q, v):
    """R·v and Rᵀ·v with the Q15 matrix: within 2.8e-4·|v| + 1 LSB of the exact rotation
    (entry errors <= 1.6e-4, a row of three: <= √3·1.6e-4·|v|); far below the 0.12° (2e-3 rad)
    equivalence budget."""
    r = FFI.new("int16_t[9]")
    out = FFI.new("int32_t[3]")
    LIB.dq_rotmat_q15(_i32(q), r)
    R = _rot_float(q)
    vv = np.array(v, float)
    bound = 2.8e-4 * np.linalg.norm(vv) + 1.0
    LIB.dq_rotate_q15(r, _i32(v), out)
    assert np.abs(np.array(list(out), float) - R @ vv).max() <= bound
    LIB.dq_rotate_t_q15(r, _i32(v), out)
    assert np.abs(np.array(list(out), float) - R.T @ vv).max() <= bound


# ------------------------------------------------------------------ quaternion × mantissas

@given(st.one_of(QUAT, st.lists(st.one_of(I32, EDGE32), min_size=4, max_size=4)),
       st.lists(st.one_of(I16, EDGE16), min_size=4, max_size=4), st.integers(1, 31))
def test_quat_mul_s16_bit_exact(a, b, sh):
    out = FFI.new("int32_t[4]")
    LIB.dq_quat_mul_s16(_i32(a), _i16(b), sh, out)
    assert list(out) == fx.quat_mul_s16(a, b, sh)


@given(QUAT, st.lists(st.integers(-32767, 32767), min_size=4, max_size=4), st.integers(14, 31))
def test_quat_mul_s16_matches_q30_product(a, b, sh):
    """a ⊗ (b·2^-sh) equals the exact Hamilton product within 2 LSB (one rounding per output)."""
    out = FFI.new("int32_t[4]")
    LIB.dq_quat_mul_s16(_i32(a), _i16(b), sh, out)
    A = [x / 2 ** 30 for x in a]
    B = [x / 2 ** sh for x in b]
    w = A[0] * B[0] - A[1] * B[1] - A[2] * B[2] - A[3] * B[3]
    x = A[0] * B[1] + A[1] * B[0] + A[2] * B[3] - A[3] * B[2]
    y = A[0] * B[2] - A[1] * B[3] + A[2] * B[0] + A[3] * B[1]
    z = A[0] * B[3] + A[1] * B[2] - A[2] * B[1] + A[3] * B[0]
    exact = np.array([w, x, y, z]) * 2 ** 30
    assert np.abs(np.array(list(out), float) - np.clip(exact, -2 ** 31, 2 ** 31 - 1)).max() <= 2.0


# ------------------------------------------------------------------ near-identity rotations

SMALL_M = st.lists(st.integers(-32767, 32767), min_size=3, max_size=3)


@given(SMALL_M, st.integers(2, 31), st.one_of(VEC, st.lists(st.one_of(I32, EDGE32), min_size=3, max_size=3)))
def test_rotate_small_bit_exact(m, sh, v):
    vv = _i32(v)
    LIB.dq_rotate_small(_i16(m), sh, vv)
    assert list(vv) == fx.rotate_small(m, sh, v)


@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.floats(1e-6, 2 ** -8), VEC)
def test_rotate_small_vs_exact_rotation(axis, angle_half, v):
    """A unit quaternion c with |c_v| <= 2^-8 (the lp_follow threshold): block mantissas of
    c_v (Q30) and dq_rotate_small agree with the exact rotation R(c)·v within
    |c|³·|v| (w = 1) + 2^-15·|2c×v| (mantissa) + 2 LSB (roundings)."""
    ax = np.array(axis, float)
    if np.linalg.norm(ax) < 1e-3:
        ax = np.array([0.0, 0.0, 1.0])
    cv = ax / np.linalg.norm(ax) * angle_half
    c = [math.sqrt(1 - angle_half ** 2)] + list(cv)
    cq = [int(round(x * 2 ** 30)) for x in c]
    m = FFI.new("int16_t[3]")
    k = LIB.dq_block_s16(_i32(cq[1:]), 3, m)
    vv = _i32(v)
    LIB.dq_rotate_small(m, 30 - k, vv)
    R = _rot_float(cq)
    x = np.array(v, float)
    exact = R @ x
    n = np.linalg.norm(x)
    bound = angle_half ** 3 * n + 2 ** -14 * 2 * angle_half * n + 2 * 2 ** -30 * n + 3.0
    assert np.abs(np.array(list(vv), float) - exact).max() <= bound


@given(st.lists(st.one_of(I16, EDGE16), min_size=4, max_size=4),
       st.lists(st.one_of(I16, EDGE16), min_size=4, max_size=4), st.integers(1, 31))
def test_quat_mul_s16_s16_bit_exact(a, b, sh):
    out = FFI.new("int32_t[4]")
    LIB.dq_quat_mul_s16_s16(_i16(a), _i16(b), sh, out)
    assert list(out) == fx.quat_mul_s16_s16(a, b, sh)
    # no wrap for |Σ| < 2^31 − 2^(sh−1): the correctly rounded Hamilton product
    w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]
    for got, ex in zip(out, (w, x, y, z)):
        if abs(ex) < 2 ** 31 - 2 ** (sh - 1):
            assert got == (ex + (1 << (sh - 1))) >> sh
