"""A cycle-counting instruction-set simulator of the classic MSP430 CPU (MSP430F1611), for
the filter bench images: the same programs as mspdebug's ``sim`` driver runs, two cycle
counts side by side.

Why: mspdebug 0.22 charges the constant-generator operands (``#1 #2 #4 #8 #-1``, encoded as
register R2/R3 in the indexed/indirect modes) as if they were memory operands (``#1`` as an
indexed operand, 3 cycles instead of 1; the others as indirect ones, 2 instead of 1; PUSH
of ``#4``/``#8`` 5 instead of 3). Its counts are upper bounds. This simulator counts both:

* ``cycles``: the CPU's timing as the MSP430x1xx Family User's Guide (SLAU049, tables
  "Format I/II instruction cycles") gives it, constant-generator operands as register
  operands;
* ``cycles_mspdebug``: mspdebug 0.22's rules, so that a run can be checked against
  mspdebug to the cycle (tests/test_msp430_iss.py does, on the filter bench image).

It also keeps a per-instruction-address histogram of cycles (a flat profile: cycles by
function, :func:`profile_by_function`).

What it models: the CPU (27 instructions + emulated ones, all seven addressing modes, the
constant generators, byte/word operations with the flags), the 16x16 hardware multiplier at
0x130 (or the F5xx MPY32's 16-bit-compatible registers at 0x4C0) (MPY, MPYS, MAC, MACS, OP2, RESLO, RESHI, SUMEXT as mspdebug's ``hwmult``), the
bench console byte at 0x00FF. Not modelled: interrupts, low-power modes, the other
peripherals (their registers are plain memory) — the bench images use none of them.
The execution loop is compiled with numba (about 20-60 M instructions/s).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from numba import njit

from . import mspsim
from .errors import DipahrsError


class IssError(DipahrsError):
    """The simulated program did something the simulator does not model, or did not stop."""


MEM = 65536
CONSOLE = 0x00FF
MPY_BASE = 0x0130          # F1xx MPY; the F5xx MPY32's 16-bit-compatible registers: 0x04C0
MPY32_BASE = 0x04C0
# state vector layout (int64): counters, multiplier registers, the multiplier's base address
S_CYC, S_CYC_DBG, S_INSN, S_OP1, S_OP2, S_MODE, S_RES, S_SUMEXT, S_OUTLEN, S_ERR, S_ERRPC, S_MPYB = range(12)
ERR_NONE, ERR_OPCODE, ERR_LIMIT, ERR_OUTPUT = 0, 1, 2, 3


@njit(cache=True)
def _rd(mem, st, addr, byte):
    base = st[S_MPYB]
    if addr < 0x600 and base <= addr < base + 16:             # the multiplier's registers
        off = (addr & 0xFFFE) - base
        if off < 8:
            v = st[S_OP1]
        elif off == 8:
            v = st[S_OP2]
        elif off == 10:
            v = st[S_RES] & 0xFFFF
        elif off == 12:
            v = (st[S_RES] >> 16) & 0xFFFF
        else:
            v = st[S_SUMEXT]
        if byte:
            return (v >> (8 * (addr & 1))) & 0xFF
        return v
    if byte:
        return np.int64(mem[addr])
    a = addr & 0xFFFE
    return np.int64(mem[a]) | (np.int64(mem[a + 1]) << 8)


@njit(cache=True)
def _multiply(st):
    op1 = st[S_OP1]
    op2 = st[S_OP2]
    mode = st[S_MODE]
    if mode & 2:
        a = np.int64(op1) - (65536 if op1 & 0x8000 else 0)
        b = np.int64(op2) - (65536 if op2 & 0x8000 else 0)
        im = (a * b) & 0xFFFFFFFF
    else:
        im = op1 * op2
    if mode & 4:
        t = st[S_RES] + im
        st[S_RES] = t & 0xFFFFFFFF
        if mode & 2:
            st[S_SUMEXT] = 0xFFFF if st[S_RES] & 0x80000000 else 0
        else:
            st[S_SUMEXT] = t >> 32
    else:
        st[S_RES] = im
        st[S_SUMEXT] = (0xFFFF if im & 0x80000000 else 0) if mode & 2 else 0


@njit(cache=True)
def _wr(mem, st, out, addr, val, byte):
    base = st[S_MPYB]
    if addr < 0x600:
        if byte and addr == CONSOLE:
            n = st[S_OUTLEN]
            if n < out.shape[0]:
                out[n] = val & 0xFF
                st[S_OUTLEN] = n + 1
            else:
                st[S_ERR] = ERR_OUTPUT
        a = addr & 0xFFFE
        if base <= a < base + 16 and not byte:
            off = a - base
            if off < 8:
                st[S_OP1] = val
                st[S_MODE] = off
            elif off == 8:
                st[S_OP2] = val
                _multiply(st)
            elif off == 10:
                st[S_RES] = (st[S_RES] & 0xFFFF0000) | val
            elif off == 12:
                st[S_RES] = (st[S_RES] & 0xFFFF) | (val << 16)
            return
    if byte:
        mem[addr] = val & 0xFF
    else:
        a = addr & 0xFFFE
        mem[a] = val & 0xFF
        mem[a + 1] = (val >> 8) & 0xFF


@njit(cache=True)
def _source(mem, st, regs, as_, reg, byte, mask):
    """The source operand (value, address) of addressing mode As on register reg, the
    constant generators included (R3: 0, 1, 2, -1; R2 in modes 2, 3: 4, 8); the extension
    word and @Rn+ advance the registers."""
    addr = 0
    if as_ == 0:
        return (0 if reg == 3 else regs[reg] & mask), addr
    if as_ == 1:
        if reg == 3:
            return 1, addr
        ext = np.int64(mem[regs[0]]) | (np.int64(mem[regs[0] + 1]) << 8)
        regs[0] = (regs[0] + 2) & 0xFFFF
        addr = ext if reg == 2 else (ext + regs[reg]) & 0xFFFF
        return _rd(mem, st, addr, byte), addr
    if as_ == 2:
        if reg == 2:
            return 4, addr
        if reg == 3:
            return 2, addr
        addr = regs[reg]
        return _rd(mem, st, addr, byte), addr
    if reg == 2:
        return 8, addr
    if reg == 3:
        return mask, addr
    addr = regs[reg]
    regs[reg] = (addr + (1 if (byte and reg != 0) else 2)) & 0xFFFF
    return _rd(mem, st, addr, byte), addr


@njit(cache=True)
def _run(mem, regs, st, out, stops, prof, max_insns):
    """Execute until the PC is at one of ``stops`` (checked before each instruction, not
    at the first one) or ``max_insns`` instructions ran. Returns the stop index, or -1."""
    first = True
    limit = st[S_INSN] + max_insns
    while True:
        pc = regs[0]
        if not first:
            for i in range(stops.shape[0]):
                if stops[i] == pc:
                    return i
        first = False
        if st[S_INSN] >= limit:
            st[S_ERR] = ERR_LIMIT
            return -1
        ipc = pc
        ins = np.int64(mem[pc]) | (np.int64(mem[pc + 1]) << 8)
        regs[0] = (pc + 2) & 0xFFFF
        cyc = 0
        dbg = 0
        sr = regs[2]
        if ins >= 0x4000:                                  # Format I
            opc = ins >> 12
            sreg = (ins >> 8) & 0xF
            ad = (ins >> 7) & 1
            byte = (ins >> 6) & 1
            as_ = (ins >> 4) & 3
            dreg = ins & 0xF
            mask = 0xFF if byte else 0xFFFF
            msb = 0x80 if byte else 0x8000
            # source
            cg = (sreg == 3) or (sreg == 2 and as_ >= 2)
            src, _a = _source(mem, st, regs, as_, sreg, byte, mask)
            # destination
            daddr = 0
            if ad == 0:
                dst = regs[dreg] & mask
            else:
                ext = np.int64(mem[regs[0]]) | (np.int64(mem[regs[0] + 1]) << 8)
                regs[0] = (regs[0] + 2) & 0xFFFF
                daddr = ext if dreg == 2 else (ext + regs[dreg]) & 0xFFFF
                dst = _rd(mem, st, daddr, byte) if opc != 4 else 0
            # timing (SLAU049) and mspdebug 0.22's
            smode = 0 if cg else as_
            if ad == 0 and dreg == 0:
                cyc = 2 if smode == 0 or smode == 2 else 3
                dbg = 2 if as_ == 0 or as_ == 2 else 3
            else:
                cyc = (1, 3, 2, 2)[smode] + (3 if ad == 1 else 0)
                dbg = (1, 3, 2, 2)[as_] + (3 if ad == 1 else 0)
            res = 0
            write = True
            c = sr & 1
            if opc == 4:                                   # MOV
                res = src
            elif opc == 5 or opc == 6 or opc == 7 or opc == 8 or opc == 9:
                # ADD, ADDC, SUBC, SUB, CMP
                s = src
                if opc >= 7:
                    s = (~src) & mask
                if opc == 5:
                    carry = 0
                elif opc == 6 or opc == 7:
                    carry = c
                else:
                    carry = 1
                r = s + dst + carry
                res = r & mask
                nsr = sr & ~0x0107
                if res == 0:
                    nsr |= 2
                if res & msb:
                    nsr |= 4
                if r > mask:
                    nsr |= 1
                if (~(s ^ dst)) & (s ^ res) & msb:
                    nsr |= 0x100
                regs[2] = nsr
                if opc == 9:
                    write = False
            elif opc == 10:                                # DADD
                r = 0
                cc = c
                for k in range(4 if not byte else 2):
                    d = ((src >> (4 * k)) & 0xF) + ((dst >> (4 * k)) & 0xF) + cc
                    cc = 0
                    if d > 9:
                        d -= 10
                        cc = 1
                    r |= d << (4 * k)
                res = r & mask
                nsr = sr & ~0x0107
                if res == 0:
                    nsr |= 2
                if res & msb:
                    nsr |= 4
                if cc:
                    nsr |= 1
                regs[2] = nsr
            elif opc == 11 or opc == 15:                   # BIT, AND
                res = src & dst
                nsr = sr & ~0x0107
                if res == 0:
                    nsr |= 2
                else:
                    nsr |= 1
                if res & msb:
                    nsr |= 4
                regs[2] = nsr
                if opc == 11:
                    write = False
            elif opc == 12:                                # BIC
                res = dst & ~src & mask
            elif opc == 13:                                # BIS
                res = (dst | src) & mask
            else:                                          # XOR
                res = (dst ^ src) & mask
                nsr = sr & ~0x0107
                if res == 0:
                    nsr |= 2
                else:
                    nsr |= 1
                if res & msb:
                    nsr |= 4
                if src & dst & msb:
                    nsr |= 0x100
                regs[2] = nsr
            if write:
                if ad == 0:
                    regs[dreg] = res & mask            # byte ops clear the high byte
                else:
                    _wr(mem, st, out, daddr, res, byte)
        elif ins >= 0x2000:                                # jumps
            cond = (ins >> 10) & 7
            off = ins & 0x3FF
            if off & 0x200:
                off -= 0x400
            n = (sr >> 2) & 1
            z = (sr >> 1) & 1
            cf = sr & 1
            v = (sr >> 8) & 1
            if cond == 0:
                take = z == 0
            elif cond == 1:
                take = z == 1
            elif cond == 2:
                take = cf == 0
            elif cond == 3:
                take = cf == 1
            elif cond == 4:
                take = n == 1
            elif cond == 5:
                take = n == v
            elif cond == 6:
                take = n != v
            else:
                take = True
            if take:
                regs[0] = (np.int64(regs[0]) + 2 * off) & 0xFFFF
            cyc = 2
            dbg = 2
        elif (ins & 0xFC00) == 0x1000:                     # Format II
            opc = (ins >> 7) & 7
            byte = (ins >> 6) & 1
            as_ = (ins >> 4) & 3
            reg = ins & 0xF
            mask = 0xFF if byte else 0xFFFF
            msb = 0x80 if byte else 0x8000
            cg = (reg == 3) or (reg == 2 and as_ >= 2)
            src, addr = _source(mem, st, regs, as_, reg, byte, mask)
            smode = 0 if cg else as_
            dbg = 4 if as_ == 1 else (1 if as_ == 0 else 5)
            if opc <= 3:                                   # RRC, SWPB, RRA, SXT
                cyc = (1, 4, 3, 3)[smode]
                dbg = (1, 4, 3, 3)[as_]
                nsr = sr
                if opc == 0 or opc == 2:
                    res = (src >> 1) & ~msb
                    if opc == 0:
                        if sr & 1:
                            res |= msb
                    else:
                        res |= src & msb
                    nsr = sr & ~0x0107
                    if res == 0:
                        nsr |= 2
                    if res & msb:
                        nsr |= 4
                    if src & 1:
                        nsr |= 1
                elif opc == 1:
                    res = ((src & 0xFF) << 8) | ((src >> 8) & 0xFF)
                else:
                    res = src & 0xFF
                    nsr = sr & ~0x0107
                    if src & 0x80:
                        res |= 0xFF00
                        nsr |= 4
                    if res == 0:
                        nsr |= 2
                    else:
                        nsr |= 1
                regs[2] = nsr
                if as_ == 0:
                    regs[reg] = res & (0xFFFF if opc == 1 or opc == 3 else mask)
                elif as_ == 1 and reg == 3:
                    pass
                else:
                    _wr(mem, st, out, addr, res, byte and opc != 1 and opc != 3)
            elif opc == 4:                                 # PUSH
                cyc = (3, 5, 4, 4)[smode]
                dbg = 3 if as_ == 0 else (4 if as_ == 2 or (as_ == 3 and reg == 0) else 5)
                regs[1] = (regs[1] - 2) & 0xFFFF
                _wr(mem, st, out, regs[1], src, False)
            elif opc == 5:                                 # CALL
                cyc = (4, 5, 4, 5)[smode]
                dbg = 4 if as_ == 0 or as_ == 2 else 5
                regs[1] = (regs[1] - 2) & 0xFFFF
                _wr(mem, st, out, regs[1], regs[0], False)
                regs[0] = src & 0xFFFE
            elif opc == 6:                                 # RETI
                regs[2] = _rd(mem, st, regs[1], False)
                regs[1] = (regs[1] + 2) & 0xFFFF
                regs[0] = _rd(mem, st, regs[1], False)
                regs[1] = (regs[1] + 2) & 0xFFFF
                cyc = 5
                dbg = 5
            else:
                st[S_ERR] = ERR_OPCODE
                st[S_ERRPC] = ipc
                regs[0] = ipc
                return -1
        else:
            st[S_ERR] = ERR_OPCODE
            st[S_ERRPC] = ipc
            regs[0] = ipc
            return -1
        st[S_CYC] += cyc
        st[S_CYC_DBG] += dbg
        st[S_INSN] += 1
        prof[ipc] += cyc


def _load_elf(path: Path, mem: np.ndarray) -> None:
    data = path.read_bytes()
    if data[:4] != b"\x7fELF" or data[4] != 1 or data[5] != 1:
        raise IssError(f"{path}: not a little-endian 32-bit ELF file")
    phoff, = struct.unpack_from("<I", data, 0x1C)
    phentsize, phnum = struct.unpack_from("<HH", data, 0x2A)
    for i in range(phnum):
        ptype, offset, _vaddr, paddr, filesz, _memsz, _flags, _align = struct.unpack_from(
            "<8I", data, phoff + i * phentsize)
        if ptype == 1 and filesz:                               # PT_LOAD: at its load address
            if paddr + filesz > MEM:
                raise IssError(f"{path}: a segment lies outside the 64 KB address space")
            mem[paddr:paddr + filesz] = np.frombuffer(data[offset:offset + filesz], dtype=np.uint8)


@dataclass
class Counters:
    cycles: int
    cycles_mspdebug: int
    instructions: int


class Iss:
    """One MSP430 image, reset: ``run_until`` executes to the next of a set of addresses."""

    def __init__(self, elf: Union[str, Path], output_bytes: int = 1 << 22, mpy_base: int = MPY_BASE):
        self.elf = Path(elf)
        if not self.elf.is_file():
            raise IssError(f"{self.elf}: no such ELF file (build it first: make firmware)")
        self.mem = np.zeros(MEM, dtype=np.uint8)
        _load_elf(self.elf, self.mem)
        self.symbols = mspsim.read_symbols(self.elf)
        self.regs = np.zeros(16, dtype=np.int64)
        self.regs[0] = int(self.mem[0xFFFE]) | (int(self.mem[0xFFFF]) << 8)
        self.st = np.zeros(16, dtype=np.int64)
        self.st[S_MPYB] = mpy_base
        self.out = np.zeros(output_bytes, dtype=np.uint8)
        self.prof = np.zeros(MEM, dtype=np.int64)

    def address(self, where: Union[str, int]) -> int:
        if isinstance(where, int):
            return where
        try:
            return self.symbols[where].address
        except KeyError:
            raise IssError(f"{self.elf}: the ELF has no symbol '{where}'") from None

    @property
    def counters(self) -> Counters:
        return Counters(int(self.st[S_CYC]), int(self.st[S_CYC_DBG]), int(self.st[S_INSN]))

    def run_until(self, stops: Sequence[Union[str, int]], max_instructions: int = 200_000_000) -> int:
        addrs = np.array([self.address(s) for s in stops], dtype=np.int64)
        i = _run(self.mem, self.regs, self.st, self.out, addrs, self.prof, np.int64(max_instructions))
        err = int(self.st[S_ERR])
        if err == ERR_OPCODE:
            raise IssError(f"{self.elf}: instruction 0x{self._word(int(self.st[S_ERRPC])):04x} at "
                           f"0x{int(self.st[S_ERRPC]):04x} is not a classic MSP430 instruction")
        if err == ERR_LIMIT:
            raise IssError(f"{self.elf}: no stop within {max_instructions} instructions "
                           f"(PC 0x{int(self.regs[0]):04x})")
        if err == ERR_OUTPUT:
            raise IssError(f"{self.elf}: the console output exceeded {self.out.shape[0]} bytes")
        return int(i)

    def _word(self, a: int) -> int:
        return int(self.mem[a]) | (int(self.mem[a + 1]) << 8)

    def write(self, where: Union[str, int], data: bytes) -> None:
        a = self.address(where)
        self.mem[a:a + len(data)] = np.frombuffer(bytes(data), dtype=np.uint8)

    def read(self, where: Union[str, int], length: int) -> bytes:
        a = self.address(where)
        return self.mem[a:a + length].tobytes()

    @property
    def console(self) -> str:
        return self.out[:int(self.st[S_OUTLEN])].tobytes().decode("latin-1")


def profile_by_function(iss: Iss) -> List[Tuple[str, int]]:
    """Cycles spent at the instructions of each function (exclusive), largest first."""
    funcs = sorted((s.address, s.address + max(s.size, 1), s.name) for s in iss.symbols.values()
                   if s.kind in "Tt")
    nz = np.flatnonzero(iss.prof)
    totals: Dict[str, int] = {}
    starts = np.array([f[0] for f in funcs])
    for a in nz:
        k = int(np.searchsorted(starts, a, side="right")) - 1
        name = funcs[k][2] if k >= 0 and a < funcs[k][1] else f"0x{int(a):04x}"
        totals[name] = totals.get(name, 0) + int(iss.prof[a])
    return sorted(totals.items(), key=lambda kv: -kv[1])


@dataclass
class IssBenchResult:
    records: List[bytes]
    cycles: List[int]                 # per record, SLAU049 timing
    cycles_mspdebug: List[int]        # per record, mspdebug 0.22's timing
    exit_code: int
    info: List[str] = field(default_factory=list)
    profile: List[Tuple[str, int]] = field(default_factory=list)   # over the timed records


def run_bench(elf: Union[str, Path], mpy_base: int = MPY_BASE) -> IssBenchResult:
    """A bench image with the input block linked into it (as :func:`dipahrs.mspsim.run_bench`)."""
    return run_bench_blocks(elf, None, mpy_base=mpy_base)


def run_bench_blocks(elf: Union[str, Path], blocks: Optional[Sequence[bytes]],
                     profile_from_record: Optional[int] = None,
                     mpy_base: int = MPY_BASE) -> IssBenchResult:
    """A bench image over input blocks, as :func:`dipahrs.mspsim.run_bench_blocks` runs it in
    mspdebug: cycles of each record from bench_start to bench_stop, less the block's first
    (calibration) bracket; records parsed from the console. ``blocks`` None: the block linked
    into the image. With ``profile_from_record`` the flat profile covers the records from that
    index on (e.g. after the rest calibration). ``mpy_base``: where the multiplier's
    16-bit registers are (0x130 on the F1611; 0x4C0, the MPY32's compatible set, on the F5xx)."""
    iss = Iss(elf, mpy_base=mpy_base)
    slot = iss.address(mspsim.BENCH_INPUT)
    if blocks is not None:
        cap = 2 * struct.unpack("<I", iss.read("bench_input_words", 4))[0]
        for i, blk in enumerate(blocks):
            if len(blk) > cap:
                raise IssError(f"{elf}: input block {i} has {len(blk)} bytes, the slot holds {cap}")
        iss.write(slot, blocks[0])
    n_blocks = 1 if blocks is None else len(blocks)
    stops = [mspsim.BENCH_START, mspsim.BENCH_STOP, mspsim.BENCH_REFILL, mspsim.HALT_SYMBOL,
             mspsim.UNEXPECTED_ISR_SYMBOL]
    brackets: List[Tuple[int, int]] = []
    begin = None
    nblock = 0
    per_block: List[int] = []
    n_in_block = 0
    records_done = 0
    profiling = profile_from_record is None
    while True:
        k = iss.run_until(stops)
        c = iss.counters
        if k == 0:
            begin = c
            if not profiling and n_in_block > 0 and records_done == profile_from_record:
                iss.prof[:] = 0
                profiling = True
        elif k == 1:
            if begin is None:
                raise IssError(f"{elf}: bench_stop without bench_start")
            brackets.append((c.cycles - begin.cycles, c.cycles_mspdebug - begin.cycles_mspdebug))
            if n_in_block > 0:
                records_done += 1
            n_in_block += 1
            begin = None
        elif k == 2:
            per_block.append(n_in_block)
            n_in_block = 0
            nblock += 1
            if blocks is not None and nblock < n_blocks:
                iss.write(slot, blocks[nblock])
                iss.write(mspsim.BENCH_CONTINUE, b"\1\0")
            else:
                iss.write(mspsim.BENCH_CONTINUE, b"\0\0")
        elif k == 3:
            break
        else:
            raise IssError(f"{elf}: an interrupt without a handler fired")
    exit_code = struct.unpack("<h", iss.read(mspsim.EXIT_CODE_SYMBOL, 2))[0]
    records, info, errors = mspsim.parse_bench_lines(iss.console.splitlines())
    if errors or exit_code != 0:
        raise IssError(f"{elf}: the bench failed (exit code {exit_code}): " + ("; ".join(errors) or "no message"))
    cyc, dbg, j = [], [], 0
    for n in per_block:                       # drop each block's first (set-up) bracket
        blk = brackets[j:j + n]
        cyc += [b[0] - blk[0][0] for b in blk[1:]]
        dbg += [b[1] - blk[0][1] for b in blk[1:]]
        j += n
    prof = profile_by_function(iss) if profile_from_record is not None else []
    return IssBenchResult(records=records, cycles=cyc, cycles_mspdebug=dbg, exit_code=exit_code,
                          info=info, profile=prof)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m dipahrs.msp430iss ELF [--profile N]``: run a bench image with its linked
    input block; print the cycles per record (SLAU049 and mspdebug's rules) and, with
    ``--profile``, the N functions that took the most cycles."""
    import argparse
    import sys
    ap = argparse.ArgumentParser(prog="python -m dipahrs.msp430iss", description=main.__doc__)
    ap.add_argument("elf")
    ap.add_argument("--profile", type=int, default=0, metavar="N")
    args = ap.parse_args(argv)
    try:
        res = run_bench_blocks(args.elf, None, profile_from_record=0 if args.profile else None)
    except (DipahrsError, OSError) as e:
        print(f"msp430iss: {e}", file=sys.stderr)
        return 2
    c, d = np.array(res.cycles), np.array(res.cycles_mspdebug)
    print(f"records {len(res.records)}; cycles per record (SLAU049) mean {c.mean():.1f} max {c.max()}; "
          f"(mspdebug rules) mean {d.mean():.1f} max {d.max()}" if len(c) else "no records")
    for name, cyc in res.profile[:args.profile]:
        print(f"{name:32s} {cyc:12,d}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
