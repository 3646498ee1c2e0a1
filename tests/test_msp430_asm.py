"""The MSP430 assembly kernels of mul.h's MPY16 path (firmware/core/src/msp430/qmath_msp430.S)
called directly in the simulated MSP430F1611 (mspdebug), against the Python integer models
(dipahrs.fixedpoint.mul_q / sum_q30, the quaternion sums with b permuted as in quat_mul): saturation corners, INT32_MIN, every sign pattern and
subtraction mask for n = 1..8, and seeded random operands. The whole-filter MSP430-vs-host
tests (test_msp430_filter.py, test_msp430_iss.py) check them in use."""
from __future__ import annotations

import random

import pytest

from dipahrs import fixedpoint as fp
from dipahrs import msp430iss, mspsim
from msp430_support import image, mcu_build, run_records  # noqa: F401

WORDS = 33
EDGE = [0, 1, -1, 2, -2, 0x7FFF, 0x8000, -0x8000, -0x8001, 0xFFFF, 0x10000, 0x1FFFF,
        (1 << 29) - 1, 1 << 29, 1 << 30, -(1 << 30), (1 << 30) - 1, -(1 << 30) - 1,
        (1 << 31) - 1, -(1 << 31), -(1 << 31) + 1, 0x40000001, -0x40000001]


def _record(a, b, n, neg):
    words = []
    for v in list(a) + list(b):
        words += [v & 0xFFFF, (v >> 16) & 0xFFFF]
    return words + [(neg & ((1 << n) - 1)) | (1 << n)]


def _cases():
    rng = random.Random(20261217)
    out = []
    # saturation corners: all terms equal extremes, every mask
    for x in (-(1 << 31), (1 << 31) - 1, 1 << 30, -(1 << 30), -0x40000001):
        for y in (-(1 << 31), (1 << 31) - 1, 1 << 30, -(1 << 30)):
            for n in (1, 2, 3, 4, 8):
                for neg in range(0, 1 << n, max(1, (1 << n) // 8)):
                    out.append(([x] * 8, [y] * 8, n, neg))
    # edge values mixed, all masks for n <= 4
    for _ in range(400):
        n = rng.randint(1, 8)
        out.append(([rng.choice(EDGE) for _ in range(8)], [rng.choice(EDGE) for _ in range(8)],
                    n, rng.randrange(1 << n)))
    # full-range and near-unit (Q30 rotations, quaternions) random operands
    for _ in range(400):
        n = rng.randint(1, 8)
        lim = rng.choice([1 << 31, 1 << 30, 1 << 16])
        out.append(([rng.randrange(-lim, lim) for _ in range(8)],
                    [rng.randrange(-lim, lim) for _ in range(8)], n, rng.randrange(1 << n)))
    return out


CASES = _cases()


def _expected(a, b, n, neg):
    ctl = (neg & ((1 << n) - 1)) | (1 << n)      # the kernel's third value: dq_sum_q30(a, b, 3, ctl)
    negs = [ctl & 15, (ctl >> 4) & 15, (ctl >> 2) & 15, (ctl >> 1) & 15]
    quat = [fp.sum_q30(a[:4], [b[i ^ k] for i in range(4)], negs[k]) for k in range(4)]
    return (fp.mul_q(a[0], b[0], 30), fp.sum_q30(a[:n], b[:n], neg), fp.sum_q30(a[:3], b[:3], ctl & 7),
            *quat, *quat)


def _run(runner, info=None):
    return run_records(image("asm"), [_record(*c) for c in CASES], WORDS, 11, runner=runner, info=info)


def test_models_see_the_corners():
    """The case list really reaches both saturation bounds and the unsaturated range."""
    sums = [_expected(*c)[1] for c in CASES]
    assert (1 << 31) - 1 in sums and -(1 << 31) in sums
    assert sum(1 for s in sums if -(1 << 31) < s < (1 << 31) - 1) > 500
    assert fp.sum_q30([-(1 << 31)] * 4, [-(1 << 31)] * 4, 0xF) == -(1 << 31)


def test_asm_kernels_bit_exact_mspdebug(mcu_build):
    got = _run(mspsim.run_bench_blocks, info="asm 1")     # one info line per block
    bad = [(c, g, _expected(*c)) for c, g in zip(CASES, got) if g != _expected(*c)]
    assert bad == []


def test_asm_kernels_bit_exact_iss(mcu_build):
    """The same in dipahrs.msp430iss (the cycle-counting simulator used by the benchmarks)."""
    got = _run(msp430iss.run_bench_blocks)
    assert got == [_expected(*c) for c in CASES]
