"""Measurement-step primitives of the C core (engineer C): dq_atan2_fast_ba (the heading,
dip and TRIAD atan2) and dq_asin_ba on top of it — bit-exact against the Python models in
dipahrs.fixedpoint and within their documented error bounds of the exact functions, edge
cases included (zero vector, axes, ±π wrap, octant and π/4-rotation boundaries, extremes)."""
import math
import os
import random

import pytest
from hypothesis import given, settings as hsettings, strategies as st

from dipahrs import fixedpoint as fx
from msp430_support import mcu_build  # noqa: F401  (the session build of the MSP430 images)

fw = pytest.importorskip("dipahrs.firmware")
FFI, LIB = fw.load()

I32 = st.integers(-(2 ** 31), 2 ** 31 - 1)
SMALL = st.integers(-2000, 2000)
ATAN2_BOUND = 2e-6          # rad, documented in qmath.h and docs/FIXED_POINT.md
ASIN_FAST_BOUND = 8e-5      # rad, dq_asin_ba with the 16-bit root (engineer G), qmath.h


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
    assert abs(_ba_to_rad(a) - math.asin(sc)) < ASIN_FAST_BOUND      # 16-bit root (engineer G)


# ---------------------------------------------------------------- quaternion helpers (float)
def _qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return [w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2]


def _unit_q(rng_vals):
    n = math.sqrt(sum(v * v for v in rng_vals))
    return [int(round(v / n * 2 ** 30)) for v in rng_vals]


def _qdist(a_int, b_float):
    """Largest component difference between a Q30 quaternion and a float one (sign-aligned)."""
    a = [v / 2 ** 30 for v in a_int]
    if sum(x * y for x, y in zip(a, b_float)) < 0:
        b_float = [-v for v in b_float]
    return max(abs(x - y) for x, y in zip(a, b_float))


QUAT = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: sum(x * x for x in v) > 0.01)


# ---------------------------------------------------------------- quat_rot_z_mul
@given(st.one_of(st.integers(-(2 ** 24), 2 ** 24), I32, st.sampled_from([0, 1, -1, 2 ** 31 - 1, -(2 ** 31)])), QUAT)
def test_rot_z_bit_exact_and_error_bound(angle, qv):
    q = _unit_q(qv)
    out = FFI.new("int32_t[4]")
    LIB.quat_rot_z_mul(angle, q, out)
    assert list(out) == fx.quat_rot_z_mul(angle, q)
    h = _ba_to_rad(angle) / 2
    want = _qmul([math.cos(h), 0.0, 0.0, math.sin(h)], [v / 2 ** 30 for v in q])
    # series only (|½angle| < 2^-5 rad): 1e-8; halvings and doublings (large angles): 3e-7
    bound = 1e-8 if abs(h) < 2 ** -5 else 3e-7
    assert _qdist(list(out), want) < bound


def test_rot_z_zero_angle_is_identity_and_pi_wraps():
    q = _unit_q([0.3, -0.5, 0.7, 0.1])
    out = FFI.new("int32_t[4]")
    LIB.quat_rot_z_mul(0, q, out)
    assert all(abs(a - b) <= 1 for a, b in zip(out, q))
    # ±π (the most negative BA) is a half turn: (0, 0, 0, ∓1) ⊗ q
    LIB.quat_rot_z_mul(-(2 ** 31), q, out)
    want = _qmul([0.0, 0.0, 0.0, -1.0], [v / 2 ** 30 for v in q])
    assert _qdist(list(out), want) < 2e-7


# ---------------------------------------------------------------- measure_tilt (small tilt)
def _exact_tilt(q, up):
    u = [v / 2 ** 30 for v in up]
    n = math.sqrt(sum(v * v for v in u))
    u = [v / n for v in u]
    t = [1 + u[2], u[1], -u[0], 0.0]
    tn = math.sqrt(sum(v * v for v in t))
    return _qmul([v / tn for v in t], [v / 2 ** 30 for v in q])


SMALLU = st.integers(-(2 ** 25) + 1, 2 ** 25 - 1)
TILT16_BOUND = 2e-6         # the 16-bit T ⊗ q (engineer G; round 3: d in Q21), measure.c


