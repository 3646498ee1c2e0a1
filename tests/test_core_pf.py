"""The particle-filter step of the C core (src/pf.c) against the float reference (same draws).

pf.c computes the particles as linear maps of the draws (f = e_v + G·g), e from the small
difference Δ = q⁻ − σ·q̃ with 16-bit products, the posterior from the weighted mean draw
ḡ = Γ/W and, for |v| < 2^−10, the small-angle form q⁻ + q⁻ ⊗ (0, v) − q⁻·|v|²/2; the general
case (large spreads) goes through the Q30 product and normalisation. These tests drive one
step through the binding (t_pf_update) on random inputs and bound the difference to float64.
"""
import math

import numpy as np
import pytest

from msp430_support import mcu_build  # noqa: F401  (the session build of the MSP430 images)
from hypothesis import given, settings as hsettings, strategies as st

from dipahrs.compare import angle_deg
from dipahrs.reference import Settings

fw = pytest.importorskip("dipahrs.firmware")
FFI, LIB = fw.load()
DT_US = 3500


def _step(s, err, shrink, seed, same=False):
    """One C step and one float step on the same (rounded) inputs; returns (qc, qf, qp)."""
    from dipahrs import quat as Q
    from dipahrs.reference.pf import particle_update
    from dipahrs.reference.state import make_config, make_state
    rng = np.random.default_rng(seed)
    qp = Q.normalize(rng.standard_normal(4))
    ax = rng.standard_normal(3)
    qm = qp.copy() if same else Q.mul(qp, Q.from_rotvec(ax / np.linalg.norm(ax) * err))
    if rng.random() < 0.5:
        qm = -qm                          # the other hemisphere: σ = −1 in pf.c
    qpi = [int(round(v * 2 ** 30)) for v in qp]
    qmi = [int(round(v * 2 ** 30)) for v in qm]
    core = fw.Core(s)
    out = FFI.new("int32_t[4]")
    LIB.t_pf_update(core._st, qpi, qmi, int(round(shrink * 2 ** 30)), DT_US, out)
    qc = np.array(list(out)) / 2 ** 30
    qf = particle_update(make_config(s)[()], make_state(s)[()], np.array(qpi) / 2 ** 30,
                         np.array(qmi) / 2 ** 30, DT_US * 1e-6, shrink)
    return qc, qf, np.array(qpi) / 2 ** 30


def _angle(a, b):
    return math.radians(angle_deg(a[None], b[None])[0])


@hsettings(max_examples=60)
@given(err=st.floats(1e-7, 0.8), aniso=st.booleans(), shrink=st.sampled_from([1.0, 0.5, 0.1]),
       particles=st.sampled_from([8, 16, 32]), seed=st.integers(0, 2 ** 32 - 1))
def test_step_matches_float_for_every_particle_count(err, aniso, shrink, particles, seed):
    """Bound (docs/FIXED_POINT.md, engineer A block): 3e-4 of the per-sample spread plus 3e-5
    of the error angle — the 16-bit particles, the Q6 mean draw and the 16-bit 1/W
    (relative 1.6e-4 of the correction, which is <= ~3.5 spreads). From 8 particles: with one
    or two, the mean *is* a draw, and its mantissa has the block exponent's resolution
    (~|e|/2^15 when the error dominates: up to 3e-5·|e|, not averaged)."""
    s = Settings(anisotropic=aniso, particles=particles)
    qc, qf, _ = _step(s, err, shrink, seed)
    spread = s.sigma_heading_rad_s * DT_US * 1e-6
    assert _angle(qc, qf) < 3e-4 * spread + 3e-5 * err + 1e-8


@hsettings(max_examples=40)
@given(err=st.floats(1e-7, 0.8), aniso=st.booleans(), seed=st.integers(0, 2 ** 32 - 1))
def test_small_angle_posterior_stays_unit(err, aniso, seed):
    """q⁺ = q⁻ + q⁻⊗(0, v) − q⁻·(|v|²/2 + δq·c): |q⁺| = 1 within a few Q30 LSB (4e-9)."""
    qc, _, _ = _step(Settings(anisotropic=aniso), err, 1.0, seed)
    assert abs(np.linalg.norm(qc) - 1.0) < 4e-9


