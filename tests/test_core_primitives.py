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


# ---- set-up flash, round 6 (engineer B, wip/fset): the MSP430-only forms ------------------
# dq_floor_shr64, dq_asl32_sat (dq_shift32), dq_bitlen32, dq_mul_s32_s32_shr, dq_isqrt64 and
# dq__shsub32 (dq_udiv32 / dq_udiv64_32) have their own code on the MSP430 (qmath.h / qmath.c
# #if __MSP430__), and dq_mul_s32_s32_q31 / dq_mul_s32_s16_q15 are shared aliases there: the
# F1611 core objects, linked into a small harness and run on the cycle-counting ISS, against
# Python integers (seeded cases and edges; the host build above covers the portable C).

_HARNESS_C = r"""
#include "dipahrs/qmath.h"
volatile uint16_t h_op, h_n;
volatile int32_t h_a, h_b, h_q[4], h_r[9];
volatile int64_t h_x, h_r64;
volatile uint16_t h_w[256];
void h_done(void) __attribute__((noinline));
void h_done(void) { __asm__ volatile(""); }
int main(void)
{
    for (;;) {
        unsigned op = h_op, i;
        int32_t q[4], r[9];
        if (op == 0) h_r64 = dq_floor_shr64(h_x, h_n);
        else if (op == 1) h_r[0] = dq_asl32_sat(h_a, h_n);
        else if (op == 2) h_r[0] = dq_shift32(h_a, (int)(int16_t)h_n);
        else if (op == 3) h_r[0] = (int32_t)dq_bitlen32((uint32_t)h_a);
        else if (op == 4) {
            for (i = 0; i < 4u; i++) q[i] = h_q[i];
            dq_rotmat(q, r);
            for (i = 0; i < 9u; i++) h_r[i] = r[i];
        }
        else if (op == 5) h_r[0] = dq_mul_s32_s32_shr(h_a, h_b, h_n);
        else if (op == 6) h_r[0] = dq_mul_s32_s32_q31(h_a, h_b);
        else if (op == 7) h_r[0] = dq_mul_s32_s16_q15(h_a, (int16_t)h_b);
        else if (op == 8) h_r[0] = (int32_t)dq_udiv32((uint32_t)h_a, (uint32_t)h_b);
        else if (op == 9) h_r64 = (int64_t)dq_udiv64_32((uint64_t)h_x, (uint32_t)h_b);
        else if (op == 10) h_r64 = dq_sdiv64_32_round(h_x, (uint32_t)h_b);
        else if (op == 11) h_r[0] = (int32_t)dq_isqrt64((uint64_t)h_x);
        else if (op == 14) {
            int32_t b4[4];
            for (i = 0; i < 4u; i++) { q[i] = h_q[i]; b4[i] = h_r[4 + i]; }
            dq_quat_mul_conj(q, b4, r);
            for (i = 0; i < 4u; i++) h_r[i] = r[i];
        }
        else if (op == 13) {
            for (i = 0; i < 4u; i++) q[i] = h_q[i];
            dq_quat_normalize(q, r);
            for (i = 0; i < 4u; i++) h_r[i] = r[i];
        }
        else if (op == 12) {
            for (i = 0; i < 256u; i++) h_w[i] = dq_invsqrt_u16((uint16_t)((uint16_t)h_a + i));
        }
        h_done();
    }
}
"""


import os  # noqa: E402
import random  # noqa: E402
import struct  # noqa: E402
import subprocess  # noqa: E402

from msp430_support import ROOT, mcu_build  # noqa: E402,F401  (fixture)


@pytest.mark.skipif(os.environ.get("DIPAHRS_CORE_VARIANT") == "ubsan",
                    reason="MSP430 code: run once, in the release pass")