@given(SMALLU, SMALLU, QUAT)
def test_tilt_small_bit_exact_and_error_bound(ux, uy, qv):
    uz = int(round(math.sqrt(2 ** 60 - ux * ux - uy * uy)))      # unit 'up' near e_z
    q = _unit_q(qv)
    out = FFI.new("int32_t[4]")
    th = FFI.new("int16_t[3]")
    fast = LIB.measure_tilt(q, [ux, uy, uz], out, th)
    small = fx.measure_tilt_small(q, [ux, uy, uz])
    t = fx.tilt_th16([ux, uy, uz])
    assert fast == (t is not None) == (small is not None)
    if fast:
        assert list(th) == t
        assert list(out) == small
    assert _qdist(list(out), _exact_tilt(q, [ux, uy, uz])) < (TILT16_BOUND if fast else 1e-8)


@pytest.mark.parametrize("ux,uy", [(2 ** 25 - 1, 0), (0, -(2 ** 25) + 1), (2 ** 25 - 1, 2 ** 25 - 1),
                                   (2 ** 25 - 2 ** 14, 2 ** 25 - 2 ** 14), (2 ** 25 - 2 ** 13, 0),
                                   (2 ** 25, 0), (0, 2 ** 25 + 7), (3 * 2 ** 26, -(2 ** 27))])
def test_tilt_small_and_exact_paths_agree_at_the_bound(ux, uy):
    # just inside (small-angle series) and just outside (exact normalisation) the bound
    q = _unit_q([0.9, 0.1, -0.3, 0.2])
    uz = int(round(math.sqrt(2 ** 60 - ux * ux - uy * uy)))
    out = FFI.new("int32_t[4]")
    th = FFI.new("int16_t[3]")
    fast = LIB.measure_tilt(q, [ux, uy, uz], out, th)
    small = fx.measure_tilt_small(q, [ux, uy, uz])
    assert fast == (small is not None)
    if fast:
        assert abs(ux) < 2 ** 25 and abs(uy) < 2 ** 25
        assert list(out) == small
    assert _qdist(list(out), _exact_tilt(q, [ux, uy, uz])) < (TILT16_BOUND if fast else 1e-8)


def test_tilt_upside_down_and_horizontal_take_the_exact_path():
    q = _unit_q([1.0, 0.0, 0.0, 0.0])
    out = FFI.new("int32_t[4]")
    th = FFI.new("int16_t[3]")
    assert not LIB.measure_tilt(q, [0, 0, -(2 ** 30)], out, th)   # u_z <= 0: exact (upside down)
    assert fx.measure_tilt_small(q, [0, 0, -(2 ** 30)]) is None
    assert [abs(v) for v in out] == [0, 2 ** 30, 0, 0]
    assert not LIB.measure_tilt(q, [0, 2 ** 30, 0], out, th)    # horizontal unit up: 90° tilt
    assert _qdist(list(out), _exact_tilt(q, [0, 2 ** 30, 0])) < 1e-8


# ---------------------------------------------------------------- dq_quat_normalize fast path
@given(QUAT, st.integers(-65535, 65535))
def test_quat_normalize_near_unit_newton_step(qv, dn):
    q = _unit_q(qv)
    s = 1 + dn / 2 ** 31                    # |q|² within ±2^-15 of 1: the Newton branch
    qs = [int(round(v * s)) for v in q]
    out = FFI.new("int32_t[4]")
    LIB.dq_quat_normalize(qs, out)
    assert list(out) == fx.quat_normalize(qs)
    norm = math.sqrt(sum(float(v) ** 2 for v in out)) / 2 ** 30
    assert abs(norm - 1) < 3e-9
    assert _qdist(list(out), [v / math.sqrt(sum(float(x) ** 2 for x in qs)) for v in qs]) < 5e-9


@pytest.mark.parametrize("scale", [1 - 2 ** -13, 1 + 2 ** -13, 0.3, 0.7, 1.9, 1e-6])
def test_quat_normalize_fallback_outside_the_newton_band(scale):
    # |x − 1| >= 2^-14 takes the full block-normalised path (unit_n), bit-exact to its model
    q = [int(round(v * scale)) for v in _unit_q([0.5, 0.5, -0.5, 0.5])]
    out = FFI.new("int32_t[4]")
    LIB.dq_quat_normalize(q, out)
    u, _ = fx.unit_n(q)
    assert list(out) == u == fx.quat_normalize(q)
    assert abs(math.sqrt(sum(float(v) ** 2 for v in out)) / 2 ** 30 - 1) < 1e-8


