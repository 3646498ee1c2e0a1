"""The fixed-point C core against the float reference, its API contract and error handling."""
import math

import numpy as np
import pytest
from hypothesis import given, settings as hsettings, strategies as st

from dipahrs import fixedpoint as fx
from dipahrs import scenarios
from dipahrs.compare import angle_deg, compare_trace
from dipahrs.errors import DipahrsError, SettingsError, TraceError
from dipahrs.reference import Settings, PARAMS

fw = pytest.importorskip("dipahrs.firmware")
FFI, LIB = fw.load()

# equivalence targets of issue 3 (BROAD); generated traces must meet them too
MAX_DEG, RMS_DEG, FLAGS = 0.5, 0.05, 0.995


def _check_equivalent(res):
    assert res["max_deg"] <= MAX_DEG, res
    assert res["rms_deg"] <= RMS_DEG, res
    assert res["flag_agreement"] >= FLAGS, res


@hsettings(max_examples=6)
@given(seed=st.integers(1, 2 ** 31), dipoles=st.integers(0, 3), rate=st.sampled_from([90.0, 450.0]))
def test_matches_reference_on_random_motion_and_dipoles(seed, dipoles, rate):
    tr = scenarios.random_trace(seed, duration_s=14, dipoles=dipoles, max_rate_dps=rate)
    _check_equivalent(compare_trace(tr, Settings()))


@hsettings(max_examples=4)
@given(seed=st.integers(1, 2 ** 31))
def test_matches_reference_with_saturated_and_zero_field_and_dt_jumps(seed):
    tr = scenarios.random_trace(seed, duration_s=14, dipoles=1, saturate_mag=True,
                                zero_mag_samples=True, dt_jumps=True)
    res = compare_trace(tr, Settings())
    _check_equivalent(res)
    dt = np.diff(tr.t)
    assert dt.max() > 1.5 * dt.min()            # the trace really has jumps


def test_matches_reference_near_the_gyro_range():
    # Shimmer3's MPU9150 at ±2000 °/s; rates up to 1900 °/s on one axis
    tr = scenarios.random_trace(11, duration_s=14, max_rate_dps=1900.0, max_acc_g=3.0)
    res = compare_trace(tr, Settings(), profile="shimmer3")
    assert res["profile"].startswith("shimmer3")
    _check_equivalent(res)


@pytest.mark.parametrize("method", ["uncompensated", "gyro"])
def test_baseline_methods_match_reference(method):
    tr = scenarios.random_trace(5, duration_s=14, dipoles=2)
    res = compare_trace(tr, Settings(), method)
    _check_equivalent(res)
    if method == "uncompensated":
        assert res["distorted_fraction_fixed"] == 0.0


@pytest.mark.parametrize("changes", [dict(tilt_source="quasistatic"), dict(k_scope="full"),
                                     dict(anisotropic=False), dict(heading_gate_deg=10.0),
                                     dict(mag_tau_s=0.0, lp_follow=False, mag_hold=False),
                                     dict(bias_tau_s=0.0, mag_lag_samples=4.5, particles=8),
                                     dict(dip_ref_deg=-60.0, n_sigma=1.0)])
def test_every_setting_path_matches_reference(changes):
    tr = scenarios.random_trace(7, duration_s=12, dipoles=2, max_rate_dps=300.0)
    _check_equivalent(compare_trace(tr, Settings(**changes)))


def test_paper_mode_runs_and_stays_unit():
    # paper mode has no likelihood regulariser (chaotic even in float): only run it
    tr = scenarios.random_trace(3, duration_s=10, dipoles=1)
    out = fw.run(tr, Settings.paper())
    n = np.linalg.norm(out.q, axis=1)
    assert np.all(np.isfinite(out.q)) and np.all(np.abs(n - 1) < 1e-7)


def _hour_of_counts(n, rate_hz=200.0):
    """A vectorised raw stream: slow coning rotation, gravity and field rotated into the sensor,
    plus deterministic noise; counts at 1000/rad/s, 1000/(m/s²), 500/µT."""
    rng = np.random.default_rng(42)
    t = np.arange(n) / rate_hz
    ang = 0.3 * np.sin(2 * np.pi * 0.05 * t)               # rad about a tilted axis
    ax = np.array([0.3, 0.4, 0.866]) / np.linalg.norm([0.3, 0.4, 0.866])
    w = np.cos(ang / 2)
    v = np.sin(ang / 2)[:, None] * ax
    rate = (0.3 * 2 * np.pi * 0.05 * np.cos(2 * np.pi * 0.05 * t))[:, None] * ax
    def rot_inv(vec):                                   # R(q)ᵀ·vec for each sample
        u = -v
        c = np.cross(u, vec) + w[:, None] * vec
        return vec + 2 * np.cross(u, c)
    acc = rot_inv(np.array([0.0, 0.0, 9.81]))
    mag = rot_inv(np.array([0.0, 20.0, -40.0]))
    g = np.rint(rate * 1000 + rng.normal(0, 2, (n, 3)))
    a = np.rint(acc * 1000 + rng.normal(0, 10, (n, 3)))
    m = np.rint(mag * 500 + rng.normal(0, 20, (n, 3)))
    return g.astype(np.int16), a.astype(np.int16), m.astype(np.int16)


