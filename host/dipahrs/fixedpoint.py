"""Fixed-point facts shared by the C core and the host: Q formats, the settings ↔ C field map,
generated constants and tables, and bit-exact Python models of the core's primitives.

One source of truth: ``scripts/gen_core.py`` writes ``firmware/core/include/dipahrs/defaults.h``
(setting defaults, ranges and field ids, from :data:`dipahrs.reference.PARAMS` through
:data:`SETTINGS_MAP`), ``qconst.h`` and ``src/tables.c`` (from the formulas below);
``tests/test_core_generated.py`` checks the committed files are current. The binding
(:mod:`dipahrs.firmware`) converts a :class:`~dipahrs.reference.Settings` with the same map.

Formats (docs/FIXED_POINT.md has the full table):

* quaternions, unit vectors, rotation matrices, fractions: Q30 (1.0 = 2³⁰)
* calibrated gyroscope: rad/s Q23; accelerometer: m/s² Q16; magnetometer: its unit Q16
* angles: binary angle, int32 with 2³¹ = π ("BA")
* time: dt in µs (uint32); setting durations in ms
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# ---------------------------------------------------------------------------- formats
Q_GYR = 23          # calibrated gyroscope, rad/s
Q_ACC = 16          # calibrated accelerometer, m/s²
Q_MAG = 16          # calibrated magnetometer, calibration unit
Q_QUAT = 30
BA_PER_RAD = 2.0 ** 31 / math.pi
DT_MAX_US = 1_000_000
VEC_LIMIT = 2 ** 29            # calibrated vectors saturate to ±(2^29 − 1) in their Q format
DIP_NONE = -(2 ** 31)          # dip_dev value when the field is zero (no dip)
GAUSS_SIGMA = math.sqrt(4 * (256 * 256 - 1) / 12.0)

SENSORS = ("gyr", "acc", "mag")          # C order: DIPAHRS_SENSOR_GYR, _ACC, _MAG
SENSOR_Q = {"gyr": Q_GYR, "acc": Q_ACC, "mag": Q_MAG}


@dataclass(frozen=True)
class Field:
    """One C settings field: the PARAMS name it comes from and how the value is encoded."""

    param: str          # PARAMS name ("" for fields not in PARAMS)
    c_name: str         # field in dipahrs_settings_t
    ctype: str          # C type
    kind: str           # ms | q16 | q24 | int | bool | choice:<value> | dipref
    doc: str


# The order is the order of dipahrs_settings_t and of the field ids (DIPAHRS_FIELD_*).
SETTINGS_MAP = [
    Field("calib_s", "calib_ms", "uint32_t", "ms", "rest calibration duration, ms"),
    Field("gravity_mps2", "gravity_q16", "int32_t", "q16", "gravity, m/s² Q16"),
    Field("acc_tol_mps2", "acc_tol_q16", "int32_t", "q16", "quasistatic tolerance, m/s² Q16"),
    Field("tilt_source", "tilt_lowpass", "bool", "choice:lowpass", "tilt from the earth-frame low-passed accelerometer"),
    Field("acc_tau_s", "acc_tau_ms", "uint32_t", "ms", "accelerometer low-pass time constant, ms"),
    Field("acc_order", "acc_order", "uint16_t", "int", "accelerometer low-pass order: 1, or 2 cascaded stages of acc_tau/2"),
    Field("", "correct", "bool", "bool", "measurement update on (false: gyroscope dead reckoning, method 'gyro')"),
    Field("detection", "detection", "bool", "bool", "distortion detection on (false: method 'uncompensated')"),
    Field("n_sigma", "n_sigma_q24", "int32_t", "q24", "detection threshold, noise units Q24"),
    Field("norm_floor_frac", "norm_floor_frac_q24", "int32_t", "q24", "field-strength noise floor, fraction of the reference norm Q24"),
    Field("dip_floor_deg", "dip_floor_deg_q16", "int32_t", "q16", "dip noise floor, degrees Q16"),
    Field("dip_ref_deg", "dip_ref_deg_q16", "int32_t", "dipref", "fixed reference dip, degrees Q16 (used when dip_ref_fixed)"),
    Field("", "dip_ref_fixed", "bool", "bool", "use dip_ref_deg_q16 instead of the calibrated dip"),
    Field("k_scope", "k_heading", "bool", "choice:heading", "k scales the heading correction only (false: paper Eq. 20 blend)"),
    Field("sigma_tilt_rad_s", "sigma_tilt_q24", "int32_t", "q24", "particle spread about horizontal axes, rad/s Q24"),
    Field("sigma_heading_rad_s", "sigma_heading_q24", "int32_t", "q24", "particle spread about the vertical, rad/s Q24"),
    Field("anisotropic", "anisotropic", "bool", "bool", "anisotropic particle spread"),
    Field("k_min", "k_min_q24", "int32_t", "q24", "floor of the spread-shrink factor, Q24"),
    Field("particles", "particles", "uint16_t", "int", "number of particles (1..DIPAHRS_MAX_PARTICLES)"),
    Field("seed", "seed", "uint32_t", "int", "PRNG seed (1..2^32−1)"),
    Field("lik_eps_rel", "lik_eps_rel_q24", "int32_t", "q24", "likelihood regulariser, × spread, Q24"),
    Field("heading_gate_deg", "heading_gate_deg_q16", "int32_t", "q16", "heading-test gate, degrees Q16 (0 = off)"),
    Field("heading_tau_s", "heading_tau_ms", "uint32_t", "ms", "heading-innovation low-pass, ms"),
    Field("soft_sigma", "soft_sigma_q24", "int32_t", "q24", "deviation accompanying a heading alarm, noise units Q24"),
    Field("max_reject_s", "max_reject_ms", "uint32_t", "ms", "longest heading-test rejection, ms"),
    Field("mag_tau_s", "mag_tau_ms", "uint32_t", "ms", "earth-frame magnetometer low-pass, ms (0 = off)"),
    Field("lp_follow", "lp_follow", "bool", "bool", "low-pass states follow the posterior corrections"),
    Field("mag_hold", "mag_hold", "bool", "bool", "freeze the magnetometer low-pass while distorted"),
    Field("bias_tau_s", "bias_tau_ms", "uint32_t", "ms", "gyroscope-bias tracking time constant, ms (0 = off)"),
    Field("rest_gyr_rad_s", "rest_gyr_q24", "int32_t", "q24", "rest test: rate below this, rad/s Q24"),
    Field("rest_acc_mps2", "rest_acc_q16", "int32_t", "q16", "rest test: | |a| − g | within this, m/s² Q16"),
    Field("rest_min_s", "rest_min_ms", "uint32_t", "ms", "rest time before the bias is updated, ms"),
    Field("mag_lag_samples", "mag_lag_q24", "int32_t", "q24", "magnetometer lag, samples Q24"),
]
FIELD_BY_C = {f.c_name: f for f in SETTINGS_MAP}
FIELD_BY_PARAM = {f.param: f for f in SETTINGS_MAP if f.param}
# Field ids beyond the settings (dipahrs_set_calibration, dipahrs_update).
EXTRA_FIELDS = ["sensor", "offset", "sensitivity", "alignment", "dt"]


def encode(kind: str, value):
    """Physical value → C integer for one field kind (round half away from zero)."""
    if kind == "ms":
        return int(round(float(value) * 1000.0))
    if kind in ("q16", "dipref"):
        return 0 if value is None else int(round(float(value) * 65536.0))
    if kind == "q24":
        return int(round(float(value) * 16777216.0))
    if kind == "bool":
        return bool(value)
    if kind.startswith("choice:"):
        return value == kind.split(":", 1)[1]
    if kind == "int":
        return int(value)
    raise ValueError(kind)


def c_settings(settings, method: str = "proposed") -> dict:
    """A :class:`~dipahrs.reference.Settings` and a method → {C field: integer}."""
    out = {}
    for f in SETTINGS_MAP:
        if f.param:
            out[f.c_name] = encode(f.kind, getattr(settings, f.param))
    out["correct"] = method != "gyro"
    out["detection"] = bool(settings.detection) and method == "proposed"
    out["dip_ref_fixed"] = settings.dip_ref_deg is not None
    return out


def c_ranges(max_particles: int) -> dict:
    """{C field: (lo, hi)} for the numeric fields, from PARAMS' inclusive bounds."""
    from .reference.settings import PARAM_BY_NAME
    out = {}
    for f in SETTINGS_MAP:
        if not f.param or f.kind in ("bool",) or f.kind.startswith("choice:"):
            continue
        p = PARAM_BY_NAME[f.param]
        lo, hi = encode(f.kind if f.kind != "dipref" else "q16", p.lo), encode(f.kind if f.kind != "dipref" else "q16", p.hi)
        if f.c_name == "particles":
            hi = min(hi, max_particles)
        out[f.c_name] = (lo, hi)
    return out