def test_quat_normalize_zero_and_saturating_inputs():
    out = FFI.new("int32_t[4]")
    LIB.dq_quat_normalize([0, 0, 0, 0], out)
    assert list(out) == [2 ** 30, 0, 0, 0]
    big = [2 ** 31 - 1, -(2 ** 31), 2 ** 31 - 1, -(2 ** 31)]   # |q|² saturates: full path
    LIB.dq_quat_normalize(big, out)
    assert list(out) == fx.quat_normalize(big)


@given(QUAT, st.integers(-4000, 4000), st.sampled_from([1, 2]))
def test_quat_normalize_newton_step_for_power_of_four_scales(qv, dn, k):
    # propagate normalises q ⊗ p with p in Q28 (|q| ≈ 1/4): x·4^k is near 1, same Newton step
    q = _unit_q(qv)
    qs = [int(round(v * (1 + dn / 2 ** 31) / 2 ** k)) for v in q]
    out = FFI.new("int32_t[4]")
    LIB.dq_quat_normalize(qs, out)
    assert list(out) == fx.quat_normalize(qs)
    assert abs(math.sqrt(sum(float(v) ** 2 for v in out)) / 2 ** 30 - 1) < 1e-8
    assert _qdist(list(out), [v / math.sqrt(sum(float(x) ** 2 for x in qs)) for v in qs]) < 2e-8


# ------------------------------------------------------ direction-only unit vector (engineer G)
DIR_LEN_BOUND = 2e-4
DIR16_BOUND = 4e-5        # round 3: 16-bit mantissas (engineer C)


def _check_dir(v):
    u = FFI.new("int32_t[3]")
    r = LIB.dq_vec3_dir(v, u)
    want, nz = fx.vec3_dir(v)
    assert (list(u), r) == (want, nz), v
    if not any(v):
        assert r == 0 and list(u) == [0, 0, 0]
        return
    n = math.sqrt(sum(float(x) * x for x in v))
    ln = math.sqrt(sum(float(x) * x for x in u)) / 2 ** 30
    assert abs(ln - 1) < DIR_LEN_BOUND, (v, ln)
    # direction: u / |u| against v / |v| (16-bit mantissas: 2^-15 of the largest component,
    # or v's own resolution for tiny v)
    err = max(abs(a / (ln * 2 ** 30) - b / n) for a, b in zip(u, v))
    assert err < DIR16_BOUND + 2.0 / n, (v, err)


@given(st.tuples(st.one_of(I32, SMALL), st.one_of(I32, SMALL), st.one_of(I32, SMALL)))
def test_vec3_dir_bit_exact_length_and_direction(v):
    _check_dir(list(v))


@pytest.mark.parametrize("v", [[0, 0, 0], [1, 0, 0], [0, -1, 0], [0, 0, 2 ** 31 - 1], [-(2 ** 31), 0, 0],
                               [-(2 ** 31), -(2 ** 31), -(2 ** 31)], [2 ** 31 - 1] * 3, [3, -4, 12],
                               [2 ** 29, 2 ** 29, 2 ** 29], [2 ** 30, -(2 ** 30), 1], [642000, -1200, 31000],
                               [2 ** 14, 2 ** 14, 2 ** 14], [46341, 46341, 0]])
def test_vec3_dir_edges(v):
    _check_dir(v)


@given(st.integers(0, 2 ** 16 - 1), st.integers(0, 2 ** 16 - 1))
def test_vec3_dir_length_over_the_two_scalings(a, b):
    # n² on either side of 2^30 (e = 14 / e = 16): 'up'-like vectors near g in Q16
    _check_dir([a * 9, -b * 7, 642000 + a])


# ------------------------------------------------------- asin with a 16-bit root (engineer G)


