"""pf.c's particle loop in MSP430 assembly (firmware/core/src/msp430/pf_msp430.S, engineer A,
round 3) called directly in the simulated MSP430F1611 against the portable C loop of the host
build (pf_particles_c, strict flags + UBSan), case by case.

The cases come from the words of the "mul" block (pf_kernel.c's pfk_case, compiled into both
the MSP430 test image and the host harness): f exactly 0 in some components and ε₁ = 0 (L = ∞),
saturating f (both signs), the ε₁ >= 2^31 path (the assembly calls back into weights_big),
every normalisation path of A, B, C, 1..8 particles, random lanes. Every output (n, max
exponent, per particle the 1/√c mantissa and exponent, the three draws and the advanced
lane) must be identical. The whole-filter bit-identity with the host on BROAD is
tests/test_msp430_filter.py / test_msp430_iss.py.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from _ci import skip_or_fail
from msp430_support import block_records, image, mcu_build  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
A2_BYTES = 42          # engineer A2 (round 4): pf_shiftn's 16 bytes, pf_q15n's 8, pf_gmat's 18 at the end
C7_BYTES = 86          # engineer C (round 7): then pf_post's flag, v, q_post (30), pf_dl's Δ, e (20),
                       # pf_kwg's w, h[1..3], h[7..9], G (36)
G8_BYTES = 76          # engineer G (round 8): then pf_e's result, gh[22], Δ (64), pf_ev9's ev9 (12)

#: the start both host harnesses share: pf_kernel.c built for the host, one case of 4 words a loop
HARNESS_HEAD = r"""
#define PFK_HOST 1
#include "@PFK@"
#include <stdio.h>
#include <stdlib.h>
int main(int argc, char **argv)
{
    int i;
    for (i = 1; i + 3 < argc; i += 4) {
        uint16_t w[4];
"""

HARNESS = HARNESS_HEAD + r"""        pf_loop_t c;
        pf_lw_t lw;
        uint32_t lanes[PFK_LN];
        int16_t gj[3u * PFK_LN];
        unsigned k, n, m;
        int xmax;
        for (k = 0; k < 4u; k++) w[k] = (uint16_t)atol(argv[i + (int)k]);
        pfk_case(w, &c, lanes);
        n = c.n;
        xmax = pf_particles(&c, lanes, gj, &lw);
        printf("%u %d", n, xmax);
        for (k = 0; k < n; k++) {
            printf(" %u %d", (unsigned)lw.lm[k], (int)lw.lx[k]);
            for (m = 0; m < 3u; m++) printf(" %d", (int)gj[3u * k + m]);
            printf(" %lu", (unsigned long)lanes[k]);
        }
        /* coverage: saturated f, and the A, B, C normalisation paths (word, byte step) */
        {
            unsigned sat = 0, word = 0, byte = 0;
            for (k = 0; k < n && c.big == 0u; k++) {
                int32_t f[3];
                uint32_t sq[3], v[3];
                for (m = 0; m < 3u; m++) {
                    const int16_t *g = gj + 3u * k;
                    int32_t y = c.ev9[m] + (int32_t)c.G[3u * m] * g[0] + (int32_t)c.G[3u * m + 1u] * g[1]
                                + (int32_t)c.G[3u * m + 2u] * g[2];
                    y >>= 9;
                    if (y > 32767 || y < -32768) sat++;
                    f[m] = y > 32767 ? 32767 : (y < -32768 ? -32768 : y);
                    sq[m] = (uint32_t)(f[m] * f[m]);
                }
                v[0] = sq[1] + sq[2] + c.eps32; v[1] = sq[0] + sq[2] + c.eps32; v[2] = sq[0] + sq[1] + c.eps32;
                for (m = 0; m < 3u; m++) {
                    if (v[m] != 0u && (v[m] >> 16) == 0u) word++;
                    else if (v[m] != 0u && (v[m] >> 16) < 0x100u) byte++;
                }
            }
            printf(" %d %u %u %u\n", (int)c.big, sat, word, byte);
        }
    }
    return 0;
}
"""


def _host_harness(tmp_path_factory, name: str, source: str):
    """Builds a host harness (``source`` with @PFK@ = pf_kernel.c's path) with the strict flags
    and UBSan against the core's qmath.c / tables.c / rng.c; returns run(records) -> one list of
    ints per output line (records passed as arguments, 500 at a time)."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        skip_or_fail("no host C compiler", "required under CI=true; .ci/run installs gcc")
    core = ROOT / "firmware" / "core"
    d = tmp_path_factory.mktemp(name)
    src = d / f"{name}_harness.c"
    src.write_text(source.replace("@PFK@", str(ROOT / "firmware" / "ports" / "msp430" / "tests" / "pf_kernel.c")))
    exe = d / f"{name}_harness"
    cmd = [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wno-unused-function",
           "-O1", "-fsanitize=undefined", "-fno-sanitize-recover=all", f"-I{core / 'include'}",
           f"-I{core / 'src'}", str(src), str(core / "src" / "qmath.c"), str(core / "src" / "tables.c"),
           str(core / "src" / "rng.c"), "-o", str(exe)]
    subprocess.run(cmd, check=True, capture_output=True)

    def run(recs):
        out = []
        for k in range(0, len(recs), 500):
            args = [str(exe)] + [str(v) for r in recs[k:k + 500] for v in r]
            txt = subprocess.run(args, check=True, capture_output=True, text=True).stdout
            out += [[int(v) for v in line.split()] for line in txt.split("\n") if line]
        return out
    return run


@pytest.fixture(scope="module")
def host_loop(tmp_path_factory):
    return _host_harness(tmp_path_factory, "pfloop", HARNESS)


def test_particle_loop_assembly_matches_host_c(mcu_build, host_loop):  # noqa: F811
    from dipahrs import mspsim
    elf = image("pf_helpers")
    res = mspsim.run_bench(elf)
    recs = block_records(elf)
    assert len(recs) > 800 and len(res.records) == len(recs)
    want = host_loop(recs)
    assert len(want) == len(recs)
    bad, modes = [], {"big": 0, "inf": 0, "sat": 0, "word": 0, "byte": 0}
    for rec, out, exp in zip(recs, res.records, want):
        n = exp[0]
        p = len(out) - (4 + 14 * n) - 16 - A2_BYTES - C7_BYTES - G8_BYTES   # (then qconjmul16, A2's, C7's)
        u = lambda q, k: int.from_bytes(out[q:q + k], "little")
        s = lambda q, k: int.from_bytes(out[q:q + k], "little", signed=True)
        got = [u(p, 2), s(p + 2, 2)]
        q = p + 4
        for _ in range(n):
            got += [u(q, 2), s(q + 2, 2), s(q + 4, 2), s(q + 6, 2), s(q + 8, 2), u(q + 10, 4)]
            q += 14
        if got != exp[:-4]:
            bad.append((rec, got, exp))
        modes["big"] += exp[-4]
        modes["inf"] += sum(1 for k in range(n) if exp[3 + 6 * k] == 16383)
        modes["sat"] += exp[-3]
        modes["word"] += exp[-2]
        modes["byte"] += exp[-1]
    assert bad[:3] == [] and not bad
    # the block reaches the rare paths: ε₁ >= 2^31, L = ∞, saturated f, word and byte steps
    assert all(v > 5 for v in modes.values()), modes


def test_particle_loop_tables_match_their_definitions(mcu_build):  # noqa: F811
    """pf_msp430.S's tables in the filter image: pf_zz_tab = the rounded squares of the
    1/√ seeds (fixedpoint's table), pf_nrm_tab = 4·(7 − leading zeros) of each byte."""
    import struct
    from dipahrs import fixedpoint as fx
    from dipahrs import mspsim
    elf = mcu_build / "mcu" / "msp430f1611" / "filter_bench.elf"
    syms = mspsim.read_symbols(elf)
    img = mspsim.ElfImage(elf)
    zz = struct.unpack("<192H", img.read(syms["pf_zz_tab"].address, 384))
    assert list(zz) == [(z * z + 2 ** 14) >> 15 for z in fx._SEED]
    nt = img.read(syms["pf_nrm_tab"].address, 256)
    assert list(nt[1:]) == [4 * (7 - (8 - t.bit_length())) for t in range(1, 256)]


def _qconj_model(w):
    wrap = lambda v: (v + 2 ** 31) % 2 ** 32 - 2 ** 31
    sg = lambda v: v - 65536 if v >= 32768 else v
    a = [max(-32767, sg(v)) for v in w]
    b = [sg(w[(k + 1) & 3] ^ ((0x3C5A * k) & 0xFFFF)) for k in range(4)]
    out = [wrap(sum(a[i] * b[i] for i in range(4))) if w[3] & 1 else 0x5A5A5A5A,
           wrap(a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2]),
           wrap(a[0] * b[2] - a[2] * b[0] - a[3] * b[1] + a[1] * b[3]),
           wrap(a[0] * b[3] - a[3] * b[0] - a[1] * b[2] + a[2] * b[1])]
    return out


