"""Set-up code and the rest calibration of the fixed-point core (engineer D, wip/cold).

* The settings validator (generated, table-driven: scripts/gen_core.py → src/settings.c) against a
  Python model: the FIRST field out of its range (in dipahrs_settings_t order) is the one named,
  for any mix of good and bad fields, and valid settings pass.
* The output during the rest calibration (calib.c: calib_output, TRIAD of the sums with the
  heading field from u by Rodrigues instead of a rotation matrix) against the float reference's
  TRIAD of the float sums, at random orientations including upside down and near it (where
  calib_output falls back to triad()), and the calibration's end (calib_finish, unchanged).
* The 64-bit set-up helpers' rewrites (dq_udiv64_32 as two 32-bit long-division digits,
  dq_isqrt64 on the 32-bit root) at the edges of their domains (random cases:
  tests/test_core_primitives.py).
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings as hsettings, strategies as st

from dipahrs import fixedpoint as fx
from dipahrs.compare import angle_deg
from dipahrs.reference import Filter, Settings

fw = pytest.importorskip("dipahrs.firmware")
FFI, LIB = fw.load()

_CTYPE_RANGE = {"uint32_t": (0, 2 ** 32 - 1), "int32_t": (-(2 ** 31), 2 ** 31 - 1), "uint16_t": (0, 2 ** 16 - 1)}


def _ranges():
    return fx.c_ranges(LIB.dipahrs_max_particles())


def _numeric():
    rng = _ranges()
    return [f for f in fx.SETTINGS_MAP if f.c_name in rng]


@st.composite
def _settings_with_some_bad_fields(draw):
    """A dict field → value: each numeric field in range, at an edge, or out of range (when its
    C type can hold such a value)."""
    rng = _ranges()
    vals = {}
    for f in _numeric():
        lo, hi = rng[f.c_name]
        tmin, tmax = _CTYPE_RANGE[f.ctype]
        kind = draw(st.sampled_from(["default", "default", "lo", "hi", "in", "below", "above"]))
        if kind == "lo":
            vals[f.c_name] = lo
        elif kind == "hi":
            vals[f.c_name] = hi
        elif kind == "in":
            vals[f.c_name] = draw(st.integers(lo, hi))
        elif kind == "below" and lo > tmin:
            vals[f.c_name] = draw(st.one_of(st.just(lo - 1), st.integers(tmin, lo - 1)))
        elif kind == "above" and hi < tmax:
            vals[f.c_name] = draw(st.one_of(st.just(hi + 1), st.integers(hi + 1, tmax)))
    return vals


def _model_first_bad(vals):
    rng = _ranges()
    for f in _numeric():
        v = vals.get(f.c_name)
        if v is None:
            continue
        lo, hi = rng[f.c_name]
        if not lo <= v <= hi:
            return f.c_name
    return None


@hsettings(max_examples=300)
@given(_settings_with_some_bad_fields())
def test_validator_names_the_first_bad_field_like_the_model(vals):
    s = FFI.new("dipahrs_settings_t *", LIB.dipahrs_default_settings)
    for k, v in vals.items():
        setattr(s, k, v)
    bad = FFI.new("dipahrs_field_t *")
    st_ = FFI.new("dipahrs_state_t *")
    assert LIB.dipahrs_init(st_) == 0
    rc_api = LIB.dipahrs_set_settings(st_, s, bad)
    want = _model_first_bad(vals)
    if want is None:
        assert rc_api == 0 and bad[0] == 0
    else:
        assert rc_api == -2
        assert fw.FIELD_NAMES[bad[0]] == want


def test_validator_checks_every_numeric_field_at_both_type_limits():
    # the table's int32 rows compare with the sign bit flipped: INT32_MIN / MAX are the extremes
    rng = _ranges()
    st_ = FFI.new("dipahrs_state_t *")
    assert LIB.dipahrs_init(st_) == 0
    bad = FFI.new("dipahrs_field_t *")
    checked = 0
    for f in _numeric():
        lo, hi = rng[f.c_name]
        for v in _CTYPE_RANGE[f.ctype]:
            s = FFI.new("dipahrs_settings_t *", LIB.dipahrs_default_settings)
            setattr(s, f.c_name, v)
            rc = LIB.dipahrs_set_settings(st_, s, bad)
            if lo <= v <= hi:
                assert rc == 0, (f.c_name, v)
            else:
                assert rc == -2 and fw.FIELD_NAMES[bad[0]] == f.c_name, (f.c_name, v)
                checked += 1
    assert checked >= len(_numeric())


# ----------------------------------------------------------------------------- rest calibration

G_K, A_K, M_K = 1000.0, 1000.0, 500.0        # counts per rad/s, m/s², field unit


def _cal(k):
    return fw.CCalibration((0, 0, 0), (int(k * 65536),) * 3, (16384, 0, 0, 0, 16384, 0, 0, 0, 16384))


def _rot(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _rest_counts(seed, tilt_deg, n):
    """n samples at rest (seeded noise) in the orientation tilted by tilt_deg about a random
    horizontal axis and turned by a random heading; int16 counts for the identity calibrations."""
    rng = np.random.default_rng(seed)
    ax = rng.normal(size=2)
    ax /= np.linalg.norm(ax)
    t = math.radians(tilt_deg) / 2
    qt = np.array([math.cos(t), ax[0] * math.sin(t), ax[1] * math.sin(t), 0.0])
    h = rng.uniform(-math.pi, math.pi) / 2
    qh = np.array([math.cos(h), 0, 0, math.sin(h)])
    w1, x1, y1, z1 = qh
    w2, x2, y2, z2 = qt
    q = np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                  w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
    R = _rot(q)                                   # sensor → earth
    g_e = np.array([0.0, 0.0, 9.81])              # specific force at rest points up
    m_e = np.array([0.0, 22.0, -38.0]) * rng.uniform(0.5, 1.0)   # µT-like: |m| ~ 2^21 in Q16
    acc = (R.T @ g_e) * A_K + rng.normal(0, 8.0, (n, 3))
    mag = (R.T @ m_e) * M_K + rng.normal(0, 2.0, (n, 3))
    gyr = rng.normal(0, 3.0, (n, 3)) + rng.integers(-20, 21, 3)
    cnt = [np.clip(np.rint(v), -32768, 32767).astype(np.int16) for v in (gyr, acc, mag)]
    return cnt


def _run_both(cnt, settings, dt_us=5000):
    gyr, acc, mag = cnt
    n = len(gyr)
    core = fw.Core(settings, calibration={"gyr": _cal(G_K), "acc": _cal(A_K), "mag": _cal(M_K)})
    out = core.run_counts(gyr, acc, mag, np.full(n, dt_us, np.uint32))
    ref = Filter(settings).run(gyr / G_K, acc / A_K, mag / M_K, np.full(n, dt_us * 1e-6))
    return out, ref


# calibration-phase bound: both sides see the same counts; the fixed TRIAD differs from the float
# one by the Q16 resolution of the calibrated samples (relative ~1e-7 here), the Q30 roundings of
# the unit vector, the tilt quaternion, the heading field and the product (a few 2^-30 each) and
# the int64 → int32 reduction of the sums (relative 2^-29): measured worst 2e-4° over 350
# seeded cases; 2e-3° leaves a factor 10 and is 60 times below this branch's equivalence budget
# (max 0.12°). Round 7 (engineer E): calib_output's heading by dq_atan2_fast_ba (max error 2e-6 rad,
# 1.2e-4°; was dq_atan2_ba, 3e-8 rad) — still a factor 10 below the bound. Exactly upside down TRIAD itself is ill-conditioned (the tilt axis is the noise's
# direction; fixed and float triad() alike): there only the tilt is compared (next test).
CAL_MAX_DEG = 2e-3


@hsettings(max_examples=12)
@given(seed=st.integers(1, 2 ** 31),
       tilt=st.one_of(st.floats(0.0, 179.5), st.sampled_from([0.0, 90.0, 151.0, 165.0, 172.0, 176.0, 179.5])))
def test_calibration_output_is_the_triad_of_the_sums(seed, tilt):
    settings = Settings(calib_s=0.5)
    cnt = _rest_counts(seed, tilt, 140)
    out, ref = _run_both(cnt, settings)
    cal = out.calibrating
    assert cal[0] and not cal[-1] and np.array_equal(cal, ref.calibrating)
    n_cal = int(cal.sum())
    assert n_cal == 100
    # every calibration sample, and the first filter update (the end of the calibration: its
    # output is calib_finish's TRIAD, the initial orientation)
    err = angle_deg(out.q[:n_cal + 1], ref.q[:n_cal + 1])
    assert err.max() <= CAL_MAX_DEG, (tilt, err.max(), int(err.argmax()))
    assert np.all(np.abs(np.linalg.norm(out.q[:n_cal], axis=1) - 1) < 1e-8)


def _up_in_sensor(q):
    return np.array([_rot(qi).T @ np.array([0.0, 0.0, 1.0]) for qi in q])


@pytest.mark.parametrize("seed", [2, 12, 26])
def test_calibration_output_upside_down_keeps_the_tilt(seed):
    # 180° tilt: calib_output takes triad() itself (h < 1/16); the heading is the noise's, the
    # tilt is well defined and must agree with the float reference. quat_from_up_to_z's halved
    # (1 + u_z, u_y, −u_x) has only ~|u_xy|·2^29 significant counts there, so the fixed tilt is
    # coarse: measured up to 0.21° (seed 26; main's triad() gives the same outputs: a finding for
    # quat_from_up_to_z, not this branch's); bound: the 0.5°.
    cnt = _rest_counts(seed, 180.0, 140)
    out, ref = _run_both(cnt, Settings(calib_s=0.5))
    n_cal = int(out.calibrating.sum())
    assert n_cal == 100
    ua, ub = _up_in_sensor(out.q[:n_cal + 1]), _up_in_sensor(ref.q[:n_cal + 1])
    tilt_err = np.degrees(np.arccos(np.clip(np.sum(ua * ub, 1), -1, 1)))
    assert tilt_err.max() <= 0.5, tilt_err.max()
    assert np.all(np.abs(np.linalg.norm(out.q[:n_cal], axis=1) - 1) < 1e-8)


def test_calibration_end_state_drives_the_filter_like_the_reference():
    # after the calibration both integrate the same residual gyro (bias removed from the same
    # sums): the orientation stays within the equivalence budget for a second of rest
    settings = Settings(calib_s=0.5)
    cnt = _rest_counts(7, 35.0, 300)
    out, ref = _run_both(cnt, settings)
    err = angle_deg(out.q, ref.q)
    assert err.max() <= 0.05, err.max()
    assert not out.calibrating[-1] and np.array_equal(out.quasistatic, ref.quasistatic)


# ----------------------------------------------------------------------------- 64-bit helpers

@pytest.mark.parametrize("n,d", [(0, 1), (2 ** 64 - 1, 1), (2 ** 64 - 1, 2 ** 32 - 1), (2 ** 64 - 1, 2 ** 31),
                                 (2 ** 63, 3), ((2 ** 32 - 2) * 2 ** 32 + 2 ** 32 - 1, 2 ** 32 - 1),
                                 (2 ** 32 - 1, 2 ** 32 - 1), (2 ** 32, 2 ** 32 - 1), (12345, 2 ** 32 - 1)])
def test_udiv64_32_edges(n, d):
    assert LIB.dq_udiv64_32(n, d) == n // d
    assert LIB.dq_udiv64_32(n, 0) == 2 ** 64 - 1


@pytest.mark.parametrize("d", [1, 2, 3, 2 ** 31 - 1, 2 ** 31, 2 ** 31 + 1, 2 ** 32 - 1])
def test_udiv32_edges(d):
    for n in (0, 1, d - 1, d, 2 ** 31, 2 ** 32 - 1):
        n %= 2 ** 32
        assert LIB.dq_udiv32(n, d) == n // d
    assert LIB.dq_udiv32(5, 0) == 2 ** 32 - 1


@pytest.mark.parametrize("r", [0, 1, 2, 3, 65535, 65536, 2 ** 31 - 1, 2 ** 31, 2 ** 32 - 2, 2 ** 32 - 1])
def test_isqrt64_at_perfect_squares_and_neighbours(r):
    for x in (r * r - 1, r * r, r * r + 1, (r + 1) ** 2 - 1):
        if 0 <= x < 2 ** 64:
            assert LIB.dq_isqrt64(x) == math.isqrt(x), x
    assert LIB.dq_isqrt64(2 ** 64 - 1) == 2 ** 32 - 1


# ---------------------------------------------------------------- engineer D, round 3
# calib_apply's 16-bit-half matrix (m = mh·2^14 + ml) and the low-pass kernel in MSP430
# assembly (firmware/core/src/msp430/in_msp430.S), called directly in the simulated F1611,
# against dipahrs.fixedpoint's models; the whole-filter MSP430 tests check them in use.
from msp430_support import image, mcu_build  # noqa: E402,F401  (the session MSP430 build)

_IN_WORDS = 86
_E32 = [0, 1, -1, 2, (1 << 29) - 1, 1 << 29, -(1 << 29), (1 << 30), -(1 << 30), (1 << 31) - 1,
        -(1 << 31), -(1 << 31) + 1, 0x3FFFFFFF, 0x40000000, 0xFFFF, 0x10000, -0x10000]


def _w32(v):
    return [v & 0xFFFF, (v >> 16) & 0xFFFF]


def _in_cases():
    import random
    rng = random.Random(20261217)
    rng2 = random.Random(20261218)
    out = []
    for k in range(700):
        big = k % 3 == 0
        mh = [rng.choice([-(1 << 14), (1 << 14) - 1, 0, -1]) if big else rng.randrange(-(1 << 14), 1 << 14)
              for _ in range(9)]
        ml = [rng.choice([0, (1 << 14) - 1]) if big else rng.randrange(0, 1 << 14) for _ in range(9)]
        b = [rng.randrange(-3 << 28, 3 << 28) for _ in range(3)]
        sh = rng.choice([0, 1, -1, 2, -2, 3, -3, 4, -4, 11, -11, 20, -20, 31, -31, rng.randint(-31, 31)])
        counts = [rng.choice([-32768, 32767, 0, -1]) if big else rng.randrange(-32768, 32768) for _ in range(3)]
        if k % 5 == 0:
            hi = [rng.choice(_E32) for _ in range(3)]
            x = [rng.choice(_E32) for _ in range(3)]
            lo = [rng.choice(_E32) for _ in range(3)]
            alpha = rng.choice(_E32)
        else:
            hi = [rng.randrange(-(1 << 31), 1 << 31) for _ in range(3)]
            x = [h + rng.randrange(-(1 << 20), 1 << 20) if k % 2 else rng.randrange(-(1 << 31), 1 << 31)
                 for h in hi]
            x = [max(-(1 << 31), min((1 << 31) - 1, v)) for v in x]
            lo = [rng.randrange(0, 1 << 30) for _ in range(3)]
            alpha = rng.choice([rng.randrange(0, (1 << 30) + 1), rng.randrange(-(1 << 31), 1 << 31)])
        if k % 4 == 0:
            q = [rng.choice([1 << 30, -(1 << 30), 0, (1 << 30) - 1, 1 << 29, -(1 << 29)]) for _ in range(4)]
            r = [rng.choice([0, 1, -1, (1 << 24) - 1, -(1 << 24) + 1, 0x3FFF, -0x4000, 0x4000]) for _ in range(4)]
        else:
            u = [rng.gauss(0, 1) for _ in range(4)]
            nu = math.sqrt(sum(x * x for x in u))
            q = [int(round(x / nu * (1 << 30))) for x in u]
            lim = rng.choice([1 << 24, 1 << 16, 1 << 8])
            r = [rng.randrange(-lim + 1, lim) for _ in range(4)]
        out.append((mh, ml, b, sh, counts, hi, lo, x, alpha, q, r) + _lag_case(rng2, k))
    return out


def _lag_case(rng, k):
    """(mag, gyr, lag_dt) for lag16 (engineer D2, round 4): the sensors' range, the extremes,
    f at its limit ±32766 / just beyond and lag_dt at ±2^25 (the Q30 path's returns), 0."""
    lim = fx.VEC_LIMIT
    if k % 6 == 0:
        mag = [rng.choice([lim, -lim, 0, 1, -1, 0x7FFF, 0x8000, -0x8000, 0xFFFF]) for _ in range(3)]
    else:
        mag = [rng.randrange(-lim, lim + 1) if k % 2 else rng.randrange(-(1 << 22), 1 << 22) for _ in range(3)]
    nlag = rng.choice([rng.randrange(-(1 << 25) + 1, 1 << 25), rng.randrange(1 << 20, 1 << 23),
                       -rng.randrange(1 << 20, 1 << 23), (1 << 25) - 1, -(1 << 25) + 1, 1, -1])
    if k % 7 == 1:
        nlag = rng.choice([1, -1]) * rng.randrange(1 << 23, 1 << 25)
    gyr = []
    for _ in range(3):
        if k % 7 == 1:                                   # f right at the bound
            fb = rng.choice([32766, 32767, -32766, -32767])
            w = (((2 * fb - 1) << 36) // nlag) + rng.randrange(-2, 3)
            gyr.append(max(-(1 << 30) + 1, min((1 << 30) - 1, w)))
        else:
            top = rng.choice([1 << 30, 1 << 26, 1 << 23, 1 << 18])
            gyr.append(rng.randrange(-top + 1, top))
    if k % 11 == 3:
        return mag, gyr, rng.choice([0, 1 << 25, -(1 << 25), (1 << 25) - 1, -(1 << 25) + 1, (1 << 25) + 1,
                                     -(1 << 25) - 1, (1 << 31) - 1, -(1 << 31), -(1 << 25) + 0x10000]), _g_case(rng, k)
    return mag, gyr, -nlag, _g_case(rng, k)


def _g_case(rng, k):
    """q for norm_g: near-unit (|q|² − 1 small, both signs), random, and the saturations
    (dot3 >= 2^31, q_0² >= 2^61, INT32_MIN components)."""
    if k % 5 == 0:
        return [rng.choice([-(1 << 31), (1 << 31) - 1, 1 << 30, -(1 << 30), 0, 1, -1, 0xFFFF, -0x10000,
                            (1 << 30) + 0x8000]) for _ in range(4)]
    if k % 5 == 1:
        return [rng.randrange(-(1 << 31), 1 << 31) for _ in range(4)]
    u = [rng.gauss(0, 1) for _ in range(4)]
    nu = math.sqrt(sum(x * x for x in u)) * (1 + rng.choice([0, 1e-9, -1e-9, 1e-6, -1e-6, 1e-4]))
    return [int(round(x / nu * (1 << 30))) for x in u]


def _in_record(mh, ml, b, sh, counts, hi, lo, x, alpha, q, r, mag, gyr, nlag, gq):
    w = [v & 0xFFFF for v in mh + ml]
    for v in b:
        w += _w32(v)
    w += [sh & 0xFF] + [c & 0xFFFF for c in counts]
    for v in hi + lo + x + [alpha] + q + r + mag + gyr + [nlag] + gq:
        w += _w32(v)
    assert len(w) == _IN_WORDS
    return w


def _in_expected(mh, ml, b, sh, counts, hi, lo, x, alpha, q, r, mag, gyr, nlag, gq):
    nh, nl = fx.lowpass3(hi, lo, x, alpha)
    lm = fx.lag16(mag, gyr, nlag)
    return (tuple(fx.calib_apply_model(mh, ml, b, sh, counts)) + tuple(nh) + tuple(nl)
            + tuple(fx.quat_add_mul14(q, r)) + ((1,) + tuple(mag) if lm is None else (0,) + tuple(lm))
            + (fx.norm_g(gq),))


def test_calib_split_and_model_are_the_exact_sum_rounded_once():
    """m = mh·2^14 + ml, and the model is round-half-up of Σ m·c / 2^15 before b and the shift."""
    import random
    rng = random.Random(7)
    for _ in range(2000):
        m = [rng.randrange(-(1 << 28) + 1, 1 << 28) for _ in range(9)]
        sp = [fx.calib_split(v) for v in m]
        assert all(h * (1 << 14) + l == v and 0 <= l < (1 << 14) and -(1 << 14) <= h < (1 << 14)
                   for (h, l), v in zip(sp, m))
        c = [rng.randrange(-32768, 32768) for _ in range(3)]
        got = fx.calib_apply_model([h for h, _ in sp], [l for _, l in sp], [0, 0, 0], 0, c)
        want = [max(-fx.VEC_LIMIT, min(fx.VEC_LIMIT, (sum(m[3 * i + j] * c[j] for j in range(3)) + (1 << 14)) >> 15))
                for i in range(3)]
        assert got == want


@pytest.mark.usefixtures("mcu_build")
def test_input_asm_kernels_bit_exact_on_the_msp430():
    from dipahrs import msp430iss, mspsim
    from msp430_support import run_records
    cases = _in_cases()
    recs = [_in_record(*c) for c in cases]
    want = [_in_expected(*c) for c in cases]
    for run in (mspsim.run_bench_blocks, msp430iss.run_bench_blocks):
        got = run_records(image("in"), recs, _IN_WORDS, 18, runner=run)
        bad = [(c, g, w) for c, g, w in zip(cases, got, want) if g != w]
        assert bad == [], bad[:3]
    # the cases reach the clamps, both shift directions and the low-pass saturation
    outs = [w[:3] for w in want]
    assert any(fx.VEC_LIMIT in o for o in outs) and any(-fx.VEC_LIMIT in o for o in outs)
    assert any((1 << 31) - 1 in w[3:6] for w in want) and any(-(1 << 31) in w[3:6] for w in want)
    # lag16: both returns, its clamps, and f at +-32766 taken
    assert sum(w[13] == 1 for w in want) >= 20 and sum(w[13] == 0 for w in want) >= 400
    assert any(fx.VEC_LIMIT in w[14:] for w in want) and any(-fx.VEC_LIMIT in w[14:] for w in want)
    fs = {(-g * c[13] + (1 << 36)) >> 37 for c in cases for g in c[12] if abs(c[13]) < (1 << 25)}
    assert {32766, -32766, 32767, -32767} <= fs
    assert {0, 1 << 25, -(1 << 25)} <= {c[13] for c in cases}
    # norm_g: near-unit g of both signs within 16 and 2^14 LSB, and both saturations
    gs = [w[17] for w in want]
    assert any(0 < g <= 16 for g in gs) and any(-16 <= g < 0 for g in gs)
    assert any(16 < abs(g) < 16384 for g in gs)
    assert any(fx.sum_q30(c[14][1:], c[14][1:]) == (1 << 31) - 1 for c in cases)
    assert any(fx.mul_q(c[14][0], c[14][0], 30) == (1 << 31) - 1 for c in cases)


def test_quat_add_mul14_model_is_q_plus_the_product_within_3_lsb():
    """propagate's small-angle product: qq − q against the exact q ⊗ r / 2^30 within 3 LSB
    (three roundings and the dropped e ⊗ rl term), with errors of both signs (no bias)."""
    import random
    rng = random.Random(11)
    errs = []
    for _ in range(3000):
        u = [rng.gauss(0, 1) for _ in range(4)]
        nu = math.sqrt(sum(x * x for x in u))
        q = [int(round(x / nu * (1 << 30))) for x in u]
        r = [rng.randrange(-(1 << 24) + 1, 1 << 24) for _ in range(4)]
        got = fx.quat_add_mul14(q, r)
        w = [q[0] * r[0] - q[1] * r[1] - q[2] * r[2] - q[3] * r[3],
             q[0] * r[1] + q[1] * r[0] + q[2] * r[3] - q[3] * r[2],
             q[0] * r[2] - q[1] * r[3] + q[2] * r[0] + q[3] * r[1],
             q[0] * r[3] + q[1] * r[2] - q[2] * r[1] + q[3] * r[0]]
        bound = 3
        for k in range(4):
            e = got[k] - q[k] - w[k] / (1 << 30)
            assert abs(e) <= bound
            errs.append(e / bound)
    assert abs(sum(errs) / len(errs)) < 0.01 and min(errs) < -0.2 and max(errs) > 0.2


# ---------------------------------------------------------------- engineer D2, round 4
def test_lag16_model_against_the_exact_rotation_series():
    """lag16 (compensate_mag_lag's 16-bit path): m + s + t/2 against the exact φ = −ω·lag·dt
    series within |Δφ|·(2|m| + |s|) + 1.5 LSB (φ rounded to 2^-17 rad, one rounding per
    sum), errors of both signs (no bias); None exactly when some |f| > 32766."""
    import random
    rng = random.Random(20261219)
    errs, nones = [], 0
    for n in range(4000):
        top = rng.choice([1 << 22, 1 << 26, fx.VEC_LIMIT])
        mag = [rng.randrange(-top, top + 1) for _ in range(3)]
        nlag = rng.choice([1, -1]) * rng.randrange(1 << 18, 1 << 25)
        gtop = rng.choice([1 << 23, 1 << 26, 1 << 30])
        gyr = [rng.randrange(-gtop + 1, gtop) for _ in range(3)]
        got = fx.lag16(mag, gyr, -nlag)
        f = [(w * nlag + (1 << 36)) >> 37 for w in gyr]
        assert (got is None) == any(abs(x) > 32766 for x in f)
        if got is None:
            nones += 1
            continue
        phi = [w * nlag / 2.0 ** 53 for w in gyr]
        s = [phi[1] * mag[2] - phi[2] * mag[1], phi[2] * mag[0] - phi[0] * mag[2], phi[0] * mag[1] - phi[1] * mag[0]]
        t = [phi[1] * s[2] - phi[2] * s[1], phi[2] * s[0] - phi[0] * s[2], phi[0] * s[1] - phi[1] * s[0]]
        bound = 2.0 ** -17 * (2 * max(map(abs, mag)) + 2 * max(map(abs, s))) + 1.5
        for k in range(3):
            want = mag[k] + s[k] + t[k] / 2
            if abs(want) < fx.VEC_LIMIT:
                e = got[k] - want
                assert abs(e) <= bound, (mag, gyr, nlag, k, e, bound)
                errs.append(e / bound)
            else:
                assert got[k] == (fx.VEC_LIMIT if want > 0 else -fx.VEC_LIMIT)
    assert nones > 50 and len(errs) > 6000
    assert abs(sum(errs) / len(errs)) < 0.02 and min(errs) < -0.1 and max(errs) > 0.1


# ----------------------------------------------------------------------------- set-up (engineer A, wip/fcal)

def _identity_cal(c):
    c.offset_counts = [0, 0, 0]
    c.sensitivity_q16 = [65536] * 3
    c.alignment_q14 = [16384, 0, 0, 0, 16384, 0, 0, 0, 16384]


def test_init_identity_calibration_is_what_set_calibration_computes():
    # calib_identity (dipahrs_init) writes the combined identity calibration directly (mh = 2^13
    # on the diagonal, ml = b = 0, shift = q_out − 12); calib_set_sensor of the same calibration
    # must leave every state byte as dipahrs_init left it, for all three sensors (Q23, Q16, Q16)
    st_ = FFI.new("dipahrs_state_t *")
    assert LIB.dipahrs_init(st_) == 0
    before = bytes(FFI.buffer(st_))
    c = FFI.new("dipahrs_calibration_t *")
    bad = FFI.new("dipahrs_field_t *")
    _identity_cal(c)
    for sensor in range(3):
        assert LIB.dipahrs_set_calibration(st_, sensor, c, bad) == 0
    assert bytes(FFI.buffer(st_)) == before
    # the comparison sees the combined matrix: one alignment LSB off the identity changes it
    c.alignment_q14[1] = 1
    assert LIB.dipahrs_set_calibration(st_, 1, c, bad) == 0
    assert bytes(FFI.buffer(st_)) != before


@pytest.mark.parametrize("index,value", [(0, 0), (2, -5), (1, -(2 ** 31))])
def test_set_calibration_rejects_a_sensitivity_before_dividing_by_it(index, value):
    # calib_set_sensor tests k_0..k_2 in its first loop before any division by them (and an
    # all-zero alignment only after them); the state is unchanged on an error
    st_ = FFI.new("dipahrs_state_t *")
    assert LIB.dipahrs_init(st_) == 0
    before = bytes(FFI.buffer(st_))
    c = FFI.new("dipahrs_calibration_t *")
    bad = FFI.new("dipahrs_field_t *")
    _identity_cal(c)
    c.alignment_q14 = [0] * 9
    c.sensitivity_q16[index] = value
    assert LIB.dipahrs_set_calibration(st_, 0, c, bad) == -2
    assert fw.FIELD_NAMES[bad[0]] == "sensitivity"
    assert bytes(FFI.buffer(st_)) == before
    c.sensitivity_q16[index] = 65536           # all k valid now: the zero alignment is named
    assert LIB.dipahrs_set_calibration(st_, 0, c, bad) == -2
    assert fw.FIELD_NAMES[bad[0]] == "alignment"
    assert bytes(FFI.buffer(st_)) == before