@given(st.one_of(st.integers(-(2 ** 30) - 5, 2 ** 30 + 5),
                 st.sampled_from([0, 2 ** 30, -(2 ** 30), 1, -1, 2 ** 30 - 1, -(2 ** 30) + 1, 2 ** 31 - 1,
                                  -(2 ** 31), 759250125, -966367642])))
def test_asin_fast_bit_exact_and_error_bound(s):
    a = LIB.dq_asin_ba(s)
    assert a == fx.asin_ba(s)
    sc = max(-1.0, min(1.0, s / 2 ** 30))
    assert abs(_ba_to_rad(a) - math.asin(sc)) < ASIN_FAST_BOUND, s


def test_asin_fast_monotone_over_dips():
    # the dip's range: non-decreasing in s on a grid (the detection compares it with a reference)
    prev = -(2 ** 31)
    for s in range(-(2 ** 30), 2 ** 30 + 1, 2 ** 30 // 4099):
        a = LIB.dq_asin_ba(s)
        assert a >= prev - 1
        prev = a


# ------------------------------------------- 16-bit norm and unit vector (round 3, engineer C)
NORM16_REL_BOUND = 5e-5     # qmath.h, dq_vec3_norm16
UNIT16_LEN_BOUND = 1e-4


def _check_norm16(v, with_u=True):
    u = FFI.new("int32_t[3]") if with_u else FFI.NULL
    r = LIB.dq_vec3_norm16(v, u)
    want_u, want_n = fx.vec3_norm16(v)
    assert r == want_n, v
    if with_u:
        assert list(u) == want_u, v
    if not any(v):
        assert r == 0 and (not with_u or list(u) == [0, 0, 0])
        return
    n = math.sqrt(sum(float(x) * x for x in v))
    if n >= 2 ** 31 - 1:
        assert r == 2 ** 31 - 1 or abs(r - n) <= NORM16_REL_BOUND * n
    else:
        assert abs(r - n) <= NORM16_REL_BOUND * n + 0.5, (v, r, n)
    if with_u:
        ln = math.sqrt(sum(float(x) * x for x in u)) / 2 ** 30
        assert abs(ln - 1) < UNIT16_LEN_BOUND, (v, ln)
        err = max(abs(a / 2 ** 30 - b / n) for a, b in zip(u, v))
        assert err < UNIT16_LEN_BOUND + DIR16_BOUND + 2.0 / n, (v, err)


@given(st.tuples(st.one_of(I32, SMALL), st.one_of(I32, SMALL), st.one_of(I32, SMALL)), st.booleans())
def test_norm16_bit_exact_and_error_bounds(v, with_u):
    _check_norm16(list(v), with_u)


@pytest.mark.parametrize("v", [[0, 0, 0], [1, 0, 0], [0, -1, 0], [0, 0, 2 ** 31 - 1], [-(2 ** 31), 0, 0],
                               [-(2 ** 31), -(2 ** 31), -(2 ** 31)], [2 ** 31 - 1] * 3, [3, -4, 12],
                               [32767, 0, 0], [32768, 0, 0], [-32768, 0, 0], [65535, 65535, 65535],
                               [65536, -1, 0], [2 ** 17 - 1, 2 ** 17 - 1, 0], [642000, -1200, 31000],
                               [2 ** 30, -(2 ** 30), 1], [46341, 46341, 0], [2 ** 24 - 1, 1, -(2 ** 24)]])
def test_norm16_edges(v):
    _check_norm16(v)


@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.integers(4, 30))
def test_norm16_over_scales_and_directions(a, b, c, e):
    # every scale from tiny to the int32 range, acceleration- and field-like vectors included
    v = [int(round(x * 2 ** e)) for x in (a, b, c)]
    _check_norm16(v)


def test_norm16_is_unbiased_over_random_vectors():
    # the mantissas are rounded half up and the Newton step is symmetric: the mean relative
    # error of |v| over many directions stays far below its bound (no systematic shrink/grow)
    import random
    rng = random.Random(1234)
    errs = []
    for _ in range(3000):
        v = [rng.randint(-(2 ** 20), 2 ** 20) for _ in range(3)]
        n = math.sqrt(sum(float(x) * x for x in v))
        if n == 0:
            continue
        r = LIB.dq_vec3_norm16(v, FFI.NULL)
        errs.append((r - n) / n)
    mean = sum(errs) / len(errs)
    assert abs(mean) < NORM16_REL_BOUND / 10, mean
    assert max(abs(x) for x in errs) < NORM16_REL_BOUND


