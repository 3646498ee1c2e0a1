#!/usr/bin/env python3
"""The filter core on the simulated MSP430F1611: bit-exactness with the host build and the
cycle / memory budget (``make mcu-bench`` -> build/mcu/bench.json and the "MSP430" section of
docs/PERFORMANCE.md).

    python scripts/mcu_bench.py [--broad DIR] [--trial STEM] [--samples N] [--particles 8 16 32]
                                [--elf build/mcu/msp430f1611/filter_bench.elf] [--json OUT]
                                [--docs docs/PERFORMANCE.md]

A BROAD trial is quantised with its sensor profile exactly as the equivalence bench does
(dipahrs.firmware.quantise), run through the cffi host build and through the bench image in
mspdebug (default settings + BROAD's magnetometer lag, the rest calibration included; the
input streams through the image's flash slot in blocks), and compared output for output.
Cycles per update: each update is bracketed by breakpoints (bench_start/bench_stop); the
figure is the difference of the bracket sums of two run lengths over the extra updates
(n2 − n1), so the bracket overhead cancels; clean / distorted: mean bracket (net of the empty
calibration bracket) over the filter updates whose distorted flag is 0 / 1. Stack: the
high-water mark of the RAM crt0 painted. mspdebug 0.22 over-counts cycles (constant-generator
operands charged as memory reads): every figure is an upper bound.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "host"))

from dipahrs import firmware, msp430iss, mspsim, traces  # noqa: E402
from dipahrs.errors import DipahrsError  # noqa: E402
from dipahrs.evaluate import resolve_settings  # noqa: E402

DEFAULT_ELF = ROOT / "build/mcu/msp430f1611/filter_bench.elf"
DEFAULT_TRIAL = "36_disturbed_attached_magnet_5cm"
SECTION = "## MSP430"
#: measured on the way (16 particles, clean updates, same trial; the first row is the baseline
#: `make mcu-bench` before any optimisation, N = 8: 328,591). Every step kept the MSP430 outputs
#: bit-identical to the host's; the wip/* rows (the second session: format changes) changed the
#: outputs within the equivalence targets. "≈" rows are profile-tool estimates, not bench runs.
HISTORY = [
    ("baseline: the first filter image (-Os -fno-inline; 8 particles 328,591, 32 not measured)", 428779),
    ("16x16 products, constant shifts and the PRNG step always inline (DQ_FORCE_INLINE)", 308894),
    ("general-shift Q product from the MPY's 48-bit top (dq_mul_s32_s32_rshr)", 248773),
    ("larger qmath.h helpers defined once (DQ_SHARED; flash for the F5437A image)", 257015),
    ("likelihood mantissa shifts in 16-bit halves", 240702),
    ("exact 32x32->64 products on the MPY (dq_mul_s32_s32_s64)", 236815),
    ("low-pass carry and normalisation scaling in 32-bit halves", 225791),
    ("32-bit variable shift helpers in assembly (mspabi_shift.S)", 202534),
    ("normalisation: plain left shift, direct rshr calls", 197039),
    # wip/mcu2 (quick bench: the first 100 updates, 16 particles; the last row is the full run)
    ("unit_n: shift-by-k products as Q30 products of 2w / 4w; rshr 17..32 without slll calls", 178084),
    ("dq_sat32: word-wise fit test (no 64-bit compares)", 170980),
    ("dq_sum_q30: sums of Q30 products, one rounding (rotations, quaternion products; arithmetic change)", 170750),
    ("dq_rshr32 with a constant n in 12..16: 48-bit carry chain + RLA/RLC steps", 166727),
    ("dq_invsqrt_q30: first Newton step as seed² (16x16) and a 32x16 product", 164687),
    ("particle weights: left-normalised 16-bit mantissas, L's parity without a bit length", 151055),
    ("particle weights: A/B/C sums in 32 bits when eps1 < 2^31", 149501),
    ("dq_sum_q30 always inline on the MSP430", 145782),
    ("pf_update: R(q-)^T e_z from the caller's rotation matrix", 144591),
    ("dq_rshr32 with a constant n in 8..11: byte swaps + RRA/RRC steps", 143407),
    ('wip/cold: calibration sample reuses the acc unit vector, reduce64 in 32-bit words, d² as a 16x16 product; DQ_COLD on set-up/API (calibration sample 43,699 -> 39,378; per update unchanged)', 143463),
    ('wip/cold: table-driven settings validator (generated); dq_udiv64_32 as two 32-bit digits, dq_isqrt64 on the 32-bit root (flash 40,212 -> 38,600 B)', 143463),
    ("wip/cold: calibration output's heading field by Rodrigues from u (no rotation matrix; within 2e-4 deg of the float TRIAD); one add64; mean_std via dq_sat32 (calibration sample ~37,300-38,500; flash 39,282 B)", 143463),
    ("wip/cold: dq__shsub32 skips zero digits and leading zeros (calibration's last sample 1,062,638 -> 139,274; distorted updates 140,661 -> 139,496; flash 39,384 B)", 143463),
    ('wip/cold: calib_output normalises q_t itself (calibration sample: mean 43,699 -> 37,904 in `make mcu-bench`; flash 39,572 B)', 143463),
    ("wip/meas: fast atan2 (24-bit division + degree-3 polynomial) for heading, dip, TRIAD; dip from the tilt-corrected field (no dq_rotate_t of 'down'); k = 1 skips k·δψ (≈ from the call-site profile)", '≈ 139,900'),
    ('wip/meas: small-angle tilt quaternion (no normalisation); the division loop in MSP430 assembly (≈ profile)', '≈ 133,300'),
    ('wip/meas: quat_rot_z_mul by a small-angle series (+ doublings) instead of dq_sincos_ba; dq_quat_normalize one Newton step near |q| = 2^-k (≈ profile)', '≈ 131,000'),
    ('wip/meas: atan2 without upscaling, inline Horner rounding; one division site in detect_distortion (measured, `make mcu-bench`)', 129959),
    ('wip/pf: particles linear in the draws (f = e_v + G·g, G = K·M per sample), xorshift32 in assembly, MPYS/MACS sums, mean draw Γ/W and a small-angle posterior (pf_update 64,539 → 31,713 cycles, profile tool; not a `make mcu-bench` run)', '≈ 112,000'),
    ('wip/pf: e from Δ = q⁻ − σq̃ with 16×16 products, Q15 conversions and the 16-bit 1/sqrt on carry chains, variable shifts in assembly, one a*⊗b of int16 quaternions (pf_update 26,151; 8 / 32 particles 96,133 / 122,926; flash 39,740)', 105077),
    ('wip/pf: G = a_t·K + (K·w)uᵀ and v = a_t·ḡ + w(u·ḡ) without forming M, the three draws with the lane in registers (pf_update 25,514; 8 / 32 particles 95,602 / 122,081; flash 39,892, stack 1,034)', 104439),
    ('wip/rot: propagate by Q30 products of pre-scaled operands + one Newton step; dq_rotmat modulo 2^32; mag-lag int32 cross products (arithmetic change: Newton step)', 136407),
    ('wip/rot: lp_follow R(c) from 16-bit products (dq_rotmat_near_identity; arithmetic change); mag-lag phi as a Q30 product; quat_sums one inlined sum', 135423),
    ('wip/rot: R(q-)^T up back on the Q30 dq_rotate_t (Q15 operands flipped distortion decisions)', 136185),
    ('wip/rot: no Newton step when |q|^2 is within 16 LSB of 1 (arithmetic change)', 135652),
    ('wip/rot: dq_rotmat_near_identity compacted (flash 39,996 B)', 135661),
    ('wip/rot: low-pass carry in 32-bit halves, inline sub_sat, calib_apply without a zero shift', 135028),
    ("merged: wip/cold + wip/meas + wip/pf + wip/rot (each row above was measured on its own branch from 143,463)", 83073),
    # wip/asm (engineer E; quick bench: 200 updates, 16 particles, mspdebug clean updates;
    # SLAU049 from main's 79,125: 72,186 then 71,834)
    ("wip/asm: MPY16 assembly: dq_mul_s32_s32_q30 and dq_sum_q30 (qmath_msp430.S; same values)", 76168),
    ("wip/asm: MPY16 assembly: the four quaternion sums in one routine, b permuted in place", 75760),
    # wip/pf2 (engineer F, round 2; quick bench: 200 updates, 16 particles, clean updates;
    # from main's 83,073 mspdebug / 79,125 SLAU049)
    ("wip/pf2: pf.c norm16: word/byte steps as branches in inline asm (SLAU049 78,564)", 82853),
    ("wip/pf2: pf.c draws unrolled on the MSP430 (SLAU049 78,158)", 82431),
    ("wip/pf2: pf.c A/B/C from three MPYS squares + register sums (SLAU049 78,014)", 82447),
    ("wip/pf2: pf.c pf_macs_sum loop in assembly (SLAU049 77,864)", 82345),
    ("wip/pf2: pf.c second pass: alignment + W in one assembly loop (pf_align; SLAU049 77,597)", 82046),
    ("wip/pf2: pf.c G entries as one MPYS/MACS pair (SLAU049 77,489)", 81920),
    ("wip/pf2: pf.c no clamp of L's exponent (bounded by construction; SLAU049 77,470)", 81901),
    ("wip/pf2: pf.c L's exponent parity/halving as RRC/RRA (SLAU049 77,165)", 81578),
    # ---- wip/meas2 (engineer G, round 2; base: main 83,073) -------------------------------
    ("wip/meas2: 16-bit small-tilt product T x q- (tilt_mul16) instead of dq_quat_mul", 81547),
    ("wip/meas2: direction-only unit vector for the tilt's 'up' (dq_vec3_dir, 16-bit inverse norm)", 80176),
    ("wip/meas2: dip asin with a 16-bit root (dq_asin_ba, shared with the calibration)", 79247),
    ("wip/meas2: fast atan2's Q30 x Q17 Horner products inline on the MPY (same values)", 78539),
    ("wip/meas2: the 16-bit T straight from 'up' (tilt_th16, six 16x16 products)", 77351),
    ("wip/meas2: flash fit (R(q_tilt) kept for the field, dq_vec3_dir inside unit_n)", 77643),
    ("merged: round 2 (wip/asm + wip/pf2 + wip/meas2; rows above measured on their own branches from 83,073)", 70385),
    # engineer D (round 3, wip/in3): the input side
    ("wip/in3: calib_apply as two 16x16 MACS sums (one rounding) and the low-pass, both in MSP430 assembly", 65157),
    ("wip/in3: small-angle propagation q + q (x) (p - 1) from 16x16 MACS (Q14 q + its low word, asm), 16-bit |h|^2 terms", 63765),
    # engineer B, round 3 (wip/rot3), measured on the branch from main's 70,403
    ("wip/rot3: Q15 matrices + block-exponent 16-bit rotations (asm) for a_w, up_s, m_w; lp_follow's E = R(c) - I from q+ - q- (dq_lpc16)", 65192),
    ("wip/rot3: Q14 matrix, exact 32x16 rotations (asm, v split at bit 14), lpc16 roundings on the MPY, direct asm calls", 63365),
    # ---- wip/meas3 (engineer C, round 3; base: main 70,403 mspdebug / 66,057 SLAU049) ----------
    ("wip/meas3: 16-bit mantissa norm + Newton step for |acc| (norm only), 'up' from the same mantissas (dq_vec3_norm16/dq_vec3_dir; SLAU049 63,856)", 68052),
    ("wip/meas3: quat_rot_z_mul writes out in place (no copy; same values; SLAU049 63,663)", 67811),
    ("wip/meas3: tilt_mul16 as one MPYS/MACS chain per component, d in Q21 in the sum (one rounding); 5*num of atan2 without the multiply helper (SLAU049 63,059)", 67127),
    ("wip/meas3: atan2's division skips its always-zero first quotient bit; Horner product inline (same values; SLAU049 62,919)", 66981),
    ("wip/meas3: unit_n's bit length and shifts as one-bit loops (shared with vec16; same values; SLAU049 62,803)", 66830),
    ("wip/meas3: quat_rot_z_mul's a^2/2, a^4/24 roundings inline (no dq_shift32 calls; same values; SLAU049 62,644)", 66665),
    # ---- wip/pf3 (engineer A, round 3; quick bench: 200 updates, 16 particles, clean updates;
    # from main's 70,403 mspdebug / 66,057 SLAU049) ------------------------------------------
    ("wip/pf3: the particle loop as one MPY16 assembly routine (pf_msp430.S; SLAU049 63,260)", 67489),
    ("wip/pf3: loop norm16 by a 256-byte leading-zero table + computed jump, 1/sqrt seed squares tabulated (SLAU049 61,885)", 65448),
    ("wip/pf3: eps1 shift as a 16x16 product; second pass (alignment, W, three Γ sums) one assembly loop (SLAU049 61,674)", 65105),
    ("wip/pf3: loop micro-steps (SXT saturation test, @R4 / @R5+ operands, carry roundings) (SLAU049 61,546)", 64961),
    ("wip/pf3: qconjmul16 in MPY16 assembly (SLAU049 61,289)", 64704),
    # ---- wip/meas4 (engineer C2, round 4; quick bench: 200 updates, 16 particles, clean updates;
    # base tmp/int 47,334 mspdebug / 45,118 SLAU049) -----------------------------------------
    ("wip/meas4: dq_atan2_fast_ba in MSP430 assembly (non-restoring division, MPY/MACS Horner, unsigned Q31 product) and quat_rot_z_mul's eight Q30 products inline in assembly (same values; SLAU049 43,668)", 45597),
    ("wip/meas4: tilt_mul16 in MSP430 assembly (MPYS/MACS from registers; same values; SLAU049 43,325)", 45207),
    ("wip/meas4: the whole of quat_rot_z_mul in assembly (series, doublings, tail; same values; SLAU049 43,154)", 45016),
    ("wip/meas4: atan2's division steps chosen by the quotient bit's carry, t30*p product inline (same values; SLAU049 42,989)", 44851),
    # ---- wip/in4 (engineer D2, round 4; quick bench: 200 updates, 16 particles, clean updates;
    # from tmp/int's 47,334 mspdebug / 45,118 SLAU049) ---------------------------------------
    ("wip/in4: compensate_mag_lag's small-phi step as 16x16 MPY16 assembly (lag16: phi Q16 once rounded, exact splits; SLAU049 43,399)", 45538),
    ("wip/in4: lag_dt tests inside lag16 (short C wrapper), the cross component inlined in both loops (SLAU049 43,308)", 45441),
    ("wip/in4: lag16's cross component: A read first, C's rounded word added in registers (SLAU049 43,244)", 45376),
    ("wip/in4: propagate's g = |q|^2 - 1 as one assembly routine (norm_g: dot3 from unsigned half squares, then mul_q30; SLAU049 43,128)", 45246),
    # --- wip/det4 (engineer B2, round 4: field vector, rest test, update overhead; from the
    # round-3 merge's 47,334 mspdebug / 45,118 SLAU049) ------------------------------------------
    ("wip/det4: unit_n's exact squares in MPY16 assembly (det_msp430.S), the field's u_z alone (SLAU049 44,592)", 46777),
    ("wip/det4: track_bias's rest statistic from 16x16 products, same values (SLAU049 44,217)", 46402),
    ("wip/det4: pf_update writes st->q, set_out's writes in place (SLAU049 43,985)", 46165),
    ("wip/det4: unit_n's block shift in the same assembly pass (word move + unrolled steps) (SLAU049 43,818)", 45971),
    ("wip/det4: track_bias's rest test in MPY16 assembly (dq__msp430_rest_d2) (SLAU049 43,709)", 45838),
    # ---- wip/pf4 (engineer A2, round 4; quick bench: 200 updates, 16 particles, clean updates;
    # from tmp/int's 47,334 mspdebug / 45,118 SLAU049) -----------------------------------------
    ("wip/pf4: pf_update's Q15 conversions and variable shifts as assembly batches (dq__pf_q15n, dq__pf_shiftn; same values; SLAU049 44,862)", 47094),
    ("wip/pf4: G = a_t K + (K w) u^T as an MPY16 assembly row loop from one packed block (dq__pf_gmat; SLAU049 44,704)", 46931),
    ("wip/pf4: w and the posterior's q h / 2^15 by dq_mul_s16_q15, v as one MAC chain, no q16 copy (same values; SLAU049 44,573)", 46781),
    ("wip/pf4: batch routines dispatch through precomputed addresses / preloaded replacement (SLAU049 44,512)", 46709),
    # the integrator: round 3 merged (four branches; quick bench, 200 updates), then round 4 (make mcu-bench)
    ("round 3 merged on main (wip/pf3, rot3, meas3, in3; SLAU049 45,118)", 47334),
    ("round 4 merged on main (wip/meas4, in4, det4, pf4; make mcu-bench, 600 updates; SLAU049 38,967, worst 39,559)", 40623),
    ("vec16 (dq_vec3_norm16 / dq_vec3_dir, dq_invsqrt_u16 inline) as MPY16 assembly, vec_msp430.S (wip/vec5; quick bench, 200 updates; SLAU049 38,983 -> 37,938)", 39480),
    ("wip/vec5 merged on main (make mcu-bench, 600 updates; SLAU049 37,923, worst 38,516)", 39464),
    ("wip/tilt5: measure_tilt's small-tilt path (bound tests, tilt_th16, tilt_mul16's body) as one MPY16 assembly routine (same values; quick bench, 200 updates: main 40,639 there; SLAU049 38,983 -> 38,685)", 40299),
    ("wip/tilt5 merged on main (make mcu-bench, 600 updates; SLAU049 37,626, worst 38,219; mspdebug worst 39,762)", 39123),
    # engineer A (round 6, wip/fcal): rest-calibration flash; quick bench, 200 updates (main 39,139 there)
    ("wip/fcal: calib.c for size, same values (F1611 image 42,352 -> 39,846 B; clean updates unchanged; calibration sample SLAU049 21,421 -> 20,863)", 39139),
    # ---- wip/pf7 (engineer C, round 7; quick bench: 200 updates, 16 particles, clean updates;
    # main measured the same way: 39,139 mspdebug / 37,641 SLAU049) ----------------------------
    ("wip/pf7: pf_update's tail (1/sqrt W, g-bar, v = M g-bar, the path test, the first-order posterior) as one MPY16 routine dq__pf_post (same values; SLAU049 36,926)", 38420),
    ("wip/pf7: Delta = q- -/+ q~ and the bound's e term as dq__pf_dl (SLAU049 36,733)", 38222),
    ("wip/pf7: dq__pf_post's variable shifts by a computed jump into unrolled RRA/RRC pairs (SLAU049 36,711)", 38156),
    ("wip/pf7: w = a_h u, -e_v, K w and G as one routine dq__pf_kwg ending in dq__pf_gmat (SLAU049 36,571)", 38001),
    ("wip/pf7: MOV @Rn+, &OP2 (hand-encoded) for the particle loop's G rows and dq__pf_sums' g triple (SLAU049 36,411, worst 36,994)", 37841),
    # ---- wip/pf8 (engineer G, round 8; quick bench: 200 updates, 16 particles, clean updates;
    # main measured the same way: 37,841 mspdebug / 36,411 SLAU049) ----------------------------
    ("wip/pf8: pf_update's front half as dq__pf_e (q~16, q-16, e_w, sigma e_v, sigma q~16, Delta, the e term) and dq__pf_ev9 (Delta's shift, sigma q~16* (x) Delta, ev9), same values (SLAU049 36,304, worst 36,887)", 37730),
    # engineer F (round 7, wip/fmeas): measurement / detection / shared-helper flash; quick bench, 200 updates (main 39,139 there)
    ("wip/fmeas: dq_invsqrt_u16 in 16-bit words (ADD/ADC, RLA/RLC roundings; same values; SLAU049 37,641 -> 37,560)", 39034),
    ("wip/fmeas: 32-bit compares/abs/adds as word forms in detect_distortion, ratio_quotient, asin, normalize, unit_n, measure_quat, shr, sdiv64, rotmat, quat_mul_conj; compact range table (same values; F1611 image 37,110 -> 35,764 B; SLAU049 37,474, worst 38,059)", 38927),
    # engineer E (round 7, wip/fhot): per-sample flash; quick bench, 200 updates (main 39,139 there)
    ("wip/fhot: filter.c per-sample code smaller (ADD/ADDC, CMP/SUBC helpers, calib_step, loops), calib_output by dq_atan2_fast_ba (F1611 image 37,110 -> 35,594 B; SLAU049 37,641 -> 37,526, worst 38,223 -> 38,075)", 38968),
    ("rounds 6-8 merged on main (wip/asmtidy, fset, fcal, pf7, pf8, fmeas, fhot; make mcu-bench, 600 updates: SLAU049 36,006, worst 36,573; mspdebug worst 37,918; flash 40,304 -> 32,278 B)", 37330),
]


def load_trial(broad: Path, stem: str):
    paths = [p for p in traces.broad_trials(broad) if p.stem == stem]
    if not paths:
        raise DipahrsError(f"{broad}: no BROAD trial {stem!r}")
    return traces.load(paths[0])


def prepare(tr, n_after: int, settings=None, calib_ms=None, distorted: bool = True):
    """The input of a run: (qz, settings, setup fields, calibrations, sel) with sel the indices
    of the trial's samples fed in order: the rest calibration, then n_after filter updates —
    with ``distorted``, the first half right after the calibration and the second half from
    50 samples before the first sample the host build flags as distorted (BROAD's
    disturbances start minutes into a trial; the jump is just an input the filter follows)."""
    s = settings if settings is not None else resolve_settings(tr)
    qz = firmware.quantise(tr)
    fields, cals = firmware.mcu_setup(qz, s)
    if calib_ms is not None:
        fields["calib_ms"] = int(calib_ms)
    # calibration samples: t_cal >= calib − dt/2 (filter.c); a margin of 2 samples
    dt0 = int(qz.dt_us[0])
    n_cal = int(np.ceil(fields["calib_ms"] * 1000 / dt0)) + 2
    N = len(qz.dt_us)
    sel = np.arange(min(N, n_cal + n_after))
    if distorted and n_after >= 2:
        full = host_outputs(qz, fields, cals, np.arange(N))
        flagged = np.flatnonzero((full["flags"] & 1) != 0)
        if flagged.size:
            half = n_after // 2
            start = max(n_cal + half, int(flagged[0]) - 50)
            second = np.arange(start, min(N, start + n_after - half))
            sel = np.concatenate([np.arange(n_cal + half), second])
    return qz, s, fields, cals, sel


def host_outputs(qz, fields, cals, sel):
    core = firmware.Core(calibration=dict(zip(firmware.fx.SENSORS, cals)))
    c = core.c_fields(core.settings)
    c.update(fields)
    core.set_settings_raw(c)
    return core.run_counts_raw(qz.gyr[sel], qz.acc[sel], qz.mag[sel], qz.dt_us[sel])


def host_tuples(arr):
    return [(0, *map(int, r["q"]), int(r["k"]), int(r["nd"]), int(r["dd"]), int(r["dp"]),
             int(r["flags"]), int(r["fired"])) for r in arr]


def run_mcu(elf, qz, fields, cals, sel, timeout_s=1200.0):
    """Run the samples ``sel`` in the simulator: (per-sample output tuples, cycles, result)."""
    recs = mspsim.filter_setup_records(fields, cals) + mspsim.filter_sample_records(
        qz.gyr[sel], qz.acc[sel], qz.mag[sel], qz.dt_us[sel])
    blocks = mspsim.filter_blocks(recs, mspsim.bench_slot_bytes(elf))
    res = mspsim.run_bench_blocks(elf, blocks, timeout_s=timeout_s)
    k = mspsim.FILTER_SETUP_RECORDS
    setup = res.records[k - 1]
    rc = [int.from_bytes(setup[2 * i:2 * i + 2], "little", signed=True) for i in range(5)]
    if any(rc):
        raise DipahrsError(f"{elf}: the image rejected the set-up (result codes {rc[:4]}, field {rc[4]})")
    outs = [mspsim.parse_filter_output(r) for r in res.records[k:]]
    return outs, res.cycles[k:], res


def run_iss(elf, qz, fields, cals, sel, profile_from: int):
    """The samples ``sel`` in dipahrs.msp430iss (SLAU049 cycle counts + a flat profile of the
    records from ``profile_from`` on, i.e. of the filter updates)."""
    recs = mspsim.filter_setup_records(fields, cals) + mspsim.filter_sample_records(
        qz.gyr[sel], qz.acc[sel], qz.mag[sel], qz.dt_us[sel])
    blocks = mspsim.filter_blocks(recs, mspsim.bench_slot_bytes(elf))
    return msp430iss.run_bench_blocks(elf, blocks,
                                      profile_from_record=mspsim.FILTER_SETUP_RECORDS + profile_from)


def bench(args) -> dict:
    tr = load_trial(Path(args.broad), args.trial)
    results = []
    bit_exact = True
    stack = 0
    for npart in args.particles:
        s = resolve_settings(tr, overrides={"particles": npart})
        n1 = args.samples // 2
        qz, s, fields, cals, sel = prepare(tr, args.samples, s, args.calib_ms)
        n = len(sel)
        n_cal = n - args.samples
        t0 = time.time()
        outs, cyc, res = run_mcu(args.elf, qz, fields, cals, sel)
        host = host_tuples(host_outputs(qz, fields, cals, sel))
        same = outs == host
        # the same run in the cycle-counting ISS: SLAU049 timing (and mspdebug's, as a check)
        iss = run_iss(args.elf, qz, fields, cals, sel, profile_from=n_cal)
        iss_same = (iss.cycles_mspdebug[mspsim.FILTER_SETUP_RECORDS:] == list(cyc)
                    and [mspsim.parse_filter_output(r) for r in iss.records[mspsim.FILTER_SETUP_RECORDS:]] == outs)
        bit_exact &= same
        stack = max(stack, res.stack_bytes or 0)
        flags = np.array([o[9] & 1 for o in outs[n_cal:]], bool)
        calib = np.array([o[9] & 4 for o in outs[n_cal:]], bool)
        c = np.asarray(cyc[n_cal:], float)
        run = ~calib
        # two run lengths: the first n1 updates and all of them; per update = difference
        c1, c2 = c[:n1].sum(), c.sum()
        per = mspsim.cycles_per_iteration(c1, c2, n1, len(c))
        ct = np.asarray(iss.cycles[mspsim.FILTER_SETUP_RECORDS:][n_cal:], float)
        per_t = mspsim.cycles_per_iteration(ct[:n1].sum(), ct.sum(), n1, len(ct))
        row = {"particles": npart, "cycles_per_update": round(per),
               "cycles_per_update_clean": round(float(c[run & ~flags].mean())) if np.any(run & ~flags) else None,
               "cycles_per_update_distorted": round(float(c[run & flags].mean())) if np.any(run & flags) else None,
               "cycles_max": int(c.max()), "updates": int(len(c)),
               "distorted_updates": int(np.sum(run & flags)),
               "calibration_cycles_per_sample": round(float(np.mean(cyc[:n_cal]))),
               "slau049": {"cycles_per_update": round(per_t),
                           "cycles_per_update_clean": round(float(ct[run & ~flags].mean())) if np.any(run & ~flags) else None,
                           "cycles_per_update_distorted": round(float(ct[run & flags].mean())) if np.any(run & flags) else None,
                           "cycles_max": int(ct.max()),
                           "iss_matches_mspdebug": bool(iss_same),
                           "profile": [[name, round(c_ / len(ct))] for name, c_ in iss.profile[:20]]},
               "bit_exact": bool(same), "samples_compared": len(outs),
               "sim_seconds": round(time.time() - t0, 1)}
        if not same:
            bad = next(i for i, (a, b) in enumerate(zip(outs, host)) if a != b)
            row["first_mismatch"] = bad
        print(json.dumps(row), flush=True)
        results.append(row)
    size = mspsim.image_size(args.elf)
    slot = mspsim.bench_slot_bytes(args.elf)
    out = {"mcu": "msp430f1611", "trial": args.trial, "samples_compared": None,
           "results": results,
           "flash_bytes": size.flash_bytes - slot, "ram_bytes": size.ram_bytes,
           "stack_bytes": stack, "bit_exact_vs_host": bool(bit_exact),
           "note": "mspdebug 0.22 over-counts cycles (upper bounds); 'slau049' holds the same runs "
                   "counted by dipahrs.msp430iss with the MSP430x1xx user's guide timing (checked to "
                   "reproduce mspdebug's counts with mspdebug's rules); flash excludes the "
                   f"{slot}-byte input slot of the bench image; ram_bytes is static RAM of the image "
                   "(filter state + bench buffers), the stack comes on top"}
    out["samples_compared"] = sum(r["samples_compared"] for r in results)
    return out


def write_docs(doc: Path, data: dict, baseline=None):
    lines = [SECTION, "",
             f"The filter core on the simulated MSP430F1611 (8 MHz: 40,000 cycles per sample at 200 Hz), "
             f"`make mcu-bench` (scripts/mcu_bench.py): BROAD trial `{data['trial']}`, default settings + "
             "BROAD's magnetometer lag, quantised with its sensor profile; outputs **bit-identical to the host "
             f"(cffi) build: {str(data['bit_exact_vs_host']).lower()}**. Cycles from mspdebug 0.22, which "
             "over-counts (upper bounds), and from the same runs in `dipahrs.msp430iss`, a cycle-counting "
             "simulator with the MSP430x1xx user's guide (SLAU049) instruction timing — with mspdebug's "
             "rules it reproduces mspdebug's count of every update to the cycle (tests/test_msp430_iss.py), "
             "so the two columns differ only by the timing rules (mspdebug charges the constant-generator "
             "operands #1 #2 #4 #8 #-1 as memory operands). Per update = difference of two run lengths; "
             "clean / distorted = mean bracket over updates with the distorted flag 0 / 1.", "",
             "| particles | cycles/update (mspdebug) | clean | distorted | max | cycles/update (SLAU049) | clean | distorted | max | updates (distorted) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    def n(v):
        return f"{v:,}" if isinstance(v, (int, float)) else "–"
    for r in data["results"]:
        t = r.get("slau049") or {}
        lines.append(f"| {r['particles']} | {n(r['cycles_per_update'])} | {n(r['cycles_per_update_clean'])} | "
                     f"{n(r['cycles_per_update_distorted'])} | {n(r['cycles_max'])} | "
                     f"{n(t.get('cycles_per_update'))} | {n(t.get('cycles_per_update_clean'))} | "
                     f"{n(t.get('cycles_per_update_distorted'))} | {n(t.get('cycles_max'))} | "
                     f"{r['updates']} ({r['distorted_updates']}) |")
    lines += ["", f"Flash {data['flash_bytes']:,} bytes (without the bench's input slot), static RAM "
                  f"{data['ram_bytes']:,} bytes, stack high-water {data['stack_bytes']:,} bytes.", ""]
    lines += ["How the 16-particle figure came down (clean updates, mspdebug; every step keeps the MSP430 "
              "bit-identical to the host build; the rows before the wip/* ones also keep the host's outputs "
              "(but dq_sum_q30), the wip/* rows change them within the equivalence targets and were each "
              "measured on its own branch; \"≈\": a profile-tool estimate):", "",
              "| step | cycles/update |", "|---|---|"]
    def cell(t):
        return t.replace("|", "\\|")
    lines += [f"| {cell(what)} | {c:,} |" if isinstance(c, int) else f"| {cell(what)} | {c} |"
              for what, c in HISTORY]
    r16 = next((r for r in data["results"] if r["particles"] == 16), data["results"][0])
    t16 = r16.get("slau049") or {}
    clean_dbg = r16["cycles_per_update_clean"] or r16["cycles_per_update"]
    clean_t = t16.get("cycles_per_update_clean") or t16.get("cycles_per_update") or clean_dbg
    worst_t = t16.get("cycles_max", clean_t)

    def verdict(limit):
        if worst_t <= limit:
            return f"met (worst update {worst_t:,} SLAU049 cycles, {r16['cycles_max']:,} by mspdebug)"
        if clean_t <= limit:
            return f"met on the mean clean update ({clean_t:,} SLAU049 cycles) but not by the worst ({worst_t:,})"
        return f"**not met** ({clean_t:,} SLAU049 cycles clean, {clean_dbg:,} by mspdebug)"
    lines += ["", f"Budget at 16 particles, 8 MHz: real time at 200 Hz (40,000 cycles per sample) — {verdict(40000)}; "
              f"goal 20,000 — {verdict(20000)}. The rest calibration costs "
              f"{data['results'][0]['calibration_cycles_per_sample']:,} cycles per sample (mspdebug).", ""]
    if t16.get("profile"):
        lines += [f"Where the cycles of one update go ({r16['particles']} particles, SLAU049 cycles per update, "
                  "exclusive: the instructions of each function, inlined code counted where it was inlined; "
                  "dipahrs.msp430iss's flat profile over the filter updates of the run, bench output included):", "",
                  "| function | cycles/update |", "|---|---|"]
        lines += [f"| `{name}` | {c:,} |" for name, c in t16["profile"][:15]]
        lines += [""]
    if baseline:
        lines += [baseline, ""]
    text = doc.read_text() if doc.exists() else "# Performance\n"
    block = "\n".join(lines)
    if SECTION in text:
        head, rest = text.split(SECTION, 1)
        nxt = rest.find("\n## ")
        tail = rest[nxt + 1:] if nxt >= 0 else ""
        text = head + block + ("\n" + tail if tail else "")
    else:
        text = text.rstrip("\n") + "\n\n" + block
    doc.write_text(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--broad", default=str(ROOT.parent / "shared/data/broad"))
    ap.add_argument("--trial", default=DEFAULT_TRIAL)
    ap.add_argument("--samples", type=int, default=600, help="filter updates after the rest calibration")
    ap.add_argument("--particles", type=int, nargs="+", default=[8, 16, 32])
    ap.add_argument("--calib-ms", type=int, default=None, help="rest calibration (default: the setting's)")
    ap.add_argument("--elf", default=str(DEFAULT_ELF))
    ap.add_argument("--json", default=str(ROOT / "build/mcu/bench.json"))
    ap.add_argument("--docs", default=None, help="write the MSP430 section of this markdown file")
    ap.add_argument("--baseline-note", default=None)
    ap.add_argument("--from-json", default=None, help="only write --docs from an earlier bench.json")
    args = ap.parse_args(argv)
    if args.from_json:
        data = json.loads(Path(args.from_json).read_text())
        write_docs(Path(args.docs or ROOT / "docs/PERFORMANCE.md"), data, args.baseline_note)
        return 0
    try:
        data = bench(args)
    except DipahrsError as e:
        print(f"mcu_bench: {e}", file=sys.stderr)
        return 2
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(data, indent=2) + "\n")
    print(json.dumps({k: v for k, v in data.items() if k != "results"}))
    if args.docs:
        write_docs(Path(args.docs), data, args.baseline_note)
    return 0 if data["bit_exact_vs_host"] else 1


if __name__ == "__main__":
    sys.exit(main())