def _cal(k):
    return fw.CCalibration((0, 0, 0), (int(k * 65536),) * 3, (16384, 0, 0, 0, 16384, 0, 0, 0, 16384))


def test_quaternion_norm_bounded_over_an_hour_at_200hz():
    n = 720_000
    g, a, m = _hour_of_counts(n)
    core = fw.Core(Settings(), calibration={"gyr": _cal(1000), "acc": _cal(1000), "mag": _cal(500)})
    out = core.run_counts(g, a, m, np.full(n, 5000, np.uint32))
    norm = np.linalg.norm(out.q, axis=1)
    assert np.all(np.abs(norm - 1) < 1e-8), np.abs(norm - 1).max()
    assert not out.calibrating[-1] and np.isfinite(out.q).all()


def test_results_do_not_depend_on_the_particle_capacity(tmp_path):
    # the MCU build holds 32 particles, the host build 64: same settings, same bits
    import subprocess, shutil
    cc = shutil.which("gcc") or shutil.which("cc")
    src = tmp_path / "main.c"
    src.write_text(r"""
#include <stdio.h>
#include "dipahrs/dipahrs.h"
int main(void) {
    static dipahrs_state_t st; dipahrs_raw_t r; unsigned i; unsigned long h = 5381;
    dipahrs_settings_t s = dipahrs_default_settings; s.calib_ms = 500; s.particles = 13;
    dipahrs_init(&st); dipahrs_set_settings(&st, &s, 0);
    for (i = 0; i < 3000; i++) {
        r.gyr[0] = (int16_t)(i % 7); r.gyr[1] = (int16_t)(i % 5 - 2); r.gyr[2] = (int16_t)((i / 200) % 3);
        r.acc[0] = 1; r.acc[1] = (int16_t)(i % 3); r.acc[2] = 10; r.mag[0] = (int16_t)(i / 100 % 9);
        r.mag[1] = 20; r.mag[2] = -40;
        dipahrs_update(&st, &r, 5000u);
        h = h * 33u ^ (unsigned long)(uint32_t)dipahrs_get_quaternion(&st).x;
    }
    printf("%lu\n", h); return 0;
}
""")
    outs = []
    for cap in ("16", "32", "64"):
        exe = tmp_path / f"m{cap}"
        cmd = [cc, "-std=c99", "-O2", f"-DDIPAHRS_MAX_PARTICLES={cap}", f"-I{fw.INCLUDE}", str(src),
               *map(str, fw._sources()), "-o", str(exe)]
        assert subprocess.run(cmd, capture_output=True).returncode == 0
        outs.append(subprocess.run([str(exe)], capture_output=True, text=True).stdout)
    assert outs[0] == outs[1] == outs[2] and outs[0].strip()


def test_streaming_equals_batch_bit_for_bit():
    tr = scenarios.random_trace(9, duration_s=6.5, dipoles=1, rest_s=5.0)
    qz = fw.quantise(tr)
    batch = fw.run(qz, Settings())
    core = fw.Core(Settings(), calibration=qz.calibration)
    for i in range(len(qz.dt_us)):
        s = core.update(qz.gyr[i], qz.acc[i], qz.mag[i], int(qz.dt_us[i]))
        assert np.array_equal(s.q, batch.q[i]) and s.fired == batch.fired[i] and s.k == batch.k[i]


def test_calibrate_restarts_rest_calibration():
    tr = scenarios.random_trace(2, duration_s=12, rest_s=5.0)
    qz = fw.quantise(tr)
    core = fw.Core(Settings(calib_s=1.0), calibration=qz.calibration)
    out = core.run_counts(qz.gyr[:600], qz.acc[:600], qz.mag[:600], qz.dt_us[:600])
    assert out.calibrating[0] and not out.calibrating[-1]
    core.calibrate()
    out = core.run_counts(qz.gyr[600:700], qz.acc[600:700], qz.mag[600:700], qz.dt_us[600:700])
    assert out.calibrating.all()