# ---------------------------------------------------------------------------- constants
def _q30(v: float) -> int:
    return int(round(v * 2 ** 30))


CONSTANTS = {
    "DQ_TAN_PI_8_Q30": _q30(math.tan(math.pi / 8)),
    "DQ_COS_PI_16_Q30": _q30(math.cos(math.pi / 16)),
    "DQ_SIN_PI_16_Q30": _q30(math.sin(math.pi / 16)),
    "DQ_COS_3PI_16_Q30": _q30(math.cos(3 * math.pi / 16)),
    "DQ_SIN_3PI_16_Q30": _q30(math.sin(3 * math.pi / 16)),
    "DQ_TWO_OVER_PI_Q31": int(round(2 / math.pi * 2 ** 31)),
    "DQ_PI_OVER_2_Q30": _q30(math.pi / 2),
    "DQ_ASIN_C3": _q30(1 / 6), "DQ_ASIN_C5": _q30(3 / 40), "DQ_ASIN_C7": _q30(5 / 112),
    "DQ_ASIN_C9": _q30(35 / 1152),
    "DQ_SIN_C3": _q30(-1 / 6), "DQ_SIN_C5": _q30(1 / 120), "DQ_SIN_C7": _q30(-1 / 5040),
    "DQ_COS_C2": _q30(-1 / 2), "DQ_COS_C4": _q30(1 / 24), "DQ_COS_C6": _q30(-1 / 720),
    "DQ_COS_C8": _q30(1 / 40320),
    # particle loop: 1/(2σ_g) in Q38 (σ_g = Irwin–Hall std), and the bound factors of |f|
    "DQ_INV_2SG_Q38": int(round(2 ** 38 / (2 * GAUSS_SIGMA))),
    "DQ_FBOUND_K1_Q24": int(math.ceil(1.75 * 510 / (2 * GAUSS_SIGMA) * 2 ** 24)),
    "DQ_FBOUND_K2_Q24": int(math.ceil(1.75 * 510 * math.sqrt(3) / (2 * GAUSS_SIGMA) * 2 ** 24)),
    # dt µs → s Q30: dt_q30 = (dt_us · K) >> 20
    "DQ_US_TO_Q30_Q20": int(round(2 ** 50 / 1e6)),
    # degrees Q16 → BA: ba = deg_q16 · 2^31 / (180 · 2^16) = deg_q16 · 2^15 / 180
}