@hsettings(max_examples=20)
@given(sigma=st.floats(6.0, 10.0), aniso=st.booleans(), seed=st.integers(0, 2 ** 32 - 1))
def test_large_spread_takes_the_general_posterior(sigma, aniso, seed):
    """σ·dt of 0.02–0.035 rad: the mean correction exceeds 2^−10 and pf.c takes the Q30
    product + normalisation; the result still follows float within 0.5 % of the spread."""
    s = Settings(anisotropic=aniso, sigma_tilt_rad_s=sigma, sigma_heading_rad_s=sigma)
    qc, qf, qp = _step(s, 0.05, 1.0, seed)
    spread = sigma * DT_US * 1e-6
    assert _angle(qp, qf) > 2 ** -8           # |v|∞ > 2^−10: the general case ran
    assert _angle(qc, qf) < 5e-3 * spread
    assert abs(np.linalg.norm(qc) - 1.0) < 4e-9


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_paper_mode_exact_hit_gives_finite_unit_posterior(seed):
    """ε₁ = 0 (lik_eps_rel = 0) and q̃ = q⁻: a draw can make c = 0 exactly only in theory, but
    the L = ∞ bookkeeping (exponent 16383) and tiny factors must keep the result finite and
    close to float."""
    s = Settings(lik_eps_rel=0.0)
    qc, qf, _ = _step(s, 0.0, 1.0, seed, same=True)
    spread = s.sigma_heading_rad_s * DT_US * 1e-6
    assert np.all(np.isfinite(qc))
    assert abs(np.linalg.norm(qc) - 1.0) < 4e-9
    assert _angle(qc, qf) < 3e-3 * spread


def test_steps_are_deterministic_and_advance_the_lanes():
    """Same state + inputs → same bits; the next step draws new numbers (the lanes moved)."""
    s = Settings()
    core = fw.Core(s)
    qpi = [2 ** 30, 0, 0, 0]
    qmi = [1073741000, 30000, -20000, 10000]
    outs = []
    for _ in range(2):
        out = FFI.new("int32_t[4]")
        LIB.t_pf_update(core._st, qpi, qmi, 2 ** 30, DT_US, out)
        outs.append(list(out))
    core2 = fw.Core(s)
    out = FFI.new("int32_t[4]")
    LIB.t_pf_update(core2._st, qpi, qmi, 2 ** 30, DT_US, out)
    assert list(out) == outs[0]
    assert outs[0] != outs[1]


# ------------------------------------------------------------------ pf.c's local helpers
# The portable branches of pf.c's static helpers, compiled into a small harness (strict flags,
# UBSan) that includes pf.c, against Python models; their MSP430 assembly branches give the
# same numbers (the simulator runs whole filters bit-identical to the host build:
# tests/test_msp430_filter.py).
HARNESS = r"""
#include "../firmware/core/src/pf.c"
#include <stdio.h>
#include <stdlib.h>
int main(int argc, char **argv)
{
    char op = argv[1][0];
    int i;
    for (i = 2; i + 1 < argc; i += 2) {
        long long a = atoll(argv[i]), b = atoll(argv[i + 1]);
        int x = 0;
        switch (op) {
        case 'n': { uint16_t m = norm16((uint32_t)a, &x); printf("%u %d\n", (unsigned)m, x); break; }
        case 'i': printf("%u\n", (unsigned)pf_invsqrt_u16((uint16_t)a)); break;
        case 'r': printf("%ld\n", (long)pf_rshr_var((int32_t)a, (unsigned)b)); break;
        case 's': printf("%d\n", (int)rshr15_sat16((int32_t)a)); break;
        case 'a': printf("%d\n", (int)asr9_sat16((int32_t)a)); break;
        case 'm': printf("%u\n", (unsigned)mulu_rshr((uint16_t)a, (uint16_t)b, 15u)); break;
        case 'g': {
            uint32_t l = (uint32_t)a;
            int16_t g[3];
            pf_gauss3(&l, g);
            printf("%d %d %d %lu\n", g[0], g[1], g[2], (unsigned long)l);
            break;
        }
        case 'd': printf("%ld\n", (long)dot2_s16((int16_t)a, (int16_t)(b & 0xFFFF), (int16_t)(a >> 16),
                                                 (int16_t)(b >> 16))); break;
        case 'w': {                 /* engineer F: pf_align on n = a (<= 64) weights from seed b */
            uint16_t lm[64];
            int16_t lx[64];
            unsigned k, n = (unsigned)a;
            uint32_t s = (uint32_t)b, w;
            int xm = -32768;
            for (k = 0; k < n; k++) {
                s ^= s << 13; s ^= s >> 17; s ^= s << 5;
                lm[k] = (uint16_t)(s & 0x7FFFu);
                lx[k] = (int16_t)((int)((s >> 16) % 41u) - 20);
                if (lx[k] > xm) xm = lx[k];
            }
            w = pf_align(lm, lx, n, xm);
            printf("%lu", (unsigned long)w);
            for (k = 0; k < n; k++) printf(" %u %d", (unsigned)lm[k], (int)lx[k]);
            printf("\n");
            break;
        }
        default: return 2;
        }
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def harness(tmp_path_factory):
    import shutil
    import subprocess
    from pathlib import Path
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no host C compiler")
    root = Path(__file__).resolve().parents[1]
    d = tmp_path_factory.mktemp("pfh")
    src = d / "pf_harness.c"
    src.write_text(HARNESS.replace("../firmware", str(root / "firmware")))
    exe = d / "pf_harness"
    core = root / "firmware" / "core"
    cmd = [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wno-unused-function",
           "-O1", "-fsanitize=undefined", "-fno-sanitize-recover=all", f"-I{core / 'include'}",
           f"-I{core / 'src'}", str(src), str(core / "src" / "qmath.c"), str(core / "src" / "tables.c"),
           str(core / "src" / "rng.c"), "-o", str(exe)]
    subprocess.run(cmd, check=True, capture_output=True)

    def run(op, pairs):
        args = [str(exe), op] + [str(v) for p in pairs for v in p]
        out = subprocess.run(args, check=True, capture_output=True, text=True).stdout.split("\n")
        return [line.split() for line in out if line]
    return run


def _norm16_model(v):
    """m = the top 16 bits of v > 0 (truncating), x with v ≈ m·2^x."""
    x = v.bit_length() - 16
    return (v >> x if x >= 0 else v << -x), x


@hsettings(max_examples=30)
@given(vals=st.lists(st.integers(1, 2 ** 32 - 1), min_size=1, max_size=40))
def test_norm16_matches_model(harness, vals):
    got = harness("n", [(v, 0) for v in vals])
    assert [(int(a), int(b)) for a, b in got] == [_norm16_model(v) for v in vals]


def test_invsqrt_u16_copy_matches_model_everywhere(harness):
    """pf.c's carry-chain copy of dq_invsqrt_u16 = fixedpoint.invsqrt_u16 for every m."""
    from dipahrs import fixedpoint as fx
    ms = list(range(2 ** 14, 2 ** 16))
    got = []
    for k in range(0, len(ms), 4000):
        got += [int(r[0]) for r in harness("i", [(m, 0) for m in ms[k:k + 4000]])]
    assert got == [fx.invsqrt_u16(m) for m in ms]