# ----------------------------------------------------------------------------- defaults, sizes

def test_c_defaults_are_the_python_defaults():
    d = LIB.dipahrs_default_settings
    want = fx.c_settings(Settings(), "proposed")
    for f in fx.SETTINGS_MAP:
        assert getattr(d, f.c_name) == want[f.c_name], f.c_name
    assert LIB.dipahrs_max_particles() == 64          # host build: every PARAMS value


def test_settings_conversion_covers_every_filter_param():
    mapped = {f.param for f in fx.SETTINGS_MAP if f.param}
    assert mapped == {p.name for p in PARAMS}


# ----------------------------------------------------------------------------- bad input

def _state():
    st_ = FFI.new("dipahrs_state_t *")
    assert LIB.dipahrs_init(st_) == 0
    return st_


def test_null_pointers_return_error_null():
    s = FFI.new("dipahrs_settings_t *", LIB.dipahrs_default_settings)
    raw = FFI.new("dipahrs_raw_t *")
    cal = FFI.new("dipahrs_calibration_t *")
    st_ = _state()
    out = FFI.new("dipahrs_output_t[1]")
    dt = FFI.new("uint32_t[1]", [5000])
    assert LIB.dipahrs_init(FFI.NULL) == -1
    assert LIB.dipahrs_set_settings(FFI.NULL, s, FFI.NULL) == -1
    assert LIB.dipahrs_set_settings(st_, FFI.NULL, FFI.NULL) == -1
    assert LIB.dipahrs_set_calibration(st_, 0, FFI.NULL, FFI.NULL) == -1
    assert LIB.dipahrs_update(FFI.NULL, raw, 5000) == -1
    assert LIB.dipahrs_update(st_, FFI.NULL, 5000) == -1
    assert LIB.dipahrs_run_block(st_, FFI.NULL, dt, 1, out) == -1
    assert LIB.dipahrs_run_block(st_, raw, dt, 1, FFI.NULL) == -1
    assert LIB.dipahrs_calibrate(FFI.NULL) == -1
    q = LIB.dipahrs_get_quaternion(FFI.NULL)
    assert (q.w, q.x, q.y, q.z) == (2 ** 30, 0, 0, 0)


def test_uninitialised_state_is_error_state():
    st_ = FFI.new("dipahrs_state_t *")          # zeroed, never initialised
    raw = FFI.new("dipahrs_raw_t *")
    assert LIB.dipahrs_update(st_, raw, 5000) == -3
    assert LIB.dipahrs_calibrate(st_) == -3
    s = FFI.new("dipahrs_settings_t *", LIB.dipahrs_default_settings)
    assert LIB.dipahrs_set_settings(st_, s, FFI.NULL) == -3


def test_dt_zero_or_too_large_is_error_input():
    st_ = _state()
    raw = FFI.new("dipahrs_raw_t *")
    assert LIB.dipahrs_update(st_, raw, 0) == -4
    assert LIB.dipahrs_update(st_, raw, 1_000_001) == -4
    assert LIB.dipahrs_update(st_, raw, 1_000_000) == 0
    core = fw.Core()
    with pytest.raises(TraceError, match="first at sample 2"):
        core.run_counts(np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), [5000, 5000, 0])
    with pytest.raises(DipahrsError, match="dt"):
        core.update([0, 0, 0], [0, 0, 0], [0, 0, 0], 0)


def _numeric_fields():
    return [(f, lohi) for f in fx.SETTINGS_MAP for name, lohi in fx.c_ranges(LIB.dipahrs_max_particles()).items() if name == f.c_name]


@pytest.mark.parametrize("field,lohi", _numeric_fields(), ids=lambda x: getattr(x, "c_name", ""))
def test_every_numeric_setting_is_range_checked_and_state_unchanged(field, lohi):
    lo, hi = lohi
    st_ = _state()
    raw = FFI.new("dipahrs_raw_t *", {"acc": [0, 0, 10], "mag": [0, 20, -40]})
    for _ in range(3):
        assert LIB.dipahrs_update(st_, raw, 5000) == 0
    before = bytes(FFI.buffer(st_))
    bad = FFI.new("dipahrs_field_t *")
    ctype_max = {"uint32_t": 2 ** 32 - 1, "int32_t": 2 ** 31 - 1, "uint16_t": 2 ** 16 - 1}[field.ctype]
    ctype_min = {"uint32_t": 0, "int32_t": -(2 ** 31), "uint16_t": 0}[field.ctype]
    tried = 0
    for v in (lo - 1, hi + 1):
        if not (ctype_min <= v <= ctype_max):
            continue
        s = FFI.new("dipahrs_settings_t *", LIB.dipahrs_default_settings)
        setattr(s, field.c_name, v)
        assert LIB.dipahrs_set_settings(st_, s, bad) == -2
        assert fw.FIELD_NAMES[bad[0]] == field.c_name
        assert bytes(FFI.buffer(st_)) == before          # nothing changed
        tried += 1
    for v in (lo, hi):
        s = FFI.new("dipahrs_settings_t *", LIB.dipahrs_default_settings)
        setattr(s, field.c_name, v)
        assert LIB.dipahrs_set_settings(st_, s, bad) == 0, (field.c_name, v)
    assert tried or field.c_name in ("seed",) or lo == ctype_min