def invsqrt_seed_table() -> list:
    """192 seeds z0 = 1/(2√x) at the interval midpoints x = (i + 64.5)/256, Q15."""
    return [int(round(2 ** 15 / (2 * math.sqrt((i + 64.5) / 256.0)))) for i in range(192)]


def cos_sin_pi8() -> tuple:
    c = [_q30(math.cos(n * math.pi / 8)) for n in range(16)]
    s = [_q30(math.sin(n * math.pi / 8)) for n in range(16)]
    return c, s


def recip_table() -> list:
    return [0] + [int(round(2 ** 30 / n)) for n in range(1, 65)]


# ---------------------------------------------------------------------------- bit-exact models
INT32_MIN, INT32_MAX = -(2 ** 31), 2 ** 31 - 1


def sat32(x: int) -> int:
    return max(INT32_MIN, min(INT32_MAX, x))


def mul_q(a: int, b: int, n: int) -> int:
    """floor((a·b + 2^(n−1)) / 2^n), saturated to int32 (mul.h's Q products, general n)."""
    return sat32((a * b + (1 << (n - 1))) >> n)


def sum_q30(a, b, neg: int = 0) -> int:
    """dq_sum_q30: Σ ±floor(a_i·b_i / 2^16) (term i subtracted when bit i of neg is set),
    then one rounding: floor((S + 2^13) / 2^14), saturated to int32."""
    s = 0
    for i, (x, y) in enumerate(zip(a, b)):
        t = (x * y) >> 16
        s = s - t if (neg >> i) & 1 else s + t
    return sat32((s + (1 << 13)) >> 14)


def mul_q15_16(a: int, b: int) -> int:
    return max(-32768, min(32767, (a * b + (1 << 14)) >> 15))


def asr(x: int, n: int) -> int:
    return x >> n


def rshr(x: int, n: int) -> int:
    return (x + (1 << (n - 1))) >> n


def shift(x: int, s: int) -> int:
    if s >= 0:
        return sat32(x << s)
    if s < -31:
        return 0
    return rshr(x, -s)


_SEED = invsqrt_seed_table()


def invsqrt_q30(x: int) -> int:
    i = x >> 22
    i = 0 if i < 64 else (191 if i > 255 else i - 64)
    z = _SEED[i] << 15
    for _ in range(2):
        t = mul_q(z, z, 30)
        t = mul_q(x, t, 30)
        z = mul_q(z, 3 * (1 << 29) - 2 * t, 30)
    return z


def invsqrt_u16(m: int) -> int:
    i = m >> 8
    i = 0 if i < 64 else i - 64
    z0 = _SEED[i]
    zz = (z0 * z0 + 16384) >> 15
    xzz = (m * zz + 32768) >> 16
    h = max(0, 3 * 16384 - 2 * xzz)
    z1 = (z0 * h + 16384) >> 15
    return min(z1, 32768)


def unit_n(v):
    """(unit Q30 list, norm) — model of the C unit_n."""
    m = max(abs(x) for x in v)
    if m == 0:
        return [0] * len(v), 0
    s = 29 - m.bit_length()
    w = [shift(x, s) for x in v]
    n2s = sum(x * x for x in w)
    if n2s >= (1 << 58):
        n2x, k, kn = (n2s + (1 << 29)) >> 30, 29, 29
    else:
        n2x, k, kn = (n2s + (1 << 27)) >> 28, 28, 30
    z = invsqrt_q30(n2x)
    u = [mul_q(x, z, k) for x in w]
    norm = mul_q(n2x, z, kn)
    return u, shift(norm, -s)


def u2s(x: int) -> int:
    x &= 0xFFFFFFFF
    return x - (1 << 32) if x >= (1 << 31) else x


C = CONSTANTS
_COS8, _SIN8 = cos_sin_pi8()


def _asin_small(s: int) -> int:
    s2 = mul_q(s, s, 30)
    p = C["DQ_ASIN_C9"]
    for c in ("DQ_ASIN_C7", "DQ_ASIN_C5", "DQ_ASIN_C3"):
        p = mul_q(p, s2, 30) + C[c]
    p = mul_q(p, s2, 30) + (1 << 30)
    return mul_q(p, s, 30)


