"""The field vector and the rest test after round 4 (engineer B2): unit_n's exact sum of
shift and squares in MSP430 assembly (det_msp430.S, dq__msp430_unit_w), dq_vec3_unit_z (|v| and u_z as
dq_vec3_unit gives them) and track_bias's 16×16 form of the rest statistic — the same values
as before, checked against the Python models (dipahrs.fixedpoint) and in the simulated
MSP430F1611."""
import random

import numpy as np

from dipahrs import fixedpoint as fx
from msp430_support import mcu_build  # noqa: F401  (the session build of the MSP430 images)

DET_WORDS = 34
REST_GYR_Q23_MAX = 1 << 23          # settings: rest_gyr_q24 <= 2^24, rest_gyr_q23 = rest_gyr_q24 / 2


def test_rest_statistic_16bit_form_is_exact_for_every_admissible_d():
    """floor((a² + 2^15) / 2^16) == h²·2^16 + 2hl + floor((l² + 2^15) / 2^16) for every
    a = |d| < 2^23 (exhaustive), and the Q30 product of 128·d gives the same value."""
    a = np.arange(REST_GYR_Q23_MAX, dtype=np.int64)
    h, lo = a >> 16, a & 0xFFFF
    fast = ((lo * lo + 0x8000) >> 16) + 2 * h * lo + ((h * h) << 16)
    exact = (a * a + (1 << 15)) >> 16
    assert np.array_equal(fast, exact)
    q30 = ((128 * a) * (128 * a) + (1 << 29)) >> 30        # < 2^60: fits int64
    assert np.array_equal(q30, exact)
    assert int(fast.max()) < (1 << 30)                      # three terms fit the uint32 sum
    rng = random.Random(4)
    for _ in range(2000):
        d = [rng.randrange(-REST_GYR_Q23_MAX + 1, REST_GYR_Q23_MAX) for _ in range(3)]
        assert fx.rest_d2_16(d) == fx.rest_d2(d) < 2 ** 32


def _s32(x):
    return [x & 0xFFFF, (x >> 16) & 0xFFFF]


def _det_cases():
    rng = random.Random(20264)
    top = 1 << 29
    cases = []
    # boundaries of the k choice (S = 2^58), the extremes and the signs
    ws = [[top, 0, 0, 0], [top - 1, 0, 0, 0], [-top, 0, 0, 0], [top, top, top, top],
          [-top, top, -top, top], [top, top, top, 0], [1 << 28, 0, 0, 0], [(1 << 28) - 1, 0, 0, 0],
          [0, 0, 0, 0], [1, -1, 0xFFFF, -0x10000], [0x1FFFFFFF, -0x1FFFFFFF, 0x10000, -0xFFFF]]
    for w in ws:
        for n in (1, 2, 3, 4):
            cases.append((w, n))
    for _ in range(500):
        n = rng.choice((2, 3, 4))
        m = rng.randrange(1 << 28, top + 1)
        w = [rng.randrange(-top, top + 1) for _ in range(4)]
        w[rng.randrange(n)] = m * rng.choice((1, -1))       # max |w_i| in [2^28, 2^29] (unit_n's)
        cases.append((w, n))
    for _ in range(100):                                    # around S = 2^58
        n = rng.choice((2, 3, 4))
        w0 = rng.randrange(1 << 28, top)
        rest = (1 << 58) - w0 * w0
        w1 = int(rest ** 0.5) + rng.randrange(-3, 4)
        w = [w0, max(0, min(top, w1)), 0, 0]
        cases.append((w, n))
    vs = []
    for i, (w, n) in enumerate(cases):
        bl = rng.choice((1, 8, 15, 16, 17, 20, 24, 28, 29))
        v = [rng.randrange(-(1 << bl) + 1, 1 << bl) for _ in range(3)]
        if i % 17 == 0:
            v = [0, 0, 0]
        elif i % 13 == 0:
            v = [0, 0, rng.choice((1, -1)) * (1 << bl)]
        vs.append(v)
    out = []
    for i, ((w, n), v) in enumerate(zip(cases, vs)):
        sh = 0 if i % 3 == 0 else rng.choice((1, 5, 9, 13, 15, 16, 17, 20, 27, 28))
        out.append(([x >> sh for x in w], n, v, sh, _rest_case(rng, i),   # |(x >> sh)·2^sh| <= 2^29
                    _ratio_case(rng, i)))
    return out


def _ratio_case(rng, i):
    """(n, d) for detect.c's dq__ratio_quotient: quotients 0..127 (its seven steps), around
    128·d (the delegation), d up to and beyond 2^25, d = 0, n up to 2^32 − 1."""
    k = i % 8
    if k == 7:
        return rng.choice(((rng.getrandbits(32), 0), (0, 0), (0xFFFFFFFF, 1), (0xFFFFFFFF, (1 << 25) - 1),
                           (rng.getrandbits(32), (1 << 25) + rng.randrange(1 << 20)),
                           (rng.getrandbits(32), rng.randrange(1 << 25, 1 << 32))))
    d = rng.randrange(1, 1 << rng.choice((1, 8, 16, 20, 24, 25)))
    if k == 6:
        return 128 * d + rng.randrange(-2, 3), d
    return min(0xFFFFFFFF, d * rng.randrange(128) + rng.randrange(d)), d


