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


def _near_identity(vals):
    axis, ang = vals
    ax = np.array(axis, float)
    if np.linalg.norm(ax) < 1e-3:
        ax = np.array([0.0, 0.0, 1.0])
    cv = ax / np.linalg.norm(ax) * ang
    c = [int(round(x * 2 ** 30)) for x in [np.sqrt(1 - ang * ang)] + list(cv)]
    return c


NEAR = st.tuples(st.lists(st.floats(-1, 1), min_size=3, max_size=3),
                 st.floats(0, 2 ** -8)).map(_near_identity)
NEAR_EDGE = st.tuples(st.integers(2 ** 30 - 32767, 2 ** 30 + 32768),
                      st.lists(st.integers(-(2 ** 22) + 1, 2 ** 22 - 1), min_size=3, max_size=3)).map(
    lambda t: [t[0]] + t[1])


@given(st.one_of(NEAR, NEAR_EDGE))
def test_rotmat_near_identity_bit_exact(c):
    r = FFI.new("int32_t[9]")
    LIB.dq_rotmat_near_identity(_i32(c), r)
    assert list(r) == fx.rotmat_near_identity(c)


@given(NEAR)
def test_rotmat_near_identity_within_8_lsb_of_rotmat(c):
    """Unit c with |c_v| <= 2^-8 (the lp_follow threshold): within 8 LSB (Q30) of dq_rotmat."""
    r = FFI.new("int32_t[9]")
    r0 = FFI.new("int32_t[9]")
    LIB.dq_rotmat_near_identity(_i32(c), r)
    LIB.dq_rotmat(_i32(c), r0)
    assert max(abs(a - b) for a, b in zip(r, r0)) <= 8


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