def atan2_ba(y: int, x: int) -> int:
    if x == 0 and y == 0:
        return 0
    (c, s), _ = unit_n([x, y])
    off, neg, swap = 0, False, False
    if c < 0:
        c, s, off = -c, -s, 1 << 31
    if s < 0:
        s, neg = -s, True
    if s > c:
        c, s, swap = s, c, True
    if s > mul_q(c, C["DQ_TAN_PI_8_Q30"], 30):
        cb, sb, base = C["DQ_COS_3PI_16_Q30"], C["DQ_SIN_3PI_16_Q30"], 3 << 27
    else:
        cb, sb, base = C["DQ_COS_PI_16_Q30"], C["DQ_SIN_PI_16_Q30"], 1 << 27
    t = mul_q(s, cb, 30) - mul_q(c, sb, 30)
    th = base + mul_q(_asin_small(t), C["DQ_TWO_OVER_PI_Q31"], 31)
    if swap:
        th = (1 << 30) - th
    return u2s(off + (-th if neg else th))


def asin_ba(s: int) -> int:
    """dq_asin_ba: atan2_fast_ba(s, c), c = floor(m16·invsqrt_u16(m16) / 2^h) (engineer G; the
    model is asin_fast_ba at the end)."""
    return asin_fast_ba(s)


def sincos_ba(a: int):
    ua = a & 0xFFFFFFFF
    n = ((ua + (1 << 27)) >> 28) & 15
    r = u2s(ua - (n << 28))
    rr = mul_q(r, C["DQ_PI_OVER_2_Q30"], 30)
    r2 = mul_q(rr, rr, 30)
    p = C["DQ_SIN_C7"]
    p = mul_q(p, r2, 30) + C["DQ_SIN_C5"]
    p = mul_q(p, r2, 30) + C["DQ_SIN_C3"]
    p = mul_q(p, r2, 30) + (1 << 30)
    sr = mul_q(p, rr, 30)
    p = C["DQ_COS_C8"]
    p = mul_q(p, r2, 30) + C["DQ_COS_C6"]
    p = mul_q(p, r2, 30) + C["DQ_COS_C4"]
    p = mul_q(p, r2, 30) + C["DQ_COS_C2"]
    cr = mul_q(p, r2, 30) + (1 << 30)
    c = mul_q(cr, _COS8[n], 30) - mul_q(sr, _SIN8[n], 30)
    s = mul_q(sr, _COS8[n], 30) + mul_q(cr, _SIN8[n], 30)
    return c, s


def isqrt64(x: int) -> int:
    return math.isqrt(x)


# ---------------------------------------------------------------------------- measurement (engineer C)
ATF_A = (-357906014, 214386406, -147829618, 82962426)   # P(u) ≈ (atan(t)/t − 1)/u, Q30: a0..a3


def atan2_fast_ba(y: int, x: int) -> int:
    """Model of dq_atan2_fast_ba: fold, halve while den >= 2^28, π/4 rotation when
    5·num > 2·den, t = floor(num·2^24/den), θ = t + t·u·P(u) (u = t² in Q17), BA."""
    ax, ay = abs(x), abs(y)
    if ax == 0 and ay == 0:
        return 0
    swap = ay > ax
    num, den = (ax, ay) if swap else (ay, ax)
    while den >= 1 << 28:
        num, den = num >> 1, den >> 1
    rot = num * 5 > den * 2
    if rot:
        num, den = den - num, den + num
    t = (num << 24) // den
    t17 = t >> 7
    u17 = (t17 * t17) >> 17
    p = ATF_A[3]
    for k in range(4):
        p = rshr(mul_q(p, u17, 15), 2)
        if k < 3:
            p += ATF_A[2 - k]
    t30 = t << 6
    r30 = t30 + mul_q(t30, p, 30)
    th = mul_q(r30, C["DQ_TWO_OVER_PI_Q31"], 31)
    if rot:
        th = (1 << 29) - th
    if swap:
        th = (1 << 30) - th
    if x < 0:
        th = (1 << 31) - th
    if y < 0:
        th = -th
    return u2s(th)


def quat_mul(a, b):
    """dq_quat_mul: four 4-term dq_sum_q30 sums (b permuted per output, signs as masks)."""
    p1 = [b[1], b[0], b[3], b[2]]
    p2 = [b[2], b[3], b[0], b[1]]
    p3 = [b[3], b[2], b[1], b[0]]
    return [sum_q30(a, b, 0x0E), sum_q30(a, p1, 0x08), sum_q30(a, p2, 0x02), sum_q30(a, p3, 0x04)]


def quat_normalize(q):
    """dq_quat_normalize: Newton step for |q| near 2^-k (k <= 2), else unit_n (zero → identity)."""
    x = sum_q30(q[:3], q[:3]) + mul_q(q[3], q[3], 30)
    k = 0
    while x < (1 << 29) and k < 2:
        x, k = x << 2, k + 1
    if (1 << 30) - 65535 <= x <= (1 << 30) + 65535:
        z = (1 << 30) + shift((1 << 30) - x, -1)
        return [mul_q(v << k, z, 30) for v in q]
    u, n = unit_n(q)
    if n == 0 and not any(u):
        return [1 << 30, 0, 0, 0]
    return u