def test_msp430_setup_helpers_bit_exact(mcu_build, tmp_path):  # noqa: F811
    from dipahrs.msp430iss import Iss

    f1 = ROOT / "build" / "mcu" / "msp430f1611"
    ld = ROOT / "firmware" / "ports" / "msp430" / "ld"
    (tmp_path / "h.c").write_text(_HARNESS_C)
    cc = ["clang", "--target=msp430", "-mmcu=msp430f1611", "-std=c99", "-Wall", "-Wextra", "-Werror",
          "-pedantic", "-ffreestanding", "-Os", "-fno-inline", "-ffunction-sections", "-fdata-sections",
          f"-I{ROOT / 'firmware' / 'core' / 'include'}", f"-I{ROOT / 'firmware' / 'ports' / 'msp430' / 'include'}",
          "-c", str(tmp_path / "h.c"), "-o", str(tmp_path / "h.o")]
    p = subprocess.run(cc, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    link = ["ld.lld", "-T", str(ld / "msp430f1611.ld"), "-L", str(ld), "--gc-sections", "-o",
            str(tmp_path / "h.elf"), str(f1 / "rt" / "crt0.o"), str(tmp_path / "h.o"),
            str(f1 / "core" / "qmath.o"), str(f1 / "core" / "tables.o"), str(f1 / "libdqrt.a")]
    p = subprocess.run(link, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    iss = Iss(tmp_path / "h.elf")
    iss.run_until(["h_done"])
    M32, M64 = (1 << 32) - 1, (1 << 64) - 1

    def s32(v):
        v &= M32
        return v - (1 << 32) if v >> 31 else v

    def s64(v):
        v &= M64
        return v - (1 << 64) if v >> 63 else v

    def rhu(p, n):
        return (p + (1 << (n - 1))) >> n

    def call(op, a=0, b=0, n=0, x=0, q=(0, 0, 0, 0)):
        iss.write("h_op", struct.pack("<H", op))
        iss.write("h_n", struct.pack("<H", n & 0xFFFF))
        iss.write("h_a", struct.pack("<i", a))
        iss.write("h_b", struct.pack("<i", b))
        iss.write("h_x", struct.pack("<q", x))
        iss.write("h_q", struct.pack("<4i", *q))
        iss.run_until(["h_done"])
        if op in (0, 9, 10):
            return struct.unpack("<q", iss.read("h_r64", 8))[0]
        if op == 4:
            return list(struct.unpack("<9i", iss.read("h_r", 36)))
        if op in (13, 14):
            return list(struct.unpack("<4i", iss.read("h_r", 16)))
        return struct.unpack("<i", iss.read("h_r", 4))[0]

    def rotmat(q):
        P = {(i, j): fx.sat32(rhu(q[i] * q[j], 30)) for i in range(4) for j in range(i, 4)}
        xx, yy, zz, xy, xz, yz = P[1, 1], P[2, 2], P[3, 3], P[1, 2], P[1, 3], P[2, 3]
        wx, wy, wz, one = P[0, 1], P[0, 2], P[0, 3], 1 << 30
        return [s32(v) for v in (one - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy), 2 * (xy + wz),
                                 one - 2 * (xx + zz), 2 * (yz - wx), 2 * (xz - wy), 2 * (yz + wx),
                                 one - 2 * (xx + yy))]

    rnd = random.Random(20261217)

    def r32():
        k = rnd.randrange(33)
        v = rnd.getrandbits(k) if k else 0
        return s32(-v if rnd.random() < 0.5 else v)

    def r64():
        k = rnd.randrange(65)
        v = rnd.getrandbits(k) if k else 0
        return max(-(1 << 63), min((1 << 63) - 1, -v if rnd.random() < 0.5 else v))

    E = [0, 1, -1, 2, -2, 3, 1 << 30, -(1 << 30), (1 << 31) - 1, -(1 << 31), 0x7FFF, 0x8000, -0x8000,
         0xFFFF, 0x10000, -0x10001, 1125899907]
    bad = []

    def check(what, got, exp):
        if got != exp:
            bad.append((what, got, exp))

    for a in E:
        for b in E:
            for n in (1, 2, 15, 16, 17, 24, 29, 31, 32, 33, 48, 62):
                check(("shr", a, b, n), call(5, a=a, b=b, n=n), fx.sat32(rhu(a * b, n)))
        for n in (0, 1, 2, 30, 31, 32, 40):
            check(("asl32", a, n), call(1, a=a, n=n), fx.sat32(a << n))
        check(("bitlen", a), call(3, a=a), (a & M32).bit_length())
    for x in (0, 1, -1, (1 << 63) - 1, -(1 << 63) + 1, -(1 << 63), 1 << 62, -(1 << 62), 12345678901234, -12345678901234):
        for d in (1, 3, 180, 1 << 23, (1 << 32) - 1):
            mag = (abs(x) + (d >> 1)) // d
            check(("sdiv64", x, d), call(10, x=x, b=s32(d)), s64(-mag if x < 0 else mag))
        for n in (0, 1, 31, 32, 33, 62):
            check(("floor_shr64", x, n), call(0, x=x, n=n), x >> n)
    # dq_quat_normalize's MSP430 word form (round 7) = the host build's portable C: near-unit
    # quaternions at |q| ~ 1, 1/2, 1/4 (k = 0, 1, 2) across the window's edges
    # |q|^2 = 2^30 -/+ 65535, the general path, zero
    def host_normalize(q):
        out = FFI.new("int32_t[4]")
        LIB.dq_quat_normalize(_arr(q, 4), out)
        return list(out)

    nq = [[0, 0, 0, 0], [1 << 30, 0, 0, 0], [0, 0, 0, -(1 << 30)], [1 << 29, 0, 0, 0], [1 << 28, 0, 0, 0],
          [(1 << 30) - 1, 0, 0, 0], [-(1 << 31), 0, 0, 0], [(1 << 31) - 1] * 4, [3, -4, 0, 0]]
    for sh in (0, 1, 2):
        for _ in range(40):
            v = [rnd.gauss(0, 1) for _ in range(4)]
            nv = math.sqrt(sum(t * t for t in v))
            eps = rnd.choice([0.0, 3e-5, -3e-5, 6.1e-5, -6.1e-5, 1e-4, -1e-4, rnd.uniform(-2e-4, 2e-4)])
            nq.append([int(round(t / nv * (1 + eps) * (1 << (30 - sh)))) for t in v])
    for q in nq:
        check(("normalize", tuple(q)), call(13, q=q), host_normalize(q))
    # dq_quat_mul_conj's saturated negations (round 7: one dq__neg32w loop) = dq_quat_mul of the
    # host build with b* (INT32_MIN -> INT32_MAX)
    def host_mul(a, b):
        out = FFI.new("int32_t[4]")
        LIB.dq_quat_mul(_arr(a, 4), _arr(b, 4), out)
        return list(out)

    for it in range(60):
        a = [rnd.choice([r32() >> 1, -(1 << 31), (1 << 31) - 1, 0]) if it % 3 == 0 else r32() >> 1 for _ in range(4)]
        b = [rnd.choice([-(1 << 31), (1 << 31) - 1, -(1 << 30), 1, -1, 0, r32() >> 1]) for _ in range(4)]
        iss.write("h_r", struct.pack("<8i", 0, 0, 0, 0, *b))
        bc = [b[0]] + [(1 << 31) - 1 if v == -(1 << 31) else -v for v in b[1:]]
        check(("quat_mul_conj", tuple(a), tuple(b)), call(14, q=a), host_mul(a, bc))
    # dq_invsqrt_u16's MSP430 word form (round 7: ADD/ADC and RLA/RLC roundings) = the model, every m
    for m0 in range(1 << 14, 1 << 16, 256):
        iss.write("h_op", struct.pack("<H", 12))
        iss.write("h_a", struct.pack("<i", m0))
        iss.run_until(["h_done"])
        got = struct.unpack("<256H", iss.read("h_w", 512))
        exp = tuple(fx.invsqrt_u16(m) for m in range(m0, m0 + 256))
        check(("invsqrt_u16", m0), got, exp)
    for ux in [(1 << 64) - 1, (1 << 64) - 2, 1 << 63, (1 << 62) - 1, 1 << 32, (1 << 32) - 1] + list(range(20)):
        check(("isqrt", ux), call(11, x=s64(ux)) & M32, math.isqrt(ux))
    for it in range(250):
        a, b, x = r32(), r32(), r64()
        n = rnd.randrange(1, 63)
        check(("shr", a, b, n), call(5, a=a, b=b, n=n), fx.sat32(rhu(a * b, n)))
        check(("q31", a, b), call(6, a=a, b=b), fx.sat32(rhu(a * b, 31)))
        b16 = s32(b) & 0xFFFF
        b16 -= 65536 if b16 >= 32768 else 0
        check(("q15", a, b16), call(7, a=a, b=b16), fx.sat32(rhu(a * b16, 15)))
        s = rnd.randrange(-40, 40)
        check(("shift32", a, s), call(2, a=a, n=s), fx.sat32(a << s) if s >= 0 else (0 if s < -31 else rhu(a, -s)))
        n = rnd.randrange(63)
        check(("floor_shr64", x, n), call(0, x=x, n=n), x >> n)
        d = (r32() & M32) or 1
        num = rnd.getrandbits(rnd.randrange(1, 33))
        check(("udiv32", num, d), call(8, a=s32(num), b=s32(d)) & M32, num // d)
        check(("udiv64", x, d), call(9, x=x, b=s32(d)) & M64, (x & M64) // d)
        mag = (abs(x) + (d >> 1)) // d
        check(("sdiv64", x, d), call(10, x=x, b=s32(d)), s64(-mag if x < 0 else mag))
        check(("isqrt", x), call(11, x=x) & M32, math.isqrt(x & M64))
        v = [rnd.gauss(0, 1) for _ in range(4)]
        nv = math.sqrt(sum(t * t for t in v))
        q = [int(round(t / nv * (1 << 30))) for t in v] if it % 2 else [r32() >> 1 for _ in range(4)]
        check(("rotmat", tuple(q)), call(4, q=q), rotmat(q))
    assert not bad, bad[:5]
