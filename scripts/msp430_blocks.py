#!/usr/bin/env python3
"""Input blocks for the MSP430 bench and test images (``make firmware``,
``make mcu-test-images``): seeded random records plus edge cases, in the bench block
format of ``firmware/ports/msp430/bench/bench.h`` (see ``dipahrs.mspsim.bench_block``).

    python3 scripts/msp430_blocks.py NAME --seed S -o OUT.bin

NAME: toy (toy_kernel.c: 9 int16 sensor words), mul (mul_kernel.c: two int32),
mspabi / mspabi_mul (mspabi_kernel.c: op + two 64-bit operands; all helpers / the
multiplies only), cycles (mul_cycles.c: op, iteration count), stack<N> (crt0_kernel.c:
one record, recursion depth N), irq (irq_kernel.c: one record).

Only the inputs come from here; the tests compute what the outputs must be
independently (Python integers), reading the inputs back from the built images.
Standard library only (runs before the venv exists).
"""
from __future__ import annotations

import argparse
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "host"))
from dipahrs.mspsim import bench_block  # noqa: E402

M16 = 0xFFFF
M32 = 0xFFFFFFFF
M64 = 0xFFFFFFFFFFFFFFFF

#: mspabi_kernel.c operations: id -> (name, width of the operands in bits, kind)
#: kind: mul, div (signed/unsigned by name), shift
MSPABI_OPS = {
    0: ("mpyi", 16, "mul"), 1: ("divi", 16, "sdiv"), 2: ("remi", 16, "srem"),
    3: ("divu", 16, "udiv"), 4: ("remu", 16, "urem"),
    5: ("mpyl", 32, "mul"), 6: ("mpyl_w16", 16, "smulw"),
    7: ("divli", 32, "sdiv"), 8: ("remli", 32, "srem"),
    9: ("divul", 32, "udiv"), 10: ("remul", 32, "urem"),
    11: ("slll", 32, "shl"), 12: ("sral", 32, "sar"), 13: ("srll", 32, "shr"),
    14: ("mpyll", 64, "mul"), 15: ("mpyll_ws", 32, "smulw"), 16: ("mpyll_wu", 32, "umulw"),
    17: ("divlli", 64, "sdiv"), 18: ("remlli", 64, "srem"),
    19: ("divull", 64, "udiv"), 20: ("remull", 64, "urem"),
    21: ("ashldi3", 64, "shl"), 22: ("ashrdi3", 64, "sar"), 23: ("lshrdi3", 64, "shr"),
}
MSPABI_MUL_OPS = [k for k, (_, _, kind) in MSPABI_OPS.items() if "mul" in kind]

#: mul_cycles.c: operations 0..16, timed at two iteration counts
CYCLES_OPS = 17
CYCLES_N = (64, 192)


def edges(width: int) -> list:
    """Bit patterns that catch carry, sign and saturation mistakes at this width."""
    m = (1 << width) - 1
    top = 1 << (width - 1)
    vals = {0, 1, 2, 3, m, m - 1, top, top - 1, top + 1, top >> 1, (top >> 1) - 1,
            m ^ (top >> 1)}
    for k in range(16, width, 16):               # word boundaries
        vals |= {(1 << k) - 1, 1 << k, (1 << k) + 1, m ^ ((1 << k) - 1), m ^ (1 << k)}
        vals |= {(1 << k) | top, ((1 << k) - 1) | top}
    if width >= 32:
        vals |= {0x7FFF, 0x8000, 0xFFFF, 0x7FFF7FFF, 0x80008000 & m, 0x8000FFFF & m}
    return sorted(v & m for v in vals)


def word_split(value: int, n_words: int) -> list:
    return [(value >> (16 * i)) & M16 for i in range(n_words)]


def toy_records(rng: random.Random, n: int) -> list:
    out = []
    for i in range(n):
        rec = []
        for j in range(9):
            r = rng.random()
            if r < 0.04:
                v = rng.choice((-32768, 32767, 0, -1))
            elif r < 0.5:
                v = int(rng.gauss(0, 2000))
            else:
                v = rng.randint(-32768, 32767)
            rec.append(max(-32768, min(32767, v)))
        out.append(rec)
    return out


