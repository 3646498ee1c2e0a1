"""Rotation primitives (engineer B: dipahrs/qmath.h's 'rotations' block and the rewritten
dq_rotmat / quat_sums): bit-exact against Python integer models (dipahrs.fixedpoint, or the
former int64 formula) and within stated error bounds of the exact (float) functions."""
import numpy as np
import pytest
from hypothesis import given, strategies as st

from dipahrs import fixedpoint as fx

fw = pytest.importorskip("dipahrs.firmware")
FFI, LIB = fw.load()

I32 = st.integers(-(2 ** 31), 2 ** 31 - 1)
EDGE32 = st.sampled_from([-(2 ** 31), -(2 ** 31) + 1, -(2 ** 30) - 2 ** 14 - 1, -(2 ** 30) - 2 ** 14,
                          -(2 ** 30), -16385, -16384, -1, 0, 1, 16383, 16384, 2 ** 30 - 2 ** 14 - 1,
                          2 ** 30 - 2 ** 14, 2 ** 30, 2 ** 31 - 1])


def _i32(v):
    return FFI.new("int32_t[]", list(v))


def _unit(vals):
    q = np.array(vals, float)
    n = np.linalg.norm(q)
    if n < 1e-3:
        q, n = np.eye(len(vals))[0], 1.0
    return [int(round(x / n * 2 ** 30)) for x in q]


QUAT = st.lists(st.floats(-1, 1), min_size=4, max_size=4).map(_unit)
UVEC = st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(_unit)
AXES = st.sampled_from([[2 ** 30, 0, 0, 0], [0, 2 ** 30, 0, 0], [0, 0, 2 ** 30, 0], [0, 0, 0, 2 ** 30],
                        [-(2 ** 30), 0, 0, 0], [759250125, 759250125, 0, 0], [0, 0, -759250125, 759250125]])