def test_qconjmul16_assembly_matches_model(mcu_build):  # noqa: F811
    """dq__pf_qconjmul16 (a* ⊗ b, four MPYS/MACS chains; out[0] only when asked) = the
    integer model, on the block's words (full-range, ±(2^15 − 1), the edge words)."""
    from dipahrs import mspsim
    elf = image("pf_helpers")
    res = mspsim.run_bench(elf)
    recs = block_records(elf)
    assert len(res.records) == len(recs)
    got = [[int.from_bytes(out[-16 - A2_BYTES - C7_BYTES - G8_BYTES + 4 * k:-12 - A2_BYTES - C7_BYTES - G8_BYTES + 4 * k], "little", signed=True)
            for k in range(4)] for out in res.records]
    want = [_qconj_model(r) for r in recs]
    assert [g for g, w in zip(got, want) if g != w] == []
    assert sum(1 for r in recs if r[3] & 1) > 100 and sum(1 for r in recs if not r[3] & 1) > 100


# ---- engineer A2 (round 4): the batch conversions pf_shiftn / pf_q15n -----------------------

def _a2_inputs(w):
    xs = []
    for k in range(4):
        u = (w[(k + 1) & 3] << 16) | w[k]
        x = u >> (w[(k + 2) & 3] & 15)
        if w[2] & 8:
            x = u ^ 0x80000000
        xs.append(x - 2 ** 32 if x >= 2 ** 31 else x)
    return xs