def _rest_case(rng, i):
    """(g, b, rg) for dq__msp430_rest_d2: rg up to the settings' 2^23, |d| around rg (below,
    at, above), small |d| (h = 0), negative d, |g|, |b| < 2^29."""
    rg = rng.choice((1 << 23, (1 << 23) - 1, 293601, 65536, 65535, 1000, rng.randrange(1, 1 << 23)))
    d = []
    for _ in range(3):
        kind = rng.randrange(6)
        if kind == 0:
            a = rng.randrange(0, min(rg, 1 << 16))
        elif kind == 1:
            a = rg - 1 - rng.randrange(0, 3) if rg > 3 else 0
        elif kind == 2 and i % 4 == 0:
            a = rg + rng.randrange(0, 3)                    # not at rest
        else:
            a = rng.randrange(0, rg)
        d.append(max(a, 0) * rng.choice((1, -1)))
    b = [rng.randrange(-(1 << 28), 1 << 28) for _ in range(3)]
    g = [x + y for x, y in zip(b, d)]
    return g, b, rg


def _det_record(w, n, v, sh, rest, ratio):
    rec = []
    for x in w:
        rec += _s32(x)
    rec.append(n)
    for x in v:
        rec += _s32(x)
    rec.append(sh)
    g, b, rg = rest
    for x in g + b + [rg, *ratio]:
        rec += _s32(x)
    assert len(rec) == DET_WORDS
    return rec


def _det_expected(w, n, v, sh, rest, ratio):
    u, nu = fx.unit_n(v)
    ws = [x << sh for x in w[:n]] + [0] * (4 - n)
    g, b, rg = rest
    d = [x - y for x, y in zip(g, b)]
    d2 = 0xFFFFFFFF if any(abs(x) >= rg for x in d) else fx.rest_d2(d)
    rn, rd = ratio
    return [fx.u2s(fx.unit_sq2x(ws[:n])), nu, u[2], nu, *u, *ws, fx.u2s(d2),
            fx.u2s(rn // rd if rd else 0xFFFFFFFF)]


def test_det_unit_w_rest_d2_and_unit_z_bit_exact_on_the_msp430(mcu_build):
    """dq__msp430_rest_d2 (track_bias's rest statistic, |d| around rest_gyr <= 2^23),
    dq__msp430_unit_w (shifts 0..28 with the word move, both k branches, the S = 2^58
    boundary, |w_i| = 2^29, n = 1..4) and
    dq_vec3_unit_z / dq_vec3_unit (which run it on this build) in the simulated MSP430F1611
    (mspdebug) give the Python models' values; dq_vec3_unit_z's (|v|, u_z) are dq_vec3_unit's;
    detect.c's dq__ratio_quotient (its MSP430 word form) gives floor(n / d)."""
    from msp430_support import image, run_records
    cases = _det_cases()
    got = run_records(image("det_helpers"), [_det_record(*c) for c in cases], DET_WORDS, 13,
                      info="det helpers")
    bad = [(c, g, e) for c, g, e in zip(cases, got, (_det_expected(*c) for c in cases)) if g != tuple(e)]
    assert bad == []
    # both k branches and both sides of the boundary were reached
    flags = {(g[0] >> 31) & 1 for g in got}
    assert flags == {0, 1}
    assert all(g[1] == g[3] and g[2] == g[6] for g in got)
    assert any(g[1] == 0 for g in got) and any(g[1] > 0 for g in got)
    assert {c[3] for c in cases} >= {0, 15, 16, 28}
    # the rest statistic: both outcomes, h = 0 and h > 0 components, the a = rg - 1 boundary
    assert any(g[11] == -1 for g in got) and sum(g[11] >= 0 for g in got) > 300
    ds = [abs(x - y) for c in cases for x, y in zip(c[4][0], c[4][1]) if max(abs(p - q) for p, q in zip(c[4][0], c[4][1])) < c[4][2]]
    assert any(a < 65536 for a in ds) and any(a >= 65536 for a in ds)
    assert any(abs(x - y) == c[4][2] - 1 for c in cases for x, y in zip(c[4][0], c[4][1]))
    # dq__ratio_quotient: most of the 0..127 quotients, the delegations (>= 128, d >= 2^25, d = 0)
    rq = [(n // d if d else None, d) for n, d in (c[5] for c in cases)]
    assert len({q for q, _ in rq if q is not None and q < 128}) > 100
    assert any(q is not None and q >= 128 and d < 1 << 25 for q, d in rq)
    assert any(d >= 1 << 25 for _, d in rq) and any(d == 0 for _, d in rq)