def _rot_float(q):
    w, x, y, z = (v / 2 ** 30 for v in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _rotmat_int64_model(q):
    """The former dq_rotmat: Q30 products, the entries in int64, saturated to int32."""
    m = lambda a, b: fx.mul_q(a, b, 30)      # noqa: E731
    w, x, y, z = q
    xx, yy, zz, xy, xz, yz = m(x, x), m(y, y), m(z, z), m(x, y), m(x, z), m(y, z)
    wx, wy, wz = m(w, x), m(w, y), m(w, z)
    one = 1 << 30
    return [fx.sat32(v) for v in (one - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
                                  2 * (xy + wz), one - 2 * (xx + zz), 2 * (yz - wx),
                                  2 * (xz - wy), 2 * (yz + wx), one - 2 * (xx + yy))]


@given(st.one_of(QUAT, AXES))
def test_rotmat_uint32_rewrite_is_bit_identical_for_unit_quaternions(q):
    """dq_rotmat computes its entries modulo 2^32 instead of int64 + saturation: for |q|² < 1.5
    no entry leaves int32, so the bits are those of the former formula."""
    r = FFI.new("int32_t[9]")
    LIB.dq_rotmat(_i32(q), r)
    assert list(r) == _rotmat_int64_model(q)
    assert np.abs(np.array(list(r), float).reshape(3, 3) / 2 ** 30 - _rot_float(q)).max() < 1e-8


@given(st.one_of(QUAT, AXES), st.one_of(QUAT, AXES))
def test_quaternion_products_bit_exact(a, b):
    """quat_sums' loop form: the same four one-rounding sums as before (dq_sum_q30 model)."""
    out = FFI.new("int32_t[4]")
    LIB.dq_quat_mul(_i32(a), _i32(b), out)
    want = [fx.sum_q30(a, b, 0x0E),
            fx.sum_q30(a, [b[1], b[0], b[3], b[2]], 0x08),
            fx.sum_q30(a, [b[2], b[3], b[0], b[1]], 0x02),
            fx.sum_q30(a, [b[3], b[2], b[1], b[0]], 0x04)]
    assert list(out) == want


@given(st.one_of(QUAT, AXES), st.lists(st.one_of(I32, EDGE32), min_size=3, max_size=3))
def test_rotate_and_rotate_t_bit_exact(q, v):
    r = FFI.new("int32_t[9]")
    out = FFI.new("int32_t[3]")
    LIB.dq_rotmat(_i32(q), r)
    rr = list(r)
    LIB.dq_rotate(r, _i32(v), out)
    assert list(out) == [fx.sum_q30(rr[3 * i:3 * i + 3], v) for i in range(3)]
    LIB.dq_rotate_t(r, _i32(v), out)
    assert list(out) == [fx.sum_q30([rr[i], rr[3 + i], rr[6 + i]], v) for i in range(3)]


def test_gyro_only_propagation_keeps_unit_norm():
    """Gyro-only dead reckoning feeds q⁻ back as the state, so the propagation's own
    normalisation (no step for | |q|² − 1 | <= 16 LSB, one Newton step above) is all that holds
    |q| = 1: 200,000 samples of seeded random rates (up to ±1,000 counts = ±1 rad/s, some at
    ±30,000 counts to take the Newton / full paths) stay within 1e-8 of unit norm."""
    from dipahrs.reference import Settings
    rng = np.random.default_rng(20261217)
    n = 200_000
    g = rng.integers(-1000, 1001, (n, 3)).astype(np.int16)
    fast = rng.random(n) < 0.01
    g[fast] = rng.integers(-30000, 30001, (int(fast.sum()), 3)).astype(np.int16)
    a = np.tile(np.array([0, 0, 9810], np.int16), (n, 1))
    m = np.tile(np.array([0, 10000, -20000], np.int16), (n, 1))
    cal = fw.CCalibration((0, 0, 0), (1000 * 65536,) * 3, (16384, 0, 0, 0, 16384, 0, 0, 0, 16384))
    calm = fw.CCalibration((0, 0, 0), (500 * 65536,) * 3, (16384, 0, 0, 0, 16384, 0, 0, 0, 16384))
    g[:1100] = 0                                      # rest calibration (default 5 s at 200 Hz)
    core = fw.Core(Settings(), "gyro", calibration={"gyr": cal, "acc": cal, "mag": calm})
    out = core.run_counts(g, a, m, np.full(n, 5000, np.uint32))
    live = ~out.calibrating
    assert live.sum() >= n - 1100
    norm = np.linalg.norm(out.q[live], axis=1)
    assert np.abs(norm - 1).max() < 1e-8, np.abs(norm - 1).max()


# ---- round 3 (wip/rot3): Q15 matrices and 16-bit rotations -------------------------------------
import random  # noqa: E402

from msp430_support import mcu_build  # noqa: E402,F401  (the session build of the MSP430 images)

VEC = st.lists(st.integers(-(2 ** 29) + 1, 2 ** 29 - 1), min_size=3, max_size=3)   # ±VEC_LIMIT
VEC_EDGE = st.lists(st.sampled_from([0, 1, -1, 2 ** 14, 2 ** 15 - 1, 2 ** 15, -(2 ** 15), -(2 ** 15) - 1,
                                     2 ** 16 - 1, 2 ** 29 - 1, -(2 ** 29) + 1, 2 ** 30 - 1, -(2 ** 30) + 1,
                                     2 ** 22 + 2 ** 7 - 1, -(2 ** 22) - 2 ** 7]),
                    min_size=3, max_size=3)
M16 = st.lists(st.integers(-32768, 32767), min_size=9, max_size=9)
# unit quaternions whose Q15 rounding saturates (w = ±1 exactly, ±1 entries)
Q_EDGE = st.sampled_from([[2 ** 30, 0, 0, 0], [-(2 ** 30), 0, 0, 0], [2 ** 30 - 2 ** 14, 0, 0, 0],
                          [2 ** 30 - 2 ** 14 - 1, 0, 0, 0], [0, 0, 0, 2 ** 30], [0, 2 ** 30, 0, 0],
                          [759250125, 0, 0, -759250125], [759250125, 0, 0, 759250125],
                          [2 ** 29, 2 ** 29, 2 ** 29, 2 ** 29], [-(2 ** 29), 2 ** 29, -(2 ** 29), 2 ** 29]])


def _i16(v):
    return FFI.new("int16_t[]", list(v))


@given(st.one_of(QUAT, AXES, Q_EDGE))
def test_rotmat14_bit_exact_and_within_1_25_lsb(q):
    """dq_rotmat14 = the Python model; every entry within 1.25·2^-13 of the exact R(q): the Q14
    rounding (2^-15) plus q's Q15 rounding (<= 2^-14, 2^-13 when a component saturates at 32767:
    (1 − 2^-15)²)."""
    r = FFI.new("int16_t[9]")
    LIB.dq_rotmat14(_i32(q), r)
    assert list(r) == fx.rotmat14(q)
    assert np.abs(np.array(list(r), float).reshape(3, 3) / 2 ** 14 - _rot_float(q)).max() <= 1.25 * 2 ** -13


VEC29 = st.one_of(VEC, VEC_EDGE.map(lambda v: [max(-(2 ** 29) + 1, min(2 ** 29 - 1, x)) for x in v]))


@given(st.one_of(QUAT, AXES, Q_EDGE), VEC29)
def test_rot16_bit_exact_and_close_to_exact_rotation(q, v):
    """dq_rot16 with a dq_rotmat14 matrix: the model's values, within 2^-12 of max|v| of R(q)·v."""
    r = FFI.new("int16_t[9]")
    out = FFI.new("int32_t[3]")
    LIB.dq_rotmat14(_i32(q), r)
    LIB.dq_rot16(r, 14, _i32(v), out)
    assert list(out) == fx.rot16(list(r), v, 14)
    exact = _rot_float(q) @ np.array(v, float)
    assert np.abs(np.array(list(out), float) - exact).max() <= 2 ** -12 * max(abs(x) for x in v) + 1


CTL = st.one_of(st.integers(14, 30), st.integers(14, 30).map(lambda q: q | 0x100))


@given(M16, st.one_of(VEC, VEC_EDGE), CTL)
def test_rot16_bit_exact_any_matrix(m, v, ctl):
    """Any int16 matrix, any q in 14..30 with and without adding v, vectors in and beyond
    ±2^29 (sums modulo 2^32 as the MSP430's MACS): the model's values, and out may alias v."""
    out = FFI.new("int32_t[3]")
    LIB.dq_rot16(_i16(m), ctl, _i32(v), out)
    assert list(out) == fx.rot16(m, v, ctl)
    vv = _i32(v)
    LIB.dq_rot16(_i16(m), ctl, vv, vv)
    assert list(vv) == fx.rot16(m, v, ctl)


def test_rot16_is_the_exact_rounded_product():
    """For rotation-sized matrices: floor((Σ M_ij·v_j + 2^(q−1)) / 2^q) exactly for |v_i| < 2^29
    (q = 14..30, with and without v added), and of floor(v / 2), doubled, beyond."""
    rng = random.Random(7)
    lim = 2 ** 29
    for k in range(600):
        q = 14 + k % 17
        m = [rng.randrange(-16386, 16387) for _ in range(9)]
        big = k % 4 == 3
        v = [rng.choice([lim - 1, -lim, rng.randrange(-lim, lim)]) for _ in range(3)]
        if big:
            v[k % 3] = rng.choice([lim, -lim - 1, 2 ** 30 - 1, -(2 ** 30) + 1])
        vv = [x >> 1 for x in v] if big else v
        want = [((sum(m[3 * i + j] * vv[j] for j in range(3)) + 2 ** (q - 1)) >> q) << (1 if big else 0)
                for i in range(3)]
        add = 0x100 if k % 2 else 0
        if add:
            want = [fx._wrap32(a + b) for a, b in zip(v, want)]     # the sum modulo 2^32
        assert fx.rot16(m, v, q | add) == want
        out = FFI.new("int32_t[3]")
        LIB.dq_rot16(_i16(m), q | add, _i32(v), out)
        assert list(out) == want


def _step(qm, step, rng):
    """q⁺ for q⁻: q⁻ plus a small posterior step of size ~step (Q30), renormalised or not."""
    qp = [x + int(rng.gauss(0, step)) for x in qm]
    if rng.random() < 0.5:
        n = sum(float(x) ** 2 for x in qp) ** 0.5 / 2 ** 30
        qp = [int(round(x / n)) for x in qp]
    return qp


def _rot_cases():
    rng = random.Random(20261218)
    out = []
    edge_q = [[2 ** 30, 0, 0, 0], [-(2 ** 30), 0, 0, 0], [2 ** 30 - 2 ** 14, 0, 0, 0], [0, 0, 0, 2 ** 30],
              [759250125, 0, 0, -759250125], [-(2 ** 29), 2 ** 29, -(2 ** 29), 2 ** 29]]
    edge_v = [0, 1, -1, 2 ** 15 - 1, 2 ** 15, -(2 ** 15), -(2 ** 15) - 1, 2 ** 16 - 1, 2 ** 29 - 1,
              -(2 ** 29) + 1, 2 ** 29, -(2 ** 29), -(2 ** 29) - 1, 2 ** 30 - 1, -(2 ** 30) + 1]
    edge_m = [-32768, 32767, 0, 1, -1, 23170, -23170]
    edge_d = [0, 1, -1, 2 ** 14 - 1, 2 ** 14, -(2 ** 14), 2 ** 22 - 1, -(2 ** 22) + 1, 2 ** 22, -(2 ** 22)]
    for k in range(480):
        if k < 80:
            q = rng.choice(edge_q)
        else:
            x = [rng.gauss(0, 1) for _ in range(4)]
            n = sum(t * t for t in x) ** 0.5
            q = [int(round(t / n * 2 ** 30)) for t in x]
        if k % 3 == 0:
            v = [rng.choice(edge_v) for _ in range(3)]
        else:
            e = rng.randrange(0, 30)
            v = [rng.randrange(-(2 ** e), 2 ** e + 1) for _ in range(3)]
        if k % 2 == 0:
            m = fx.rotmat14(q)
        elif k % 4 == 1:
            m = [rng.choice(edge_m) for _ in range(9)]
        else:
            m = [rng.randrange(-32768, 32768) for _ in range(9)]
        ctl = 14 if k % 3 == 0 else rng.randrange(14, 31) | (0x100 if rng.random() < 0.5 else 0)
        if k % 5 == 0:
            p = [x + rng.choice(edge_d) for x in q]
        else:
            p = _step(q, 2.0 ** rng.randrange(0, 23), rng)
        lc, le = fx.lpc16(p, q)
        if le is not None and k % 2 == 1:
            m, ctl = le, lc                 # the pair lp_follow uses
        out.append((q, v, m, ctl, p))
    return out


ROT_CASES = _rot_cases()
ROT_WORDS = 32


def _rot_record(q, v, m, ctl, p):
    words = []
    for x in list(q) + list(v):
        words += [x & 0xFFFF, (x >> 16) & 0xFFFF]
    words += [x & 0xFFFF for x in m] + [ctl]
    for x in p:
        words += [x & 0xFFFF, (x >> 16) & 0xFFFF]
    return words


def _rot_decode(rec: bytes):
    r16 = [int.from_bytes(rec[2 * i:2 * i + 2], "little", signed=True) for i in range(9)]
    r32 = [int.from_bytes(rec[18 + 4 * i:22 + 4 * i], "little", signed=True) for i in range(6)]
    lc = [int.from_bytes(rec[42:44], "little")]
    e = [int.from_bytes(rec[44 + 2 * i:46 + 2 * i], "little", signed=True) for i in range(9)]
    return r16 + r32 + lc + (e if lc[0] not in (0, 0xFFFF) else [None] * 9)   # e unspecified then


def _rot_expected(q, v, m, ctl, p):
    o = fx.rot16(m, v, ctl)
    lc, le = fx.lpc16(p, q)
    return fx.rotmat14(q) + o + o + [lc] + (le if le is not None else [None] * 9)


def test_rot_cases_reach_every_lpc16_outcome():
    outcomes = {fx.lpc16(p, q)[0] for q, _, _, _, p in ROT_CASES}
    assert 0 in outcomes and 0xFFFF in outcomes
    assert {c & 0xFF for c in outcomes if c not in (0, 0xFFFF)} == set(range(20, 29))


def test_rot_asm_kernels_bit_exact_msp430(mcu_build):  # noqa: F811
    """rot_msp430.S's dq__msp430_rotmat14 / rot16 / lpc16 called directly on the simulated F1611
    (dipahrs.msp430iss) against the Python models (seeded cases: saturating quaternions, any
    int16 matrix and q in 14..30, vectors beyond ±2^29 (halved), aliased output, lp_follow pairs
    with steps from 1 LSB to 2^22 and every dq_lpc16 outcome)."""
    from dipahrs import msp430iss
    from msp430_support import image, slot_blocks
    elf = image("rot")
    res = msp430iss.run_bench_blocks(elf, slot_blocks(elf, [_rot_record(*c) for c in ROT_CASES], ROT_WORDS))
    assert len(res.records) == len(ROT_CASES)
    bad = [(c, _rot_decode(r), _rot_expected(*c)) for c, r in zip(ROT_CASES, res.records)
           if _rot_decode(r) != _rot_expected(*c)]
    assert bad == []


def _quat_float(q):
    return np.array(q, float) / 2 ** 30


def _qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


PAIR = st.tuples(QUAT, st.integers(0, 22), st.integers(0, 2 ** 32 - 1)).map(
    lambda t: (_step(t[0], 2.0 ** t[1] / 3, random.Random(t[2])), t[0]))


@given(PAIR, st.one_of(VEC, VEC_EDGE))
def test_lpc16_bit_exact_and_close_to_the_exact_correction(pair, v):
    """dq_lpc16 = the model; v + E·v (dq_rot16 with its control word) is within
    (2^-13·max|d_i| / 2^30 + 2^-20)·max|v_i| + 2 of R(c)·v for the exact c = q⁺ ⊗ q⁻*
    (normalised), and the fallback / identity codes come where they should."""
    qp, qm = pair
    e = FFI.new("int16_t[9]")
    ctl = LIB.dq_lpc16(_i32(qp), _i32(qm), e)
    want_ctl, want_e = fx.lpc16(qp, qm)
    assert ctl == want_ctl
    dmax = max(abs(a - b) for a, b in zip(qp, qm))
    if dmax >= 2 ** 22:
        assert ctl == 0xFFFF
        return
    if ctl == 0:
        return
    assert list(e) == want_e
    out = FFI.new("int32_t[3]")
    LIB.dq_rot16(e, ctl, _i32(v), out)
    assert list(out) == fx.rot16(want_e, v, ctl)
    c = _qmul(_quat_float(qp), _quat_float(qm) * np.array([1, -1, -1, -1]))
    exact = _rot_float(list(c / np.linalg.norm(c) * 2 ** 30)) @ np.array(v, float)
    vmax = max(abs(x) for x in v)
    assert np.abs(np.array(list(out), float) - exact).max() <= (2 ** -13 * dmax / 2 ** 30 + 2 ** -20) * vmax + 2
