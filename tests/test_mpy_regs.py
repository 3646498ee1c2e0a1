"""The MSP430 multiplier's register layout has one definition (firmware/core/include/dipahrs/
mpy_regs.h): the assembly kernels' names (msp430/mpy16.h), mul.h's C primitives and the
run-time helpers (mspabi_hw.c) all expand to it, it matches the simulators and SLAU049, and no
second copy of the addresses creeps back into the firmware sources."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from dipahrs import msp430iss
from msp430_support import ROOT, mcu_build  # noqa: F401

INC = ROOT / "firmware" / "core" / "include"
REGS_H = INC / "dipahrs" / "mpy_regs.h"
ASM_DIR = ROOT / "firmware" / "core" / "src" / "msp430"
NAMES = ["MPY", "MPYS", "MAC", "MACS", "OP2", "RESLO", "RESHI", "SUMEXT"]
# SLAU049 ch. 7 (MSP430x1xx user's guide), table "Hardware Multiplier Registers": 0130h..013Eh
SLAU049 = dict(zip(NAMES, range(0x130, 0x140, 2)))


def _defines() -> dict:
    out = {}
    for m in re.finditer(r"^#define\s+(DQ_MPY\w+)\s+(0x[0-9A-Fa-f]+)\s*$", REGS_H.read_text(), re.M):
        out[m.group(1)] = int(m.group(2), 16)
    return out


def test_header_is_the_datasheet_layout_and_the_simulators():
    d = _defines()
    assert d["DQ_MPY16_BASE"] == msp430iss.MPY_BASE == 0x0130
    assert d["DQ_MPY32_BASE"] == msp430iss.MPY32_BASE == 0x04C0
    assert {n: d["DQ_MPY16_BASE"] + d[f"DQ_MPY_OFS_{n}"] for n in NAMES} == SLAU049


def _words(tmp_path: Path, src: str, suffix: str, flags: list) -> list:
    s = tmp_path / f"t{suffix}"
    s.write_text(src)
    o, b = tmp_path / "t.o", tmp_path / "t.bin"
    proc = subprocess.run(["clang", "--target=msp430", "-mmcu=msp430f1611", f"-I{INC}", *flags, "-c",
                           str(s), "-o", str(o)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    subprocess.run(["llvm-objcopy", "-O", "binary", "--only-section=.data", str(o), str(b)], check=True)
    raw = b.read_bytes()
    return [int.from_bytes(raw[i:i + 2], "little") for i in range(0, len(raw), 2)]


@pytest.mark.parametrize("base", [0x0130, 0x04C0])
def test_assembly_names_expand_to_the_layout(mcu_build, tmp_path, base):
    src = f'#include "{ASM_DIR / "mpy16.h"}"\n    .data\n' + "".join(f"    .word {n}\n" for n in NAMES)
    words = _words(tmp_path, src, ".S", [f"-DDQ_ASM_MPY_BASE=0x{base:04X}"])
    assert words == [a - 0x130 + base for a in SLAU049.values()]


@pytest.mark.parametrize("flags,base", [
    ([], 0x0130),                                                        # F1611: MPY16
    (["-DDIPAHRS_MUL_IMPL=DIPAHRS_MUL_MSP430_MPY32"], 0x04C0),           # F5437A: MPY32
    (["-DDIPAHRS_MUL_IMPL=DIPAHRS_MUL_MSP430_MPY32", "-DDIPAHRS_MUL_MPY_BASE=0x0130u"], 0x0130),
])
def test_c_primitives_expand_to_the_layout(mcu_build, tmp_path, flags, base):
    """mul.h's DQ__ registers (what qmath.c, measure.c and pf.c use) and the offsets as strings
    for inline asm."""
    regs = ", ".join(f"(uint16_t)(uintptr_t)&DQ__{n}" for n in NAMES)
    src = ("#include <stdint.h>\n#include <dipahrs/mul.h>\n"
           f"uint16_t tab[] = {{{regs}}};\n"
           'const char ofs[] = DQ_MPY_OFS_STR(RESLO) "," DQ_MPY_STR(DQ_MPY_OFS_SUMEXT);\n')
    words = _words(tmp_path, src, ".c", ["-std=c99", "-ffreestanding", "-Wall", "-Werror", *flags])
    assert words == [a - 0x130 + base for a in SLAU049.values()]
    proc = subprocess.run(["clang", "--target=msp430", "-mmcu=msp430f1611", f"-I{INC}", *flags, "-E",
                           str(tmp_path / "t.c")], capture_output=True, text=True, check=True)
    assert '"0xA" "," "0xE"' in proc.stdout


# the layout may appear in firmware sources only as names: no address 0x132..0x13E or
# 0x4C2..0x4CE (a base + offset) and no "BASE + 0x.." sum outside mpy_regs.h
COPY = re.compile(r"\b0x0?13[2-9A-Fa-f]\b|\b0x0?4[Cc][2-9A-Fa-f]\b|BASE\w*\s*\+\s*0x", re.M)


def _strip_comments(text: str) -> str:
    return re.sub(r"/\*.*?\*/|//[^\n]*", "", text, flags=re.S)


def test_no_second_copy_of_the_register_addresses():
    hits = []
    for p in sorted((ROOT / "firmware").rglob("*")):
        if p.suffix in (".c", ".h", ".S") and p != REGS_H:
            for m in COPY.finditer(_strip_comments(p.read_text(errors="replace"))):
                hits.append(f"{p.relative_to(ROOT)}: {m.group(0)}")
    assert not hits, hits
    # (the guard itself finds what it is meant to find)
    assert COPY.search("#define RESLO (DQ_ASM_MPY_BASE + 0xA)")
    assert COPY.search("mov &0x013A, r12") and COPY.search("mov r5, &0x04C8")
    assert not COPY.search("#define DQ_MPY16_BASE 0x0130")


def _text(tmp_path: Path, body: str, name: str) -> bytes:
    s = tmp_path / f"{name}.S"
    s.write_text(f'#include "{ASM_DIR / "mpy16.h"}"\n    .text\n{body}')
    o, b = tmp_path / f"{name}.o", tmp_path / f"{name}.bin"
    proc = subprocess.run(["clang", "--target=msp430", "-mmcu=msp430f1611", f"-I{INC}", "-c", str(s),
                           "-o", str(o)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    subprocess.run(["llvm-objcopy", "-O", "binary", "--only-section=.text", str(o), str(b)], check=True)
    return b.read_bytes()


def _lines(*ins: str) -> str:
    return "".join(f"    {i}\n" if not i.endswith(":") else f"{i}\n" for i in ins)


# each mpy16.h macro against the instructions it stands for (the kernels' refactor relies on it)
MACROS = [
    ("SHL32 r5, r6, 3", ["rla r5", "rlc r6"] * 3),
    ("SHL32 r5, r6", ["rla r5", "rlc r6"]),
    ("SHL48 r10, r9, r8, 2", ["rla r10", "rlc r9", "rlc r8"] * 2),
    ("SHL64 r13, r14, r15, r10, 2", ["rla r13", "rlc r14", "rlc r15", "rlc r10"] * 2),
    ("SAR32 r4, r5, 6", ["rra r5", "rrc r4"] * 6),
    ("NEG32 r12, r13", ["inv r12", "inv r13", "inc r12", "adc r13"]),
    ("PUSH_REGS r10, r9, r8", ["push r10", "push r9", "push r8"]),
    ("POP_REGS r8, r9, r10", ["pop r8", "pop r9", "pop r10"]),
    ("SAVE_R4_R10", [f"push r{i}" for i in range(10, 3, -1)]),
    ("RESTORE_R4_R10", [f"pop r{i}" for i in range(4, 11)]),
    ("MULT MACS, 2(r12), r5", ["mov 2(r12), &MACS", "mov r5, &OP2"]),
    ("RES_ADD r11, r10, r9, r8", ["add &RESLO, r11", "addc &RESHI, r10", "adc r9", "adc r8"]),
    ("RES_ADD r8, r9", ["add &RESLO, r8", "addc &RESHI, r9"]),
    ("RES_SUB r8, r9, r10", ["sub &RESLO, r8", "subc &RESHI, r9", "sbc r10"]),
    ("MUL32_COL1 r7, r8, r9, r10, r11", ["mov r7, &MPY", "mov r9, &OP2", "mov &RESLO, r11",
                                         "mov &RESHI, &RESLO", "mov #0, &RESHI", "mov r7, &MAC",
                                         "mov r10, &OP2", "mov r8, &MAC", "mov r9, &OP2"]),
    ("MUL32_COL2 r6", ["mov &RESLO, r6", "mov &RESHI, &RESLO", "mov &SUMEXT, &RESHI"]),
    ("MUL32_COL2", ["mov &RESHI, &RESLO", "mov &SUMEXT, &RESHI"]),
    # the labelled ones inside a caller's numeric-label jump: it still lands on the caller's 1:
    ("jmp 1f\n    ABS32 r6, r7\n    SEXT32 r7, r11\n1:  ret",
     ["jmp 1f", "tst r7", "jge 2f", "inv r6", "inv r7", "inc r6", "adc r7", "2:",
      "clr r11", "tst r7", "jge 3f", "mov #-1, r11", "3:", "1:", "ret"]),
]


@pytest.mark.parametrize("macro,expansion", MACROS, ids=[m[0].split()[0] for m in MACROS])
def test_macro_is_its_expansion(mcu_build, tmp_path, macro, expansion):
    got = _text(tmp_path, f"    {macro}\n", "m")
    want = _text(tmp_path, _lines(*expansion), "w")
    assert got == want and len(got) > 0