@hsettings(max_examples=30)
@given(pairs=st.lists(st.tuples(st.integers(-2 ** 30, 2 ** 30), st.integers(1, 31)), min_size=1, max_size=40))
def test_variable_rshr_matches_model(harness, pairs):
    from dipahrs import fixedpoint as fx
    got = harness("r", pairs)
    assert [int(r[0]) for r in got] == [fx.rshr(x, k) for x, k in pairs]


@hsettings(max_examples=30)
@given(vals=st.lists(st.integers(-2 ** 31 + 2 ** 14, 2 ** 31 - 2 ** 14 - 1), min_size=1, max_size=40))
def test_q15_conversions_match_model(harness, vals):
    """rshr15_sat16: round half up then saturate; asr9_sat16: floor then saturate."""
    from dipahrs import fixedpoint as fx
    sat = lambda v: max(-32768, min(32767, v))
    assert [int(r[0]) for r in harness("s", [(v, 0) for v in vals])] == [sat(fx.rshr(v, 15)) for v in vals]
    assert [int(r[0]) for r in harness("a", [(v, 0) for v in vals])] == [sat(v >> 9) for v in vals]


@hsettings(max_examples=30)
@given(pairs=st.lists(st.tuples(st.integers(0, 2 ** 16 - 1), st.integers(0, 49152)), min_size=1, max_size=40))
def test_mulu_rshr15_matches_model(harness, pairs):
    pairs = [(a, b) for a, b in pairs if a * b + 2 ** 14 < 2 ** 31 and (a * b + 2 ** 14) >> 15 < 2 ** 16]
    if not pairs:
        return
    got = harness("m", pairs)
    assert [int(r[0]) for r in got] == [(a * b + 2 ** 14) >> 15 for a, b in pairs]


@hsettings(max_examples=20)
@given(lanes=st.lists(st.integers(1, 2 ** 32 - 1), min_size=1, max_size=40))
def test_gauss_matches_reference_rng(harness, lanes):
    """pf.c's three draws of a lane (dq_gauss on the host, the SWPB/RLA assembly on the
    MSP430) = the float reference's xorshift32 + Irwin–Hall byte sums, in order."""
    from dipahrs.reference.rng import gauss_int_py
    got = harness("g", [(v, 0) for v in lanes])
    for row, x in zip(got, lanes):
        want = []
        for _ in range(3):
            x ^= (x << 13) & 0xFFFFFFFF
            x ^= x >> 17
            x ^= (x << 5) & 0xFFFFFFFF
            want.append(gauss_int_py(x))
        assert [int(v) for v in row] == want + [x]