def quat_rot_z_mul(angle_ba: int, q):
    """quat_rot_z_mul (measure.c): (cos ½a, 0, 0, sin ½a) ⊗ q by the halved series and
    doublings."""
    a = mul_q(angle_ba >> 1, C["DQ_PI_OVER_2_Q30"], 30)
    k = 0
    while abs(a) >= 1 << 25:
        a = shift(a, -1)
        k += 1
    a2 = mul_q(a, a, 30)
    a2s = mul_q(a2, C["DQ_ASIN_C3"], 30)
    p = mul_q(a2, a2s, 30)
    c = (1 << 30) - shift(a2, -1) + shift(p, -2)
    s = a - mul_q(a, a2s, 30)
    for _ in range(k):
        s2 = mul_q(c, s, 30)
        ss = mul_q(s, s, 30)
        c = (1 << 30) - ss - ss
        s = 2 * s2
    out = []
    for i in range(4):
        t = mul_q(s, q[3 - i], 30)
        out.append(mul_q(c, q[i], 30) + (-t if i < 2 else t))
    return out


TILT_SMALL = 1 << 25


def tilt_small_T(up):
    """measure_tilt's small-tilt T = (t0, t1, t2, 0) (Q30), or None outside its bound."""
    ux, uy, uz = up
    if not (uz > 0 and abs(ux) < TILT_SMALL and abs(uy) < TILT_SMALL):
        return None
    g = (1 << 30) + shift(mul_q(ux, ux, 30) + mul_q(uy, uy, 30), -3)
    t1 = mul_q(uy, g, 31)
    t2 = -mul_q(ux, g, 31)
    x = mul_q(t1, t1, 30) + mul_q(t2, t2, 30)
    t0 = (1 << 30) - shift(x, -1) - shift(mul_q(x, x, 30), -3)
    return [t0, t1, t2, 0]


def measure_tilt_small(q_prior, up):
    """measure_tilt on its small-tilt path: the 16-bit T ⊗ q⁻ (engineer G: tilt_th16 +
    tilt_mul16), None where measure_tilt takes the exact normalisation."""
    th = tilt_th16(up)
    return None if th is None else tilt_mul16(th, q_prior)


# ------------------------------------------------- particle loop helpers (engineer F, round 2)
def pf_norm16(v):
    """pf.c norm16: v > 0 (uint32) → (m, x), m = the top 16 bits (truncating), v ≈ m·2^x."""
    x = v.bit_length() - 16
    return (v >> x if x >= 0 else v << -x), x


def pf_align(lm, lx, xmax):
    """pf.c pf_align: l_j = floor(L_j / 2^(xmax − x_j)) (0 for a difference >= 16) and
    W = Σ l_j (exact). Returns (aligned list, W)."""
    out = [l if xmax == x else (0 if xmax - x >= 16 else (l * (1 << (16 - (xmax - x)))) >> 16)
           for l, x in zip(lm, lx)]
    return out, sum(out)


def pf_macs_sum(g, l):
    """pf.c pf_macs_sum(g + k, l, n): Σ_j g[3j + k]·l_j, exact, for k = 0, 1, 2."""
    n = len(l)
    return [sum(g[3 * j + k] * l[j] for j in range(n)) for k in range(3)]


# ------------------------------------------------ measurement, round 2 (engineer G), bit-exact
def tilt_th16(up):
    """measure_tilt's 16-bit T (tilt_th16, measure.c) from u: [h_1, h_2, d_16], or None (the
    Q30 series then, or outside the small-tilt bound)."""
    ux, uy, uz = up
    if not (uz > 0 and abs(ux) < TILT_SMALL and abs(uy) < TILT_SMALL):
        return None
    x16, y16 = rshr(ux, 10), rshr(uy, 10)
    if max(abs(x16), abs(y16)) > 32767:
        return None
    c = (x16 * x16 + y16 * y16) >> 16
    h1 = y16 + rshr(y16 * c, 27)
    h2 = -(x16 + rshr(x16 * c, 27))
    if max(abs(h1), abs(h2)) > 32767:
        return None
    xh = (h1 * h1 + h2 * h2) >> 15
    d = ((xh + 1) >> 1) + ((xh * xh + (1 << 29)) >> 30)
    return [h1, h2, (min(d, 32767) + 32) >> 6]      # d_21 (round 3: Q21)


def tilt_mul16(th, q):
    """tilt_mul16 (measure.c) on measure_tilt's th = [h_1, h_2, d_21] (round 3, engineer C:
    d in Q21 in the one sum per component): q + floor((Σ q̂_k·h_j − q̂_i·d_21 + 2^5) / 2^6)."""
    h1, h2, d = th
    c = [max(-32768, min(32767, rshr(v, 15))) for v in q]
    s = [-c[1] * h1 - c[2] * h2 - c[0] * d, c[0] * h1 + c[3] * h2 - c[1] * d,
         c[0] * h2 - c[3] * h1 - c[2] * d, c[2] * h1 - c[1] * h2 - c[3] * d]
    return [q[i] + ((s[i] + 32) >> 6) for i in range(4)]


def asin_fast_ba(s: int) -> int:
    """dq_asin_ba (qmath.c, engineer G): atan2_fast_ba(s, c) with c = floor(m16·invsqrt_u16(m16) / 2^h)."""
    s = max(-(1 << 30), min(1 << 30, s))
    t = (1 << 30) - mul_q(s, s, 30)
    c = 0
    if t > 0:
        h = 0
        while t < (1 << 28):
            t *= 4
            h += 1
        m16 = min(65535, t >> 14)
        c = (m16 * invsqrt_u16(m16)) >> h
    return atan2_fast_ba(s, c)


