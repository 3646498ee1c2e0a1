"""Fixed-point primitives of the C core: bit-exact against Python integer models
(dipahrs.fixedpoint), and within their documented error bounds of the exact functions."""
import math

import numpy as np
import pytest
from hypothesis import given, settings as hsettings, strategies as st

from dipahrs import fixedpoint as fx
from dipahrs.reference import rng as R

fw = pytest.importorskip("dipahrs.firmware")
FFI, LIB = fw.load()          # $DIPAHRS_CORE_VARIANT (release, or ubsan in test_core_build)

I32 = st.integers(-(2 ** 31), 2 ** 31 - 1)
I16 = st.integers(-(2 ** 15), 2 ** 15 - 1)
U32 = st.integers(0, 2 ** 32 - 1)
EDGE32 = st.sampled_from([-(2 ** 31), -(2 ** 31) + 1, -(2 ** 30), -1, 0, 1, 2 ** 30, 2 ** 31 - 1])


@given(st.one_of(I32, EDGE32), st.one_of(I32, EDGE32))
def test_q30_q31_products_round_half_up_and_saturate(a, b):
    assert LIB.t_mul_s32_s32_q30(a, b) == fx.sat32((a * b + 2 ** 29) >> 30)
    assert LIB.t_mul_s32_s32_q31(a, b) == fx.sat32((a * b + 2 ** 30) >> 31)


@given(st.one_of(I32, EDGE32), I16)
def test_q15_products(a, b):
    assert LIB.t_mul_s32_s16_q15(a, b) == fx.sat32((a * b + 2 ** 14) >> 15)


@given(I16, I16)
def test_q15_16bit_product_saturates(a, b):
    assert LIB.t_mul_s16_q15(a, b) == fx.mul_q15_16(a, b)


def test_q15_16bit_product_edge():
    assert LIB.t_mul_s16_q15(-32768, -32768) == 32767


@given(st.one_of(I32, EDGE32), st.one_of(I32, EDGE32), st.integers(1, 62))
def test_general_shift_product(a, b, n):
    assert LIB.t_mul_shr(a, b, n) == fx.mul_q(a, b, n)


@given(st.one_of(I32, EDGE32), st.integers(0, 31))
def test_arithmetic_shifts_floor_and_round(x, n):
    assert LIB.t_asr32(x, n) == x >> n
    if n >= 1:
        assert LIB.t_rshr32(x, n) == (x + (1 << (n - 1))) >> n


@given(st.one_of(I32, EDGE32), st.integers(-40, 40))
def test_signed_shift_saturates(x, s):
    assert LIB.t_shift32(x, s) == fx.shift(x, s)


I64 = st.integers(-(2 ** 63), 2 ** 63 - 1)
EDGE64 = st.sampled_from([-(2 ** 63), -(2 ** 32), -(2 ** 31) - 1, -(2 ** 31), -(2 ** 31) + 1, -1, 0, 1,
                          2 ** 31 - 1, 2 ** 31, 2 ** 32 - 1, 2 ** 32, 2 ** 47, 2 ** 63 - 1])


@given(st.one_of(I64, EDGE64, st.integers(-(2 ** 33), 2 ** 33)))
def test_sat32_clamps_int64(x):
    """dq_sat32 (word-wise fit test): the int64 clamped to int32."""
    assert LIB.t_sat32(x) == fx.sat32(x)


@given(st.lists(st.tuples(st.one_of(I32, EDGE32), st.one_of(I32, EDGE32)), min_size=0, max_size=4),
       st.integers(0, 15))
def test_sum_of_products_one_rounding(terms, neg):
    """dq_sum_q30 (rotations, quaternion products, dot products) vs its Python model; and
    within n·2^-14 LSB of the correctly rounded exact sum."""
    a = [x for x, _ in terms]
    b = [y for _, y in terms]
    got = LIB.t_sum_q30(FFI.new("int32_t[]", a or [0]), FFI.new("int32_t[]", b or [0]), len(a), neg)
    assert got == fx.sum_q30(a, b, neg)
    exact = sum(-x * y if (neg >> i) & 1 else x * y for i, (x, y) in enumerate(terms))
    r = fx.sat32((exact + 2 ** 29) >> 30)
    if -(2 ** 31) < r < 2 ** 31 - 1:
        assert abs(got - r) <= 1
        lo, hi = fx.sat32((exact - len(a) * 2 ** 16 + 2 ** 29) >> 30), fx.sat32((exact + 2 ** 29) >> 30)
        assert lo <= got <= hi


def test_sum_of_products_saturates():
    big = [-(2 ** 31)] * 4
    assert LIB.t_sum_q30(FFI.new("int32_t[]", big), FFI.new("int32_t[]", big), 4, 0) == 2 ** 31 - 1
    assert LIB.t_sum_q30(FFI.new("int32_t[]", big), FFI.new("int32_t[]", big), 4, 15) == -(2 ** 31)
    assert LIB.t_sum_q30(FFI.new("int32_t[]", [2 ** 30] * 3), FFI.new("int32_t[]", [2 ** 30] * 3), 3, 2) == 2 ** 30


@given(U32)
def test_bitlen(x):
    assert LIB.dq_bitlen32(x) == x.bit_length()