def test_python_layer_names_the_setting():
    core = fw.Core()
    with pytest.raises(fw.CoreSettingsError, match="lik_eps_rel") as ei:
        core.set_settings_raw({"lik_eps_rel_q24": -1})
    assert isinstance(ei.value, SettingsError) and ei.value.field == "lik_eps_rel_q24"
    core.set_settings(Settings(particles=64))            # the largest PARAMS allows
    with pytest.raises(SettingsError):
        core.set_settings(Settings(), "nonsense")


def test_bad_calibration_is_rejected_with_field():
    core = fw.Core()
    ident = fw.CCalibration.identity()
    with pytest.raises(fw.CoreSettingsError, match="sensitivity"):
        core.set_calibration("gyr", fw.CCalibration((0, 0, 0), (65536, 0, 65536), ident.alignment_q14))
    with pytest.raises(fw.CoreSettingsError, match="alignment"):
        core.set_calibration("mag", fw.CCalibration((0, 0, 0), (65536,) * 3, (0,) * 9))
    with pytest.raises(fw.CoreSettingsError):
        core.set_calibration("acc", fw.CCalibration((40000, 0, 0), (65536,) * 3, ident.alignment_q14))
    cal = FFI.new("dipahrs_calibration_t *")
    bad = FFI.new("dipahrs_field_t *")
    assert LIB.dipahrs_set_calibration(core._st, 7, cal, bad) == -2
    assert fw.FIELD_NAMES[bad[0]] == "sensor"


@pytest.mark.parametrize("kind", ["gyr", "acc", "mag"])
def test_calibration_conversion_is_exact_in_float_twin(kind):
    # the reference is fed A·((c − o)/k) of the *integer* calibration the core uses
    from dipahrs import sensors
    sp = sensors.get_profile("shimmer2r-example").sensor(kind)
    cal = fw.CCalibration.from_sensor(sp)
    c = np.array([[1900, 1800, 1700], [0, 4095, 2048]], np.int16)
    want = sp.from_counts(c)                          # the profile's own float calibration
    assert np.allclose(cal.to_float(c), want, rtol=2e-4, atol=1e-4 * np.abs(want).max())


def test_calibrated_gyro_integrates_like_the_float_conversion():
    # gyro-only mode: bias from the rest, then a constant rate; the integrated angle must equal
    # the float conversion of the counts (minus the rest counts) times the elapsed time
    from dipahrs import sensors
    cal = fw.CCalibration.from_sensor(sensors.get_profile("shimmer2r-example").sensor("gyr"))
    core = fw.Core(Settings(calib_s=1.0), "gyro", calibration={"gyr": cal})
    n1, n2 = 200, 400
    g = np.concatenate([np.tile([1843, 1843, 1843], (n1, 1)),
                        np.tile([1943, 1843, 1843], (n2, 1))]).astype(np.int16)
    a = np.tile(np.array([0, 0, 10], np.int16), (n1 + n2, 1))
    m = np.tile(np.array([0, 20, -40], np.int16), (n1 + n2, 1))
    out = core.run_counts(g, a, m, np.full(n1 + n2, 5000, np.uint32))
    w = cal.to_float(g[-1:])[0] - cal.to_float(g[:1])[0]      # rad/s after bias removal
    ang = np.linalg.norm(w) * 0.005 * (n2 - 1)
    got = math.radians(angle_deg(out.q[n1:n1 + 1], out.q[-1:])[0])
    assert abs(got - ang) < 1e-6 * ang + 1e-7


@hsettings(max_examples=40)
@given(err=st.floats(1e-6, 0.8), aniso=st.booleans(), shrink=st.sampled_from([1.0, 0.5, 0.1]),
       seed=st.integers(0, 2 ** 32 - 1))