def test_batch_conversions_assembly_match_models(mcu_build):  # noqa: F811
    """dq__pf_shiftn (n values through pf_shift, then int32 / low word / sat16) and dq__pf_q15n
    (rshr15_sat16, optionally symmetric) = fixedpoint's models on the block's words: every
    shift from −36 (all zero) to +11, the three output modes, saturation of both signs."""
    from dipahrs import fixedpoint as fx
    from dipahrs import mspsim
    elf = image("pf_helpers")
    res = mspsim.run_bench(elf)
    recs = block_records(elf)
    assert len(res.records) == len(recs)
    bad, seen = [], {"sat": 0, "sym": 0, "zero": 0, "left": 0, "mode": set()}
    for w, out in zip(recs, res.records):
        x = _a2_inputs(w)
        n, mode, s = (w[0] & 3) + 1, w[3] % 3, w[2] % 48 - 36
        t = [fx.pf4_shift(v, s) for v in x[:n]]
        if mode == 0:
            want = b"".join(fx.pf4_wrap(v, 32).to_bytes(4, "little", signed=True) for v in t)
        else:
            h = [fx.pf4_wrap(v, 16) if mode == 1 else max(-32768, min(32767, v)) for v in t]
            want = b"".join(v.to_bytes(2, "little", signed=True) for v in h)
        want += b"\x5a" * (16 - len(want))
        xq = [min(2 ** 31 - 1 - 16384, max(-2 ** 31 + 16385, v)) for v in x]
        q = [fx.pf4_rshr15_sat16(v, (w[3] & 2) != 0) for v in xq]
        p = len(out) - A2_BYTES - C7_BYTES - G8_BYTES
        got_sh = bytes(out[p:p + 16])
        got_q = [int.from_bytes(out[p + 16 + 2 * k:p + 18 + 2 * k], "little", signed=True) for k in range(4)]
        if got_sh != want or got_q != q:
            bad.append((w, got_sh.hex(), want.hex(), got_q, q))
        seen["mode"].add(mode)
        seen["zero"] += s < -31
        seen["left"] += s > 0
        seen["sat"] += sum(1 for v in q if abs(v) >= 32767)
        seen["sym"] += sum(1 for v in q if v == -32767) if w[3] & 2 else 0
        if mode == 2:
            seen["sat"] += sum(1 for v in t if not -32768 <= v <= 32767)
    assert bad[:3] == [] and not bad
    assert seen["mode"] == {0, 1, 2} and min(seen["zero"], seen["left"], seen["sat"], seen["sym"]) > 5, seen