# --------------------------------------- input side, round 3 (engineer D, wip/in3), bit-exact
VEC_LIMIT = (1 << 29) - 1


def calib_split(m: int):
    """calib_set_sensor's storage of a matrix entry (|m| < 2^28): m = mh·2^14 + ml, ml in [0, 2^14)."""
    return m >> 14, m & 0x3FFF


def calib_apply_model(mh, ml, b, sh: int, counts):
    """calib_apply (calib.c / dq__msp430_calib3): per row, A = Σ mh·c, B = Σ ml·c (int32),
    R = floor((A + floor((B + 2^14) / 2^14)) / 2) = round half up of Σ m·c / 2^15, then
    clamp(dq_shift32(R − b_i, shift), ±VEC_LIMIT)."""
    out = []
    for i in range(3):
        a = sum(mh[3 * i + j] * counts[j] for j in range(3))
        bb = sum(ml[3 * i + j] * counts[j] for j in range(3))
        acc = ((a + ((bb + (1 << 14)) >> 14)) >> 1) - b[i]
        if sh != 0:
            acc = shift(acc, sh)
        out.append(max(-VEC_LIMIT, min(VEC_LIMIT, acc)))
    return out


def lowpass3(hi, lo, x, alpha):
    """filter.c's lowpass (dq__msp430_lowpass3): state hi + lo/2^30, lo in [0, 2^30):
    t = lo + sat32(x − hi)·alpha (exact), hi ← sat32(hi + floor(t / 2^30)), lo ← t mod 2^30
    (the C's 32-bit halves give these values: lo + d·alpha's low word carries into the high)."""
    nh, nl = [], []
    for h, l, v in zip(hi, lo, x):
        t = (l & 0xFFFFFFFF) + sat32(v - h) * alpha
        nh.append(sat32(h + (t >> 30)))
        nl.append(t & 0x3FFFFFFF)
    return nh, nl


def _s16(x: int) -> int:
    x &= 0xFFFF
    return x - 0x10000 if x & 0x8000 else x


def quat_add_mul14(q, r):
    """filter.c's quat_add_mul14 (dq__msp430_quat_add_mul14): qq = q + q ⊗ r / 2^30 with
    q_i = 2^16·a_i + e_i (a_i = round(q_i / 2^16)), r_j = rh_j·2^14 + rl_j; per output
    A = Σ ±a·rh, B = Σ ±a·rl, C = Σ ±e·rh and qq_k = q_k + A_k + round(C_k / 2^16) +
    floor((B_k + 2^13) / 2^14) (the domain: |r_j| < 2^24, near-unit q)."""
    a = [_s16(rshr(x, 16)) for x in q]
    e = [_s16(x) for x in q]                 # q − 2^16·a: the low word, signed
    rh = [_s16(x >> 14) for x in r]
    rl = [x & 0x3FFF for x in r]
    sg = [(1, -1, -1, -1), (1, 1, 1, -1), (1, -1, 1, 1), (1, 1, -1, 1)]
    out = []
    for k in range(4):
        idx = [i ^ k for i in range(4)]      # the quaternion product's r_{i xor k}
        A = sum(sg[k][i] * a[i] * rh[idx[i]] for i in range(4))
        B = sum(sg[k][i] * a[i] * rl[idx[i]] for i in range(4))
        C = sum(sg[k][i] * e[i] * rh[idx[i]] for i in range(4))
        out.append(u2s((q[k] + A + rshr(C, 16) + ((B + 8192) >> 14)) & 0xFFFFFFFF))
    return out


def propagate_model(q, gyr_q23, half_dt_q30: int, q30_path: bool = False):
    """filter.c's propagate (bit-exact): h = ½ω·dt in Q28; all |h_i| < 2^22: the small-angle
    path (16-bit δ and c, quat_add_mul14), else (or q30_path=True: the model of the Q30 path
    the small angles took before round 3) p from Q30 products and quat_mul; then the near-unit
    normalisation (none for |g| <= 16, a Newton step for |g| < 2^14) or quat_normalize."""
    hmax = 429496730
    small, h = True, []
    for x in gyr_q23:
        v = mul_q(x, half_dt_q30 * 32, 30) if half_dt_q30 < (1 << 26) else mul_q(x, half_dt_q30, 25)
        if abs(v) >= (1 << 22):
            small = False
            v = max(-hmax, min(hmax, v))
        h.append(v)
    if small and not q30_path:
        a = [_s16(rshr(x, 8)) for x in h]
        h40 = sum(x * x for x in a)
        k = mul_q15_16(_s16(rshr(h40, 16)), 21845)
        qq = quat_add_mul14(q, [-rshr(h40, 11)] + [x * 4 - rshr(ai * k, 16) for x, ai in zip(h, a)])
    else:
        hh = sum(mul_q(2 * x, 2 * x, 30) for x in h)
        s = (1 << 28) - mul_q(hh, 178956971, 30)
        p = [(1 << 28) - (hh >> 1) - (hh & 1)] + [mul_q(4 * x, s, 30) for x in h]
        if hh >= (1 << 24):
            return quat_normalize(quat_mul(q, p))
        qq = quat_mul(q, [4 * x for x in p])
    g = sum_q30(qq[1:], qq[1:]) + mul_q(qq[0], qq[0], 30) - (1 << 30)
    if -16 <= g <= 16:
        return qq
    if -16384 < g < 16384:
        return [x - mul_q(x, g, 31) for x in qq]
    return quat_normalize(qq)