def test_particle_step_alone_matches_reference(err, aniso, shrink, seed):
    """One particle-filter step with identical inputs: the 16-bit particle arithmetic against
    float64 (same draws). Documented bound (docs/FIXED_POINT.md): 3e-4 of the per-sample spread
    plus 3e-5 of the error angle (the block exponent leaves d fewer bits when e is large)."""
    from dipahrs import quat as Q
    from dipahrs.reference.pf import particle_update
    from dipahrs.reference.state import make_config, make_state
    rng = np.random.default_rng(seed)
    s = Settings(anisotropic=aniso)
    qp = Q.normalize(rng.standard_normal(4))
    ax = rng.standard_normal(3)
    qm = Q.mul(qp, Q.from_rotvec(ax / np.linalg.norm(ax) * err))
    qpi = [int(round(v * 2 ** 30)) for v in qp]
    qmi = [int(round(v * 2 ** 30)) for v in qm]
    core = fw.Core(s)
    out = FFI.new("int32_t[4]")
    LIB.t_pf_update(core._st, qpi, qmi, int(round(shrink * 2 ** 30)), 3500, out)
    qc = np.array(list(out)) / 2 ** 30
    qf = particle_update(make_config(s)[()], make_state(s)[()], np.array(qpi) / 2 ** 30,
                         np.array(qmi) / 2 ** 30, 3500e-6, shrink)
    spread = s.sigma_heading_rad_s * 3500e-6
    assert math.radians(angle_deg(qc[None], qf[None])[0]) < 3e-4 * spread + 3e-5 * err + 1e-8


# ---------------------------------------------------------------- engineer D, round 3
def _qmul(a, b):
    return np.array([a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                     a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                     a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                     a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]])


def test_small_angle_propagation_drifts_no_more_than_the_q30_path():
    """Gyro-only dead reckoning over 5 min of rotation about a wandering axis (0.3–3.6 rad/s,
    200 Hz: the 16-bit small-angle path of propagate every step): the C core's quaternions are
    the bit-exact model's (fixedpoint.propagate_model), and their angle from the float
    integration of the same rates stays within that of the Q30 path (the model of the code
    before round 3, from the same start) plus 2e-6 rad, and below 1e-4 rad (measured: 4.65e-5
    against the Q30 path's 4.86e-5 — both the Q28 rounding of h, the systematic part)."""
    n1, n2, dt = 200, 60_000, 0.005
    t = np.arange(n2) * dt
    w = np.stack([2.0 * np.sin(0.31 * t + 0.3), 1.5 * np.cos(0.17 * t), 1.0 + np.sin(0.05 * t)], axis=1)
    g = np.concatenate([np.zeros((n1, 3)), np.rint(w * 1024)]).astype(np.int16)
    a = np.tile(np.array([0, 0, 10], np.int16), (n1 + n2, 1))
    m = np.tile(np.array([0, 20, -40], np.int16), (n1 + n2, 1))
    core = fw.Core(Settings(calib_s=1.0), "gyro", calibration={"gyr": _cal(1024), "acc": _cal(1000),
                                                                "mag": _cal(500)})
    raw = core.run_counts_raw(g, a, m, np.full(n1 + n2, 5000, np.uint32))
    qc = raw["q"].astype(np.int64)
    assert not (raw["flags"][n1] & 4)                          # calibration over
    half = (5000 * fx.C["DQ_US_TO_Q30_Q20"] + (1 << 20)) >> 21
    qn = qo = [int(v) for v in qc[n1 - 1]]
    qt = np.array(qn, float) / 2 ** 30
    err_new, err_old = [], []
    for i in range(n1, n1 + n2):
        gq = [int(v) * 8192 for v in g[i]]                    # counts/1024 rad/s in Q23, exact
        qn = fx.propagate_model(qn, gq, half)
        qo = fx.propagate_model(qo, gq, half, q30_path=True)
        assert qn == [int(v) for v in qc[i]], i
        wv = g[i] / 1024.0
        th = np.linalg.norm(wv) * dt
        qt = _qmul(qt, np.concatenate([[math.cos(th / 2)], math.sin(th / 2) * wv / max(np.linalg.norm(wv), 1e-300)]))
        if i % 500 == 0 or i == n1 + n2 - 1:
            for q, e in ((qn, err_new), (qo, err_old)):
                qv = np.array(q, float) / 2 ** 30
                e.append(2 * math.acos(min(1.0, abs(float(np.dot(qv / np.linalg.norm(qv), qt))))))
    assert max(err_new) <= max(err_old) + 2e-6 and err_new[-1] <= err_old[-1] + 2e-6, (max(err_new), max(err_old))
    assert max(err_new) < 1e-4, (max(err_new), max(err_old))