def test_norm16_newton_residual_fits_without_clamp():
    # vec16 takes ê = floor((n2 − s0²) / 2^6) as one 16-bit word without clamping: exhaustive
    # over m16 (s0 depends on m16 only) at both ends of n2's range for that m16
    worst = 0
    for m16 in range(1 << 14, 1 << 16):
        z = fx.invsqrt_u16(m16)
        s0 = min(65535, (m16 * z) >> 14)
        for n2 in (m16 << 16, (m16 << 16) + 65535):
            worst = max(worst, abs(n2 - s0 * s0))
    assert worst < 2 ** 20


# ------------------- the same routines in the simulated MSP430F1611 (round 3, engineer C)
MEAS_WORDS = 28


B25, M31 = 2 ** 25, -(2 ** 31)
# measure_tilt's bounds (round 5, engineer F: meas_msp430.S's measure_tilt): |u| < 2^25 with
# round(u/2^10) != -2^15 (valid: -33553920 <= u < 33553920), u_z > 0 (high word 0 / low word
# 0), the h overflow (|u16| + rnd27 > 2^15 - 1) and h = 2^15 - 1 exactly
_EDGE_UP = [(B25 - 513, 0, 1), (B25 - 512, 0, 1), (0, B25 - 513, 1), (0, B25 - 512, 1),
            (-33553920, 5, 2 ** 30), (-33553921, 5, 2 ** 30), (5, -33553920, 2 ** 30), (5, -33553921, 2 ** 30),
            (B25 - 1, 0, 1), (B25, 0, 1), (-B25, 0, 1), (-B25 + 1, 0, 1), (2 ** 31 - 1, 0, 1), (M31, 0, 1),
            (0, 0, 0), (3, -7, 0), (3, -7, 65536), (3, -7, -1), (3, -7, M31), (3, -7, 2 ** 31 - 1),
            (33553919, 33553919, 1), (-33553920, -33553920, 1), (33553919, 0, 1), (0, -33553920, 1),
            (0, 32763 * 1024, 1), (32763 * 1024, 0, 1), (0, -32763 * 1024, 1), (-32763 * 1024, 0, 1),
            (0, 32764 * 1024 - 512, 1), (-(32764 * 1024) + 511, 0, 1), (23170 * 1024, 23170 * 1024, 1),
            (-23170 * 1024, 23171 * 1024, 1), (-1, -1, 1), (511, -512, 1), (-513, 512, 1)]


def _meas_cases():
    rng = random.Random(20261217)
    edge_v = [[0, 0, 0], [1, 0, 0], [0, -1, 0], [-(2 ** 31), 0, 0], [2 ** 31 - 1] * 3,
              [-(2 ** 31)] * 3, [32767, 0, 0], [32768, 0, 0], [-32768, 5, 0], [65535, 65535, 65535],
              [65536, -1, 0], [2 ** 17 - 1, 2 ** 17 - 1, 0], [642000, -1200, 31000], [3, -4, 12],
              [2 ** 30, -(2 ** 30), 1], [2 ** 24 - 1, 1, -(2 ** 24)], [46341, 46341, 0],
              # round 5 (vec_msp430.S): z = 2^15 (MPYS's correction), the +2^15 clamp, signs
              [16384, 0, 0], [0, -16384, 0], [0, 0, 2 ** 20], [-(2 ** 25), 0, 0], [65535, -65535, 0],
              [-65535, 0, 0], [16385, -1, 1], [2 ** 31 - 1, -(2 ** 31), 0]]
    edge_yx = [(0, 0), (0, 5), (5, 0), (-5, 0), (0, -5), (7, 7), (1000, -(2 ** 28)), (-1000, -(2 ** 28)),
               (2 ** 31 - 1, -(2 ** 31)), (-(2 ** 31), 2 ** 31 - 1), (2 ** 30, 0), (-(2 ** 30) - 5, 3)]
    out = []
    for i in range(260):
        if i < len(edge_v):
            v = edge_v[i]
        else:
            e = rng.randint(0, 31)
            v = [rng.randint(-(2 ** e), 2 ** e - 1) for _ in range(3)]
        if i < len(edge_yx):
            y, x = edge_yx[i]
        else:
            e = rng.randint(0, 31)
            y, x = rng.randint(-(2 ** e), 2 ** e - 1), rng.randint(-(2 ** e), 2 ** e - 1)
        q = _unit_q([rng.uniform(-1, 1) for _ in range(4)])
        if i % 5 == 4:                                       # large tilts: the exact path
            uv = [rng.uniform(-1, 1) for _ in range(3)]
        else:                                                # small tilts: the 16-bit path
            uv = [rng.uniform(-0.031, 0.031), rng.uniform(-0.031, 0.031), 1.0]
        n = math.sqrt(sum(c * c for c in uv)) or 1.0
        up = [int(round(c / n * 2 ** 30)) for c in uv]
        if i < len(_EDGE_UP):                                # round 5: the assembly's bound tests
            up = list(_EDGE_UP[i])
        out.append((v, y, x, q, up, _yx2_cases[i]))
    return out