def _a2_gmat_inputs(w):
    h = []
    for k in range(14):
        v = w[k & 3] ^ ((0x9E37 * k) & 0xFFFF)
        v = (v - 65536 if v >= 32768 else v) >> ((w[(k + 1) & 3] >> 4) & 1)
        h.append(max(-32767, v))
    if w[2] & 0x1000:
        h[7:10] = [-v for v in h[7:10]]
        h[13] = -h[13]
    return h


def test_gmat_assembly_matches_model(mcu_build):  # noqa: F811
    """dq__pf_gmat (G_ik = rshr15_sat16(a_t·K_ik + kw_i·u_k), K = e_w·I + [e_v]× from the packed
    h) = fixedpoint.pf4_gmat on the block's words, with both saturations reached."""
    from dipahrs import fixedpoint as fx
    from dipahrs import mspsim
    elf = image("pf_helpers")
    res = mspsim.run_bench(elf)
    recs = block_records(elf)
    assert len(res.records) == len(recs)
    bad, sat = [], [0, 0]
    for w, out in zip(recs, res.records):
        p = len(out) - A2_BYTES - C7_BYTES - G8_BYTES + 24
        got = [int.from_bytes(out[p + 2 * k:p + 2 * k + 2], "little", signed=True) for k in range(9)]
        want = fx.pf4_gmat(_a2_gmat_inputs(w))
        if got != want:
            bad.append((w, got, want))
        sat[0] += want.count(32767)
        sat[1] += want.count(-32768)
    assert bad[:3] == [] and not bad
    assert min(sat) > 5, sat


# ---- engineer C (round 7): pf_update's tail, dq__pf_post -----------------------------------

