"""Shared pieces of the tests/test_msp430_*.py files: the session build of the MSP430
images (``make firmware mcu-test-images``), Python-integer models of the arithmetic, and
readers for the input blocks linked into the images.

The toolchain (clang, lld, llvm, mspdebug, gcc) is installed by ``.ci/run``: when a tool
is missing these tests skip on a developer machine but fail under ``CI=true``.
"""
from __future__ import annotations

import shutil
import struct
import subprocess
import sys
from pathlib import Path
from typing import List, Tuple

import pytest

from dipahrs import mspsim
from _ci import skip_or_fail

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build"
TEST_IMAGES = BUILD / "mcu" / "test"
TOOLS = ["clang", "ld.lld", "llvm-ar", "llvm-nm", "llvm-size", "llvm-objcopy", "llvm-objdump",
         "mspdebug", "gcc", "make"]

sys.path.insert(0, str(ROOT / "scripts"))
import msp430_blocks  # noqa: E402  (the op table of mspabi_kernel.c)


def _missing(what: str):
    skip_or_fail(f"MSP430 toolchain incomplete: {what}", "required under CI=true; .ci/run installs it")


@pytest.fixture(scope="session")
def mcu_build() -> Path:
    """Builds (incrementally) the firmware and the test images once per session."""
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        _missing("missing " + ", ".join(missing))
    proc = subprocess.run(["make", "-s", "-j2", f"PY_SYS={sys.executable}", "firmware",
                           "mcu-test-images"], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail("make firmware mcu-test-images failed:\n" + proc.stdout[-3000:]
                    + proc.stderr[-3000:])
    return BUILD


def image(name: str) -> Path:
    return TEST_IMAGES / f"{name}.elf"


def block_records(elf: Path) -> List[Tuple[int, ...]]:
    """The records of the input block linked into a bench image, as 16-bit words."""
    hdr = mspsim.bench_header(elf)
    sym = mspsim.read_symbols(elf)[mspsim.BENCH_INPUT]
    n = hdr.records * hdr.record_words
    raw = mspsim.ElfImage(elf).read(sym.address + 2 * mspsim.BENCH_HEADER_WORDS, 2 * n)
    words = struct.unpack(f"<{n}H", raw)
    w = hdr.record_words
    return [tuple(words[i * w:(i + 1) * w]) for i in range(hdr.records)]


def host_bench(program: Path, block: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(program), str(block)], capture_output=True, text=True)


# ------------------------------------------------------------------------ models --
def signed(v: int, bits: int) -> int:
    v &= (1 << bits) - 1
    return v - (1 << bits) if v >> (bits - 1) else v


def sat(x: int, bits: int) -> int:
    return max(-(1 << (bits - 1)), min((1 << (bits - 1)) - 1, x))


def round_shift(p: int, n: int) -> int:
    """floor((p + 2^(n-1)) / 2^n): round half up (Python's >> floors)."""
    return (p + (1 << (n - 1))) >> n


#: mul_kernel.c emits these, in order: (name, bytes)
#: dq_mul_s32_s32_rshr(a, b, n) for these n (RSHR_N in mul_kernel.c; the MPY path's range is 17..47)
RSHR_N = (1, 9, 15, 16, 17, 18, 23, 24, 25, 28, 31, 32, 33, 40, 46, 47, 48, 62)
#: qmath.h's dq_rshr32(a, n) for these constant n (MSP430 asm paths for 8..16)
RS_N = (8, 9, 10, 11, 12, 15, 16)
MUL_FIELDS = [("s16", 4), ("u16", 4), ("s16_u16", 4), ("s16_q15", 2), ("s32_s16_q15", 4),
              ("s32_s32_q30", 4), ("s32_s32_q31", 4)] + [(f"rshr{n}", 4) for n in RSHR_N] + [("s64", 8)] \
    + [("sum4", 4), ("sum4n", 4), ("sum3", 4)] + [(f"rs{n}", 4) for n in RS_N]
#: dq_sum_q30 operands of mul_kernel.c: x = (a, b, a, b), y = (b, a, b, b); sum4 all added,
#: sum4n terms 1 and 3 subtracted, sum3 the first three with term 2 subtracted
SUM_CASES = (("sum4", 4, 0x0), ("sum4n", 4, 0xA), ("sum3", 3, 0x4))


def mul_expected(rec: Tuple[int, int, int, int]) -> dict:
    """What dq_mul_* must return for one mul_kernel.c record, by Python big ints."""
    w0, w1, w2, w3 = rec
    a, b = signed(w0 | (w1 << 16), 32), signed(w2 | (w3 << 16), 32)
    a16, b16 = signed(w0, 16), signed(w2, 16)
    return {
        "s16": a16 * b16,
        "u16": w0 * w2,
        "s16_u16": a16 * w2,
        "s16_q15": sat(round_shift(a16 * b16, 15), 16),
        "s32_s16_q15": sat(round_shift(a * b16, 15), 32),
        "s32_s32_q30": sat(round_shift(a * b, 30), 32),
        "s32_s32_q31": sat(round_shift(a * b, 31), 32),
        **{f"rshr{n}": sat(round_shift(a * b, n), 32) for n in RSHR_N},
        "s64": a * b,
        **{f"rs{n}": round_shift(a, n) for n in RS_N},
        **{name: sum_q30_model([a, b, a, b][:n], [b, a, b, b][:n], neg) for name, n, neg in SUM_CASES},
    }