def _yx2():
    """Round 4 (engineer C2): the second (y2, x2) pair of each record -- dq_atan2_fast_ba's
    assembly (msp430/meas_msp430.S) at its folds, halvings (den >= 2^28) and the π/4 rotation
    boundary 5·num = 2·den (±1), and y2 as quat_rot_z_mul's angle (heading steps |a| < 2^24:
    the series; any int32: the halvings and doublings)."""
    rng = random.Random(20261218)
    m = -(2 ** 31)
    edge = [(0, 0), (m, m), (m, 0), (0, m), (2 ** 31 - 1, 2 ** 31 - 1), (-1, -1), (2 ** 28, 2 ** 28 - 1),
            (2 ** 28 - 1, 2 ** 28), (2, 5), (-2, 5), (5, 2), (2, -5), (-5, -2), (200000, 500000),
            (200001, 500000), (199999, 500000), (2 * 2 ** 28, 5 * 2 ** 28), (2 * 2 ** 28 + 3, 5 * 2 ** 28),
            (m, 2 ** 31 - 1), (1, 2 ** 31 - 1), (2 ** 31 - 1, 1), (3, 0), (0, -3)]
    out = list(edge)
    while len(out) < 260:
        kind = len(out) % 3
        if kind == 0:                                        # heading steps
            y, x = rng.randint(-(2 ** 24), 2 ** 24), rng.randint(-(2 ** 31), 2 ** 31 - 1)
        elif kind == 1:                                      # the rotation boundary
            den = rng.randint(5, 2 ** rng.randint(3, 31) - 1)
            num = min(den, max(0, (2 * den) // 5 + rng.randint(-1, 1)))
            a, b = (num, den) if rng.random() < 0.5 else (den, num)
            y, x = a * rng.choice([1, -1]), b * rng.choice([1, -1])
        else:
            e = rng.randint(0, 31)
            y, x = rng.randint(-(2 ** e), 2 ** e - 1), rng.randint(-(2 ** e), 2 ** e - 1)
        y, x = max(m, min(2 ** 31 - 1, y)), max(m, min(2 ** 31 - 1, x))
        out.append((y, x))
    return out


_yx2_cases = _yx2()


def _meas_record(v, y, x, q, up, yx2):
    words = []
    for w in list(v) + [y, x] + list(q) + list(up) + list(yx2):
        words += [w & 0xFFFF, (w >> 16) & 0xFFFF]
    return words


def _meas_expected(v, y, x, q, up, yx2):
    u, n = fx.vec3_norm16(v)
    ud, r = fx.vec3_dir(v)
    qt = FFI.new("int32_t[4]")
    th = FFI.new("int16_t[3]", [0, 0, 0])
    t = LIB.measure_tilt(q, up, qt, th)
    small = fx.measure_tilt_small(q, up)
    if t:                                                    # the 16-bit path: the Python model
        assert list(qt) == small and list(th) == fx.tilt_th16(up)
    uu, nu = fx.unit_n(v)
    return [n, *u, r, *ud, n, fx.atan2_fast_ba(y, x), fx.asin_ba(y), int(t), *qt, *th, nu, *uu,
            fx.atan2_fast_ba(*yx2), *fx.quat_rot_z_mul(yx2[0], q)]


def test_meas_chain_bit_exact_on_the_msp430(mcu_build):
    """dq_vec3_norm16 / dq_vec3_dir (every shift path: tiny, bl = 16..17 rounding right,
    saturation), dq_vec3_unit (unit_n's shift loops), dq_atan2_fast_ba, dq_asin_ba and measure_tilt (both paths) run in the simulated
    MSP430F1611 (mspdebug) give the Python models' values (measure_tilt's exact path: the
    host build's)."""
    from msp430_support import image, run_records
    cases = _meas_cases()
    got = run_records(image("meas_helpers"), [_meas_record(*c) for c in cases], MEAS_WORDS, 28,
                      info="meas helpers")
    bad = [(c, g, w) for c, g, w in zip(cases, got, (_meas_expected(*c) for c in cases)) if g != tuple(w)]
    assert bad == []
    # the cases reach the rare paths: zero, tiny (bl < 16), k < 0 (bl = 16, 17), saturation,
    # and both tilt paths
    bls = {max(abs(c) for c in cs[0]).bit_length() for cs in cases}
    assert {0, 1, 15, 16, 17, 32} <= bls
    assert 2 ** 31 - 1 in [g[0] for g in got]
    assert {0, 1} == {g[11] for g in got}
    # round 4: both sides of the rotation boundary, the halvings, both quat_rot_z_mul paths
    yx = [c[5] for c in cases]
    lo = [min(abs(a), abs(b)) for a, b in yx]
    hi = [max(abs(a), abs(b)) for a, b in yx]
    assert any(h >= 2 ** 28 for h in hi) and any(0 < h < 2 ** 28 for h in hi)
    assert any(5 * a > 2 * b for a, b in zip(lo, hi)) and any(0 < 5 * a <= 2 * b for a, b in zip(lo, hi))
    assert any(5 * a == 2 * b for a, b in zip(lo, hi) if a)
    assert any(abs(a) < 2 ** 24 for a, _ in yx) and any(abs(a) >= 2 ** 28 for a, _ in yx)


# ------------------------------------------- measure_quat's blend path on the MSP430 (round 7)
_MQ_HARNESS_C = r"""
#include "dipahrs/dipahrs.h"
void measure_quat(const dipahrs_state_t *st, const int32_t q_prior[4], const int32_t q_tilt[4],
                  int32_t dpsi_ba, int32_t k_q30, int32_t q_meas[4]);
static dipahrs_state_t h_st;
volatile int32_t h_qp[4], h_qt[4], h_dpsi, h_k, h_out[4];
volatile uint16_t h_kh;
void h_done(void) __attribute__((noinline));
void h_done(void) { __asm__ volatile(""); }
int main(void)
{
    for (;;) {
        int32_t qp[4], qt[4], out[4];
        unsigned i;
        for (i = 0; i < 4u; i++) { qp[i] = h_qp[i]; qt[i] = h_qt[i]; }
        h_st.settings.k_heading = h_kh != 0u;
        measure_quat(&h_st, qp, qt, h_dpsi, h_k, out);
        for (i = 0; i < 4u; i++) h_out[i] = out[i];
        h_done();
    }
}
"""


def _mq_model(k_heading, qp, qt, dpsi, k):
    """measure_quat from the host build's primitives: k_heading: R_z(k·δψ) ⊗ q_tilt; else the
    Eq. 20 blend k·q_f + (1 − k)·q⁻ (q_f = R_z(δψ) ⊗ q_tilt, sign-aligned with q⁻), normalised."""
    def q30(a, b):
        return fx.sat32((a * b + (1 << 29)) >> 30)

    def s32(v):
        v &= (1 << 32) - 1
        return v - (1 << 32) if v >> 31 else v

    def rotz(a, q):
        out = FFI.new("int32_t[4]")
        LIB.quat_rot_z_mul(a, list(q), out)
        return list(out)

    if k_heading:
        return rotz(dpsi if k == 1 << 30 else q30(dpsi, k), qt)
    qf = rotz(dpsi, qt)
    if sum(q30(a, b) for a, b in zip(qf, qp)) < 0:
        qf = [s32(-a) for a in qf]
    v = [s32(q30(k, a) + q30((1 << 30) - k, b)) for a, b in zip(qf, qp)]
    out = FFI.new("int32_t[4]")
    LIB.dq_quat_normalize(v, out)
    return list(out)


@pytest.mark.skipif(os.environ.get("DIPAHRS_CORE_VARIANT") == "ubsan",
                    reason="MSP430 code: run once, in the release pass")
def test_measure_quat_both_paths_bit_exact_on_the_msp430(mcu_build, tmp_path):  # noqa: F811
    """measure_quat (both k_heading paths; the blend's 48-bit sign accumulator, its negation and
    the word adds) in the cycle-counting ISS = the model built from the host build."""
    import struct
    import subprocess
    from msp430_support import ROOT
    from dipahrs.msp430iss import Iss

    f1 = ROOT / "build" / "mcu" / "msp430f1611"
    ld = ROOT / "firmware" / "ports" / "msp430" / "ld"
    (tmp_path / "h.c").write_text(_MQ_HARNESS_C)
    cc = ["clang", "--target=msp430", "-mmcu=msp430f1611", "-std=c99", "-Wall", "-Wextra", "-Werror",
          "-pedantic", "-ffreestanding", "-Os", "-ffunction-sections", "-fdata-sections",
          f"-I{ROOT / 'firmware' / 'core' / 'include'}", f"-I{ROOT / 'firmware' / 'ports' / 'msp430' / 'include'}",
          "-c", str(tmp_path / "h.c"), "-o", str(tmp_path / "h.o")]
    p = subprocess.run(cc, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    objs = [f1 / "core" / n for n in ("measure.o", "qmath.o", "tables.o")]
    objs += sorted((f1 / "rt").glob("*_msp430.o"))
    link = ["ld.lld", "-T", str(ld / "msp430f1611.ld"), "-L", str(ld), "--gc-sections", "-o",
            str(tmp_path / "h.elf"), str(f1 / "rt" / "crt0.o"), str(tmp_path / "h.o"),
            *map(str, objs), str(f1 / "libdqrt.a")]
    p = subprocess.run(link, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    iss = Iss(tmp_path / "h.elf")
    iss.run_until(["h_done"])
    rnd = random.Random(20261217)

    def unit(scale=1.0):
        v = [rnd.gauss(0, 1) for _ in range(4)]
        n = math.sqrt(sum(t * t for t in v))
        return [int(round(t / n * scale * (1 << 30))) for t in v]

    cases = []
    for it in range(160):
        qp = unit()
        qt = [-a for a in qp] if it % 5 == 0 else unit()
        dpsi = rnd.choice([0, 1 << 20, -(1 << 28), rnd.randrange(-(1 << 31), 1 << 31)])
        k = rnd.choice([1 << 30, 0, 1, (1 << 30) - 1, 1 << 29, rnd.randrange(0, (1 << 30) + 1)])
        cases.append((it % 4 == 0, qp, qt, dpsi, k))
    bad, negs = [], 0
    for kh, qp, qt, dpsi, k in cases:
        iss.write("h_kh", struct.pack("<H", int(kh)))
        iss.write("h_qp", struct.pack("<4i", *qp))
        iss.write("h_qt", struct.pack("<4i", *qt))
        iss.write("h_dpsi", struct.pack("<i", dpsi))
        iss.write("h_k", struct.pack("<i", k))
        iss.run_until(["h_done"])
        got = list(struct.unpack("<4i", iss.read("h_out", 16)))
        exp = _mq_model(kh, qp, qt, dpsi, k)
        if got != exp:
            bad.append(((kh, qp, qt, dpsi, k), got, exp))
        if not kh:
            out = FFI.new("int32_t[4]")
            LIB.quat_rot_z_mul(dpsi, qt, out)
            negs += sum(fx.sat32((a * b + (1 << 29)) >> 30) for a, b in zip(out, qp)) < 0
    assert bad == [], bad[:3]
    assert 0 < negs < sum(not c[0] for c in cases)      # both signs of the alignment reached