# ------------------------------- rotations, round 3: Q15 matrices (engineer B, wip/rot3), bit-exact
def _sat16(x: int) -> int:
    return max(-32768, min(32767, x))


def _wrap32(x: int) -> int:
    return ((x + (1 << 31)) & 0xFFFFFFFF) - (1 << 31)


def rotmat14(q):
    """dq_rotmat14: R(q) as a Q14 int16 matrix from q's Q15 rounding (see qmath.h)."""
    w, x, y, z = (_sat16((v + (1 << 14)) >> 15) for v in q)
    half = 1 << 29
    h = [half - y * y - z * z, x * y - w * z, x * z + w * y,
         x * y + w * z, half - x * x - z * z, y * z - w * x,
         x * z - w * y, y * z + w * x, half - x * x - y * y]
    return [(_wrap32(v) + (1 << 14)) >> 15 for v in h]


def rot16(m, v, ctl=14):
    """dq_rot16: [v +] M·v·2^-q (q = ctl & 0xFF in 14..30), exact by the vh/vl split of v (of
    floor(v / 2) when some |v_i| >= 2^29) — see qmath.h."""
    q = ctl & 0xFF
    h = 0 if all(-(1 << 29) <= x < (1 << 29) for x in v) else 1
    vv = [x >> h for x in v]
    vh = [((x >> 14) + (1 << 15)) % (1 << 16) - (1 << 15) for x in vv]
    vl = [x & 0x3FFF for x in vv]
    out = []
    for i in range(3):
        a = _wrap32(sum(m[3 * i + j] * vl[j] for j in range(3)))
        b = _wrap32(sum(m[3 * i + j] * vh[j] for j in range(3)))
        d = _wrap32((_wrap32(b + (_wrap32(a + (1 << (q - 1))) >> 14)) >> (q - 14)) << h)
        out.append(_wrap32(v[i] + d) if ctl & 0x100 else d)
    return out


def lpc16(qp, qm):
    """dq_lpc16: (ctl, E) — E = R(c) − I of c = q⁺ ⊗ q⁻* from 16-bit products (see qmath.h);
    ctl 0xFFFF (|q⁺ − q⁻| too large, E None) or 0 (c = identity, E None)."""
    d = [_wrap32(a - b) for a, b in zip(qp, qm)]
    mx = 0
    for x in d:
        mx |= abs(x)
    if mx >= 1 << 22:
        return 0xFFFF, None
    if mx == 0:
        return 0, None
    sd = max(0, mx.bit_length() - 14)
    md = [(x + ((1 << sd) >> 1)) >> sd for x in d]
    p = [_sat16((x + (1 << 14)) >> 15) for x in qm]
    c = [p[0] * md[1] + p[2] * md[3] - md[0] * p[1] - md[2] * p[3],
         p[0] * md[2] + p[3] * md[1] - md[0] * p[2] - md[3] * p[1],
         p[0] * md[3] + p[1] * md[2] - md[0] * p[3] - md[1] * p[2]]
    x, y, z = ((t + 32768) >> 16 for t in c)
    if x == 0 and y == 0 and z == 0:
        return 0, None
    k = 29 - sd

    def r(t):
        return (t + (1 << (k - 1))) >> k
    e = [-r(y * y + z * z), r(x * y) - z, r(x * z) + y,
         r(x * y) + z, -r(x * x + z * z), r(y * z) - x,
         r(x * z) - y, r(y * z) + x, -r(x * x + y * y)]
    return (28 - sd) | 0x100, e


# ------------------------------------------------ measurement chain, round 3 (engineer C), bit-exact
def vec16(v, want_norm=True):
    """vec16 of qmath.c: (u, r) with u from 16-bit mantissas and r = |v| (want_norm) or 1; zero → ([0]*3, 0)."""
    m = max(abs(x) for x in v)
    if m == 0:
        return [0, 0, 0], 0
    bl = m.bit_length()
    if bl >= 16:
        h = [max(-32767, min(32767, ((x >> (bl - 16)) + 1) >> 1)) for x in v]
    else:
        h = [x << (15 - bl) for x in v]
    n2 = sum(x * x for x in h)
    e = 1 if n2 < (1 << 30) else 0
    n2 <<= 2 * e
    m16 = n2 >> 16
    z = invsqrt_u16(m16)
    u = [(x * z) << e for x in h]
    if not want_norm:
        return u, 1
    s0 = min(65535, (m16 * z) >> 14)
    e16 = (n2 - s0 * s0) >> 6                 # |·| < 2^14 (exhaustive, tests)
    s1 = 4 * s0 + ((e16 * z + (1 << 22)) >> 23)
    k = bl - 17 - e
    if k < 0:
        return u, (s1 + (1 << (-k - 1))) >> (-k)
    return u, min(s1 << k, 2 ** 31 - 1)


def vec3_norm16(v):
    """dq_vec3_norm16: (u, |v|)."""
    return vec16(v, True)


def vec3_dir(v):
    """dq_vec3_dir (qmath.c, round 3): (u, nonzero) — vec16's u, no norm."""
    return vec16(v, False)


# ---- engineer D2, round 4: the magnetometer lag step in 16x16 products --------------------