def sum_q30_model(xs, ys, neg):
    """dq_sum_q30: Σ ±floor(x·y / 2^16), one rounding by 2^14, saturated (mul.h)."""
    t = sum(-((x * y) >> 16) if (neg >> i) & 1 else (x * y) >> 16 for i, (x, y) in enumerate(zip(xs, ys)))
    return sat(round_shift(t, 14), 32)


def mul_decode(out: bytes) -> dict:
    vals, pos = {}, 0
    for name, size in MUL_FIELDS:
        raw = int.from_bytes(out[pos:pos + size], "little")
        vals[name] = raw if name == "u16" else signed(raw, 8 * size)
        pos += size
    assert pos == len(out), f"record of {len(out)} bytes, expected {pos}"
    return vals


def mul_mismatches(records, outputs) -> dict:
    """{primitive: [(record, got, expected), ...]} over all records."""
    bad: dict = {}
    assert len(records) == len(outputs)
    for rec, out in zip(records, outputs):
        got, exp = mul_decode(out), mul_expected(rec)
        for name, _ in MUL_FIELDS:
            if got[name] != exp[name]:
                bad.setdefault(name, []).append((rec, got[name], exp[name]))
    return bad


def mspabi_expected(op: int, a: int, b: int) -> int:
    """The 64-bit word mspabi_kernel.c emits for one record (the helpers' documented
    semantics, including division by zero and INT_MIN / -1)."""
    name, w, kind = msp430_blocks.MSPABI_OPS[op]
    m = (1 << w) - 1
    if kind == "mul":
        return (a * b) & m
    if kind == "smulw":
        return (signed(a, w) * signed(b, w)) & ((1 << 2 * w) - 1)
    if kind == "umulw":
        return (a & m) * (b & m)
    if kind in ("sdiv", "srem"):
        x, y = signed(a, w), signed(b, w)
        if y == 0:
            q, r = (-1 if x >= 0 else 1), x
        else:
            q = abs(x) // abs(y)
            q = q if (x < 0) == (y < 0) else -q
            r = x - y * q
        return (q if kind == "sdiv" else r) & m
    if kind in ("udiv", "urem"):
        x, y = a & m, b & m
        q, r = (m, x) if y == 0 else divmod(x, y)
        return (q if kind == "udiv" else r) & m
    n = b & (w - 1)
    if kind == "shl":
        return (a << n) & m
    if kind == "sar":
        return (signed(a, w) >> n) & m
    if kind == "shr":
        return (a & m) >> n
    raise AssertionError(f"unknown kind {kind}")


def mspabi_operands(rec: Tuple[int, ...]) -> Tuple[int, int, int]:
    op = rec[0]
    a = sum(rec[1 + k] << (16 * k) for k in range(4))
    b = sum(rec[5 + k] << (16 * k) for k in range(4))
    return op, a, b


# ------------------------------------------------------- helper test images --
def slot_blocks(elf: Path, records, words: int) -> List[bytes]:
    """``records`` (each ``words`` 16-bit words) split into input blocks that fit the image's
    flash slot (header included), in order."""
    per = (mspsim.bench_slot_bytes(elf) - 2 * mspsim.BENCH_HEADER_WORDS) // (2 * words)
    if per < 1:
        raise ValueError(f"{elf}: a record of {words} words does not fit its input slot")
    return [mspsim.bench_block(records[i:i + per], words) for i in range(0, len(records), per)]


def int32s(raw: bytes) -> Tuple[int, ...]:
    """A record of the console output as little-endian signed 32-bit words."""
    if len(raw) % 4:
        raise ValueError(f"a record of {len(raw)} bytes is not a whole number of int32 words")
    return tuple(int.from_bytes(raw[i:i + 4], "little", signed=True) for i in range(0, len(raw), 4))


def run_records(elf: Path, records, words: int, out_words: int, *, runner=None,
                info: str = None) -> List[Tuple[int, ...]]:
    """Runs a helper test image over ``records`` (streamed through its slot in blocks) and
    returns its output, one tuple of ``out_words`` int32 per input record. ``runner``:
    ``mspsim.run_bench_blocks`` (mspdebug, the default) or ``msp430iss.run_bench_blocks``;
    ``info``: the one info line every block must print (the image's name), checked."""
    res = (runner or mspsim.run_bench_blocks)(elf, slot_blocks(elf, records, words))
    if info is not None:
        assert res.info and set(res.info) == {info}, res.info
    assert len(res.records) == len(records)
    got = [int32s(r) for r in res.records]
    assert all(len(g) == out_words for g in got), {len(g) for g in got}
    return got