# ------------------------------------------------ engineer F (round 2): helpers of the loop
def _xs32(s):
    s ^= (s << 13) & 0xFFFFFFFF
    s ^= s >> 17
    s ^= (s << 5) & 0xFFFFFFFF
    return s


@hsettings(max_examples=30)
@given(cases=st.lists(st.tuples(st.integers(1, 64), st.integers(1, 2 ** 32 - 1)), min_size=1, max_size=20))
def test_pf_align_portable_matches_model(harness, cases):
    """pf_align (the second pass: alignment to the largest exponent, W) = fixedpoint.pf_align;
    exponent spreads of 0..40 cover the shifted, unshifted and zeroed (>= 16) weights."""
    from dipahrs import fixedpoint as fx
    got = harness("w", cases)
    for row, (n, s) in zip(got, cases):
        lm, lx = [], []
        for _ in range(n):
            s = _xs32(s)
            lm.append(s & 0x7FFF)
            lx.append((s >> 16) % 41 - 20)
        want, w = fx.pf_align(lm, lx, max(lx))
        vals = [int(v) for v in row]
        assert vals[0] == w
        assert vals[1::2] == want and vals[2::2] == lx


@hsettings(max_examples=30)
@given(q=st.lists(st.tuples(*[st.integers(-32768, 32767)] * 4), min_size=1, max_size=40))
def test_dot2_matches_model(harness, q):
    """dot2_s16 (the G entries' MPYS/MACS pair): the exact int32 a0·b0 + a1·b1 (|sum| < 2^31)."""
    q = [t for t in q if abs(t[0] * t[1] + t[2] * t[3]) < 2 ** 31]
    if not q:
        return
    pairs = [((a0 & 0xFFFF) | (a1 << 16), (b0 & 0xFFFF) | (b1 << 16)) for a0, b0, a1, b1 in q]
    got = harness("d", pairs)
    assert [int(r[0]) for r in got] == [a0 * b0 + a1 * b1 for a0, b0, a1, b1 in q]


def _pf_kernel_expected(rec):
    from dipahrs import fixedpoint as fx
    w = list(rec)
    v = w[1] << 16 | w[0]
    out = [fx.pf_norm16(v | 1), fx.pf_norm16((v >> (w[2] & 31)) | 1)]
    n = (w[3] & 7) + 1
    lm = [(w[k & 3] ^ ((0x9E37 * k) & 0xFFFF)) & 0x7FFF for k in range(n)]
    lx = [(w[(k + 1) & 3] >> (k & 7)) & 31 for k in range(n)]
    g = [((w[i & 3] >> (i % 5)) % 1021) - 510 for i in range(3 * n)]
    al, wsum = fx.pf_align(lm, lx, max(0, max(lx)))
    return out, wsum, al, fx.pf_macs_sum(g, al)


def test_msp430_assembly_helpers_match_models(mcu_build):  # noqa: F811
    """The MSP430 assembly of norm16 and of the second pass (W, Γ: dq__pf_sums since round 3)
    (pf_kernel.c in the simulated F1611, MPY16) = the Python models, record by record of the mul block (random + edge words)."""
    from dipahrs import mspsim
    from msp430_support import block_records, image
    elf = image("pf_helpers")
    res = mspsim.run_bench(elf)
    assert res.info == ["pf helpers"]
    recs = block_records(elf)
    assert len(recs) > 800 and len(res.records) == len(recs)
    bad = []
    for rec, out in zip(recs, res.records):
        (n1, n2), wsum, al, gam = _pf_kernel_expected(rec)
        u = lambda p, k: int.from_bytes(out[p:p + k], "little")
        s = lambda p, k: int.from_bytes(out[p:p + k], "little", signed=True)
        got_n = [(u(0, 2), s(2, 2)), (u(4, 2), s(6, 2))]
        p = 8
        got_w = u(p, 4)
        got_cnt = u(p + 4, 2)                # (engineer A, round 3: the fused pass keeps lm)
        p += 6
        got_g = [s(p + 4 * k, 4) for k in range(3)]
        assert p + 12 <= len(out)            # (then the particle-loop part: test_msp430_pf.py)
        if (got_n, got_w, got_cnt, got_g) != ([n1, n2], wsum, len(al), gam):
            bad.append((rec, got_n, got_w, got_cnt, got_g))
    assert bad == []
    # the block exercises every norm16 step and every alignment case
    norm_x = {_pf_kernel_expected(r)[0][1][1] for r in recs}
    assert min(norm_x) < 0 and max(norm_x) == 16