@given(U32, U32)
def test_udiv32(n, d):
    assert LIB.dq_udiv32(n, d) == (n // d if d else 2 ** 32 - 1)


@given(st.integers(0, 2 ** 64 - 1), st.integers(1, 2 ** 32 - 1))
def test_udiv64(n, d):
    assert LIB.dq_udiv64_32(n, d) == n // d


@given(st.integers(-(2 ** 62), 2 ** 62), st.integers(1, 2 ** 32 - 1))
def test_sdiv64_round_half_away(n, d):
    q = (abs(n) + d // 2) // d
    assert LIB.dq_sdiv64_32_round(n, d) == (-q if n < 0 else q)


@given(st.integers(0, 2 ** 64 - 1))
def test_isqrt64(x):
    assert LIB.dq_isqrt64(x) == math.isqrt(x)


@given(st.integers(2 ** 28, 2 ** 30 - 1))
def test_invsqrt_q30_bit_exact_and_bound(x):
    z = LIB.dq_invsqrt_q30(x)
    assert z == fx.invsqrt_q30(x)
    exact = 2 ** 30 / (2 * math.sqrt(x / 2 ** 30))
    assert abs(z - exact) <= 4                  # documented: 4 LSB


@given(st.integers(2 ** 14, 2 ** 16 - 1))
def test_invsqrt_u16_bit_exact_and_bound(m):
    z = LIB.dq_invsqrt_u16(m)
    assert z == fx.invsqrt_u16(m)
    exact = 2 ** 15 / (2 * math.sqrt(m / 2 ** 16))
    assert abs(z - exact) / exact < 8e-5        # documented relative bound


def _arr(v, n):
    return FFI.new(f"int32_t[{n}]", list(v))


@given(st.lists(st.one_of(I32, st.integers(-1000, 1000)), min_size=3, max_size=3))
def test_vec3_unit_bit_exact_and_direction(v):
    u = FFI.new("int32_t[3]")
    n = LIB.dq_vec3_unit(_arr(v, 3), u)
    mu, mn = fx.unit_n(v)
    assert (n, list(u)) == (mn, mu)
    if any(v):
        exact = math.sqrt(sum(float(x) ** 2 for x in v))
        assert abs(n - min(exact, 2 ** 31 - 1)) <= max(2.0, 8e-9 * exact)     # saturates at INT32_MAX
        assert abs(math.sqrt(sum(float(x) ** 2 for x in u)) / 2 ** 30 - 1) < 1e-8


@given(st.lists(I32, min_size=4, max_size=4))
def test_quat_normalize_bit_exact_and_unit(q):
    out = FFI.new("int32_t[4]")
    LIB.dq_quat_normalize(_arr(q, 4), out)
    mu, _ = fx.unit_n(q)
    if not any(q):
        mu = [2 ** 30, 0, 0, 0]
    assert list(out) == mu
    assert abs(math.sqrt(sum(float(x) ** 2 for x in out)) / 2 ** 30 - 1) < 1e-8


@given(I32, I32)
def test_atan2_bit_exact_and_error_bound(y, x):
    a = LIB.dq_atan2_ba(y, x)
    assert a == fx.atan2_ba(y, x)
    if x or y:
        d = a * math.pi / 2 ** 31 - math.atan2(y, x)
        d = (d + math.pi) % (2 * math.pi) - math.pi
        assert abs(d) < 3e-8                     # documented: 3e-8 rad


@given(st.integers(-(2 ** 30), 2 ** 30))
def test_asin_bit_exact_and_error_bound(s):
    a = LIB.dq_asin_ba(s)
    assert a == fx.asin_ba(s)
    # 8e-5 (was 3e-6, 1e-7): dq_asin_ba's root is 16-bit (engineer G) and its last step the fast
    # atan2 (engineer C); calibration dip_ref and runtime dip share it (cancelling in dip_dev);
    # 8e-5 rad = 0.005° against the 2° dip noise floor
    assert abs(a * math.pi / 2 ** 31 - math.asin(s / 2 ** 30)) < 8e-5


@given(I32)
def test_sincos_bit_exact_and_error_bound(a):
    c = FFI.new("int32_t *")
    s = FFI.new("int32_t *")
    LIB.dq_sincos_ba(a, c, s)
    assert (c[0], s[0]) == fx.sincos_ba(a)
    ang = a * math.pi / 2 ** 31
    assert abs(c[0] / 2 ** 30 - math.cos(ang)) < 4e-9
    assert abs(s[0] / 2 ** 30 - math.sin(ang)) < 4e-9


@given(st.integers(1, 2 ** 32 - 1))
def test_xorshift_and_gauss_match_reference_spec(x):
    y = LIB.dq_xorshift32(x)
    assert y == R.xorshift32_py(x)
    lane = FFI.new("uint32_t *", x)
    g = LIB.dq_gauss(lane)
    assert lane[0] == y and g == R.gauss_int_py(y)
    assert -510 <= g <= 510


@given(st.integers(1, 2 ** 32 - 1), st.integers(1, 32))
def test_lane_seeding_matches_reference(seed, n):
    lanes = FFI.new(f"uint32_t[{n}]")
    LIB.dq_seed_lanes(lanes, seed, n)
    assert list(lanes) == [int(v) for v in R.seed_lanes(seed, n)]


def test_gaussian_stream_statistics():
    # one lane, 200k draws: mean 0, σ = √21845 (Irwin–Hall of four bytes)
    lane = FFI.new("uint32_t *", 12345)
    g = np.array([LIB.dq_gauss(lane) for _ in range(200_000)], float)
    assert abs(g.mean()) < 1.5
    assert abs(g.std() - R.GAUSS_SIGMA) < 1.0