def lag16(mag, gyr_q23, lag_dt_q30):
    """filter.c's lag16 (dq__msp430_lag16): None when |lag_dt| >= 2^25 or some |f_i| > 32766
    (the Q30 path runs), else the new mag (lag_dt = 0: mag as it is); nlag = −lag_dt. f = floor((ω·nlag + 2^36) / 2^37) (φ = −ω·lag·dt in Q16 rad), v = 2^16·h
    + e (h = round(v / 2^16) half up, e the signed low word), s = A + floor((C + 2^15) / 2^16),
    t = floor((A' + floor((C' + 2^16) / 2^16)) / 2) (A = f_i h_j − f_j h_i, C the same with e),
    mag_k = clamp(mag_k + s_k + t_k, ±VEC_LIMIT)."""
    if lag_dt_q30 == 0:
        return list(mag)
    if abs(lag_dt_q30) >= (1 << 25):
        return None
    f = [(-w * lag_dt_q30 + (1 << 36)) >> 37 for w in gyr_q23]
    if any(abs(x) > 32766 for x in f):
        return None

    def cross(v, rnd):
        h = [rshr(x, 16) for x in v]
        e = [_s16(x) for x in v]
        out = []
        for k in range(3):
            i, j = (k + 1) % 3, (k + 2) % 3
            c = f[i] * e[j] - f[j] * e[i]
            out.append(f[i] * h[j] - f[j] * h[i] + ((c + rnd) >> 16))
        return out
    s = cross(mag, 1 << 15)
    t = cross(s, 1 << 16)
    return [max(-VEC_LIMIT, min(VEC_LIMIT, m + a + (b >> 1))) for m, a, b in zip(mag, s, t)]


def norm_g(q):
    """filter.c's norm_g (dq__msp430_norm_g): dq_dot3_q30(q[1:], q[1:]) + dq_mul_s32_s32_q30(
    q0, q0) − 2^30, modulo 2^32 (propagate's g = |q|² − 1 in Q30)."""
    return u2s((sum_q30(q[1:], q[1:]) + mul_q(q[0], q[0], 30) - (1 << 30)) & 0xFFFFFFFF)


# ---- field vector, round 4 (engineer B2, wip/det4) ---------------------------------------------

def unit_sq2x(w):
    """det_msp430.S dq__msp430_unit_w's value (unit_n's sum of squares of the shifted
    w_i, |w_i| <= 2^29): S = Σ w_i²;
    S >= 2^58: floor((S + 2^29) / 2^30) | 2^31 (k = 29), else floor((S + 2^27) / 2^28)."""
    s = sum(x * x for x in w)
    if s >= (1 << 58):
        return ((s + (1 << 29)) >> 30) | (1 << 31)
    return (s + (1 << 27)) >> 28


def rest_d2(d):
    """track_bias's rest statistic Σ floor(((128·d_i)² + 2^29) / 2^30) (the Q30 products)."""
    return sum(((128 * x) * (128 * x) + (1 << 29)) >> 30 for x in d)


def rest_d2_16(d):
    """The same statistic from 16×16 products (filter.c, round 4): |d| = h·2^16 + l,
    h²·2^16 + 2·h·l + floor((l² + 2^15) / 2^16) per component."""
    t = 0
    for x in d:
        a = abs(x)
        h, lo = a >> 16, a & 0xFFFF
        t += ((lo * lo + 0x8000) >> 16) + 2 * h * lo + ((h * h) << 16)
    return t


# ---- engineer A2 (round 4): pf.c's per-sample batch conversions (pf_shiftn, pf_q15n) ----------

def pf4_wrap(v, bits):
    """v modulo 2^bits as a signed integer (two's complement)."""
    m = 1 << bits
    v %= m
    return v - m if v >= m >> 1 else v


def pf4_shift(x, s):
    """pf.c's pf_shift (per value of pf_shiftn): s >= 0: x·2^s modulo 2^32; −31 <= s < 0:
    floor((x + 2^(k−1)) / 2^k), k = −s (round half up); s < −31: 0."""
    if s >= 0:
        return pf4_wrap(x << s, 32)
    if s < -31:
        return 0
    k = -s
    return (x + (1 << (k - 1))) >> k


def pf4_rshr15_sat16(x, sym=False):
    """rshr15_sat16 (Q30 → Q15: floor((x + 2^14) / 2^15), saturated to int16), sym: −2^15 →
    −(2^15 − 1) (rshr15_sym16); |x| < 2^31 − 2^14."""
    r = max(-32768, min(32767, (x + (1 << 14)) >> 15))
    return -32767 if sym and r == -32768 else r


_PF4_GK = (0, 3, 5, 6, 0, 1, 2, 4, 0)


def pf4_gmat(h):
    """pf.c's pf_gmat: G_ik = rshr15_sat16(a_t·K_ik + kw_i·u_k) from h = (e_w, −e_x, −e_y, −e_z,
    e_x, e_y, e_z, kw_0..2, u_0..2, a_t); K's rows h[0, 3, 5], h[6, 0, 1], h[2, 4, 0]."""
    return [pf4_rshr15_sat16(h[13] * h[_PF4_GK[3 * i + k]] + h[7 + i] * h[10 + k])
            for i in range(3) for k in range(3)]