def tie_pair(rng: random.Random, n: int, bits_a: int, bits_b: int) -> tuple:
    """Operands whose exact product is an odd multiple of 2^(n-1): exactly half an LSB
    after the shift by n, where rounding half up matters. a = x * 2^i, b = y * 2^j with
    x, y odd and i + j = n - 1; a fits bits_a, b fits bits_b (signed)."""
    while True:
        i = rng.randint(max(0, n - bits_b + 1), min(n - 1, bits_a - 2))
        j = n - 1 - i
        x = rng.randrange(1, 1 << max(1, bits_a - 1 - i), 2) * rng.choice((1, -1))
        y = rng.randrange(1, 1 << max(1, bits_b - 1 - j), 2) * rng.choice((1, -1))
        a, b = x << i, y << j
        if -(1 << (bits_a - 1)) <= a < (1 << (bits_a - 1)) and \
                -(1 << (bits_b - 1)) <= b < (1 << (bits_b - 1)):
            return a, b


def mul_records(rng: random.Random) -> list:
    e = edges(32)
    e = [v for v in e if v not in (2, 3)] + [0x40000000, 0xC0000000, 0x3FFFFFFF]
    pairs = [(a, b) for a in e for b in e]
    # rounding ties of each primitive: s16_q15 (16x16, n=15), s32_s16_q15 (32x16, 15),
    # q30 and q31 (32x32); the 16-bit operands sit in the low words
    for _ in range(25):
        a, b = tie_pair(rng, 15, 16, 16)
        pairs.append((a & M16, b & M16))
        a, b = tie_pair(rng, 15, 32, 16)
        pairs.append((a & M32, b & M16))
        for n in (30, 31):
            a, b = tie_pair(rng, n, 32, 32)
            pairs.append((a & M32, b & M32))
    pairs += [(rng.getrandbits(32), rng.getrandbits(32)) for _ in range(200)]
    # small magnitudes (typical Q-format data) and 16-bit-range operands
    pairs += [(rng.randint(-70000, 70000) & M32, rng.randint(-70000, 70000) & M32)
              for _ in range(100)]
    rng.shuffle(pairs)
    return [word_split(a, 2) + word_split(b, 2) for a, b in pairs]


def mspabi_records(rng: random.Random, ops) -> list:
    recs = []
    for op in ops:
        name, width, kind = MSPABI_OPS[op]
        m = (1 << width) - 1
        e = edges(width)
        if kind in ("shl", "sar", "shr"):
            vals = [rng.choice(e) for _ in range(6)] + [rng.getrandbits(width) for _ in range(6)]
            cases = [(a, n) for a in vals for n in sorted({0, 1, 15, 16, 17, width - 1,
                                                            rng.randrange(width)})]
        else:
            picks = [rng.choice(e) for _ in range(24)]
            cases = [(picks[i], picks[-1 - i]) for i in range(12)]
            cases += [(rng.getrandbits(width), rng.getrandbits(width)) for _ in range(20)]
            # operands of mixed magnitude: dividends >> divisors, small products
            cases += [(rng.getrandbits(width), rng.getrandbits(rng.randint(1, width)))
                      for _ in range(10)]
            if "div" in kind or "rem" in kind:
                top = 1 << (width - 1)
                cases += [(top, m), (top, 1), (m, m), (5, 0), (top, 0), (0, 0),
                          ((-7) & m, 2), (7, (-2) & m), ((-7) & m, (-2) & m)]
        for a, b in cases:
            recs.append([op] + word_split(a & M64, 4) + word_split(b & M64, 4))
    rng.shuffle(recs)
    return recs


def cycles_records() -> list:
    return [[op, n] for op in range(CYCLES_OPS) for n in CYCLES_N]


def make_block(name: str, seed: int) -> bytes:
    rng = random.Random(f"{name}:{seed}")
    if name == "toy":
        return bench_block(toy_records(rng, 512), 9)
    if name == "mul":
        return bench_block(mul_records(rng), 4)
    if name == "mspabi":
        return bench_block(mspabi_records(rng, sorted(MSPABI_OPS)), 9)
    if name == "mspabi_mul":
        return bench_block(mspabi_records(rng, MSPABI_MUL_OPS), 9)
    if name == "cycles":
        return bench_block(cycles_records(), 2)
    if name == "irq":                     # irq_kernel.c: main a*b, handler c*d
        return bench_block([[1234, -567, 300, 301]], 4)
    if name == "timing":                  # timing_kernel.c: one empty record
        return bench_block([[0]], 1)
    if name.startswith("stack") and name[5:].isdigit():    # crt0_kernel.c: one depth
        return bench_block([[int(name[5:])]], 1)
    raise SystemExit(f"msp430_blocks: unknown block '{name}' "
                     "(toy, mul, mspabi, mspabi_mul, cycles, stack<N>, irq, timing)")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("name")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("-o", "--out", required=True)
    args = p.parse_args(argv)
    data = make_block(args.name, args.seed)
    Path(args.out).write_bytes(data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