POST_HARNESS = HARNESS_HEAD + r"""        pf_post_t pp;
        int32_t qp[4], q[4];
        int16_t q16[4];
        unsigned k, r;
        for (k = 0; k < 4u; k++) w[k] = (uint16_t)atol(argv[i + (int)k]);
        pfk_post_case(w, &pp, qp, q16);
        for (k = 0; k < 4u; k++) q[k] = 0x5A5A5A5A;
        r = pf_post(&pp, q);
        printf("%u %ld %ld %ld %ld %ld %ld %ld %d", r, (long)pp.v[0], (long)pp.v[1], (long)pp.v[2],
               (long)q[0], (long)q[1], (long)q[2], (long)q[3], (int)pp.ep);
        {
            int16_t h[14], G[9], w16[3], ah;
            pfk_kwg_case(w, h, &ah);
            pf_kwg(h, G, ah, w16);
            for (k = 0; k < 3u; k++) printf(" %d", (int)w16[k]);
            for (k = 1; k < 4u; k++) printf(" %d", (int)h[k]);
            for (k = 7; k < 10u; k++) printf(" %d", (int)h[k]);
            for (k = 0; k < 9u; k++) printf(" %d", (int)G[k]);
            printf(" %d", (int)ah);
        }
        {
            /* engineer G (round 8): pf_e, pf_ev9 (then the cases' qp, qm for coverage) */
            int32_t ep[4], em[4], dl[4], ev9[3], dl9[4];
            int16_t gh[22], sq[4];
            int s;
            uint32_t r;
            pfk_e_case(w, ep, em, gh);
            r = pf_e(ep, em, gh, dl);
            printf(" %lu", (unsigned long)r);
            for (k = 0; k < 22u; k++) printf(" %d", (int)gh[k]);
            for (k = 0; k < 4u; k++) printf(" %ld", (long)dl[k]);
            pfk_ev9_case(w, sq, dl9, &s);
            pf_ev9(sq, dl9, ev9, s);
            for (k = 0; k < 3u; k++) printf(" %ld", (long)ev9[k]);
            for (k = 0; k < 4u; k++) printf(" %ld %ld", (long)ep[k], (long)em[k]);
            printf(" %d\n", s);
        }
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def host_post(tmp_path_factory):
    return _host_harness(tmp_path_factory, "pfpost", POST_HARNESS)


def test_post_assembly_matches_host_c(mcu_build, host_post):  # noqa: F811
    """dq__pf_post (pf_update's tail from W and Γ: 1/√W, ḡ, v = M·ḡ, the path decision and the
    first-order posterior) = pf.c's portable pf_post (strict flags + UBSan) case by case: the
    flag, v and (small path) q_post; both paths, W at both ends, Γ at ±510·W, E < 0."""
    from dipahrs import mspsim
    elf = image("pf_helpers")
    res = mspsim.run_bench(elf)
    recs = block_records(elf)
    assert len(recs) > 800 and len(res.records) == len(recs)
    want = host_post(recs)
    assert len(want) == len(recs)
    bad, seen = [], {"small": 0, "general": 0, "neg_ep_small": 0}
    for rec, out, exp in zip(recs, res.records, want):
        p = len(out) - C7_BYTES - G8_BYTES
        got = [int.from_bytes(out[p:p + 2], "little")]
        got += [int.from_bytes(out[p + 2 + 4 * k:p + 6 + 4 * k], "little", signed=True) for k in range(7)]
        n = 8 if exp[0] == 0 else 4          # (returning 1, q_post is scratch: pf_update writes it)
        if got[:n] != exp[:n]:
            bad.append((rec, got, exp))
        seen["small" if exp[0] == 0 else "general"] += 1
        seen["neg_ep_small"] += exp[0] == 0 and exp[8] < 0
        if exp[0] == 0:
            assert all(q != 0x5A5A5A5A for q in exp[4:8])
    assert bad[:3] == [] and not bad
    assert seen["small"] > 100 and seen["general"] > 100 and seen["neg_ep_small"] > 3, seen


def _dl_model(w):
    a, b = [], []
    for k in range(4):
        u = (w[k] << 16) | w[(k + 1) & 3]
        t = (w[(k + 2) & 3] << 16) | (w[(k + 3) & 3] ^ 0x5A5A)
        a.append(u % 2147483647 - (2 ** 30 - 1))
        b.append(t % 2147483647 - (2 ** 30 - 1))
        if (w[2] >> k) & 1:
            b[k] = 2 ** 30 - 1 if w[1] & 1 else -(2 ** 30 - 1)
    dl = [x + y if w[3] & 4 else x - y for x, y in zip(a, b)]
    return dl, (max(abs(d) for d in dl) >> 3) + 1


def test_dl_assembly_matches_model(mcu_build):  # noqa: F811
    """dq__pf_dl (Δ = q⁻ ∓ q̃ and (max|Δ_i| >> 3) + 1, the e term of the block exponent's bound)
    = the integer model on the block's words: both signs σ, |q_i| < 2^30 (|Δ_i| up to
    2^31 − 2 via the edges ±(2^30 − 1))."""
    from dipahrs import mspsim
    elf = image("pf_helpers")
    res = mspsim.run_bench(elf)
    recs = block_records(elf)
    assert len(res.records) == len(recs)
    bad, seen = [], {"neg": 0, "pos": 0, "edge": 0}
    for w, out in zip(recs, res.records):
        p = len(out) - C7_BYTES - G8_BYTES + 30
        got = [int.from_bytes(out[p + 4 * k:p + 4 * k + 4], "little", signed=True) for k in range(4)]
        got_e = int.from_bytes(out[p + 16:p + 20], "little")
        dl, e = _dl_model(w)
        if got != dl or got_e != e:
            bad.append((w, got, got_e, dl, e))
        seen["neg" if w[3] & 4 else "pos"] += 1
        seen["edge"] += any(abs(d) >= 2 ** 31 - 2 ** 20 for d in dl)
    assert bad[:3] == [] and not bad
    assert min(seen["neg"], seen["pos"], seen["edge"]) > 20, seen


def test_kwg_assembly_matches_host_c(mcu_build, host_post):  # noqa: F811
    """dq__pf_kwg (w = a_h·u, −e_v, K·w = e_w·w + e_v × w rounded and saturated, then G through
    dq__pf_gmat) = pf.c's portable pf_kwg on the block's seeded cases: every output word equal,
    the (−2^15)² product of w and both saturations of K·w reached."""
    from dipahrs import mspsim
    elf = image("pf_helpers")
    res = mspsim.run_bench(elf)
    recs = block_records(elf)
    assert len(res.records) == len(recs)
    want = host_post(recs)
    assert len(want) == len(recs)
    bad, seen = [], {"w_max": 0, "kw_hi": 0, "kw_lo": 0}
    for rec, out, exp in zip(recs, res.records, want):
        p = len(out) - G8_BYTES - 36
        got = [int.from_bytes(out[p + 2 * k:p + 2 * k + 2], "little", signed=True) for k in range(18)]
        if got != exp[9:27]:
            bad.append((rec, got, exp[9:]))
        seen["w_max"] += exp[27] == -32768 and 32767 in exp[9:12]
        seen["kw_hi"] += 32767 in exp[15:18]
        seen["kw_lo"] += -32768 in exp[15:18]
    assert bad[:3] == [] and not bad
    assert min(seen.values()) > 5, seen


# ---- engineer G (round 8): pf_update's front half, dq__pf_e / dq__pf_ev9 --------------------

def _g8_words(out):
    p = len(out) - G8_BYTES
    vals = [int.from_bytes(out[p:p + 4], "little")]
    vals += [int.from_bytes(out[p + 4 + 2 * k:p + 6 + 2 * k], "little", signed=True) for k in range(22)]
    vals += [int.from_bytes(out[p + 48 + 4 * k:p + 52 + 4 * k], "little", signed=True) for k in range(7)]
    return vals


def _q15_sym(x):
    y = (x + 2 ** 14) >> 15
    return max(-32767, min(32767, y))


def test_front_assembly_matches_host_c(mcu_build, host_post):  # noqa: F811
    """dq__pf_e (q̃16, q⁻16, e_w, σ·e_v, σ·q̃16, Δ and the bound's e term | neg << 31) and
    dq__pf_ev9 (ev9 = floor(σ·(q̃16* ⊗ Δ)_v / 2^5) + 2^8 via the mode-1 shift) = pf.c's portable
    pf_e / pf_ev9 (strict flags + UBSan) case by case, every output word (gh's untouched words
    too); both signs σ, the Q15 saturations, left and right shifts reached. The Q15 words are
    also checked against Python integers (rshr15_sym16, the sign from the exact Q15 product)."""
    from dipahrs import mspsim
    elf = image("pf_helpers")
    res = mspsim.run_bench(elf)
    recs = block_records(elf)
    assert len(recs) > 800 and len(res.records) == len(recs)
    want = host_post(recs)
    assert len(want) == len(recs)
    bad, seen = [], {"neg": 0, "pos": 0, "sat": 0, "left": 0, "right": 0, "ev9_neg": 0}
    for rec, out, exp in zip(recs, res.records, want):
        got = _g8_words(out)
        e = exp[28:28 + 30]
        if got != e:
            bad.append((rec, got, e))
        qq = exp[58:66]
        qp, qm = qq[0::2], qq[1::2]
        qp16, qm16 = [_q15_sym(x) for x in qp], [_q15_sym(x) for x in qm]
        t0 = sum(a * b for a, b in zip(qm16, qp16))
        neg = t0 < 0
        assert (e[0] >> 31) == neg and e[1] == _q15_sym(abs(t0)), (rec, e)
        assert e[23:27] == [(p + m if neg else p - m) for p, m in zip(qp, qm)]
        assert e[19:23] == qp16 and e[15:19] == [-v if neg else v for v in qm16]
        seen["neg" if neg else "pos"] += 1
        seen["sat"] += 32767 in qp16 + qm16 or -32767 in qp16 + qm16
        seen["left" if exp[66] >= 0 else "right"] += 1
        seen["ev9_neg"] += any(v < 0 for v in e[27:30])
    assert bad[:3] == [] and not bad
    assert min(seen.values()) > 20, seen
