/*
 * mpy16.h -- the multiplier's register names and the shared macros of the MSP430 assembly
 * kernels in firmware/core/src/msp430 (the .S files; included by the C preprocessor that clang
 * runs on .S files).
 *
 * MPY, MPYS, MAC, MACS, OP2, RESLO, RESHI, SUMEXT: the 16-bit multiplier registers at
 * DQ_ASM_MPY_BASE -- DQ_MPY16_BASE (0x0130) on the F1611's MPY16, DQ_MPY32_BASE (0x04C0) on the
 * F5xx MPY32, whose 16-bit-compatible registers keep the same offsets (msp430.mk passes
 * -DDQ_ASM_MPY_BASE per MCU). The layout itself -- offsets, bases, what each register does --
 * is defined once, in firmware/core/include/dipahrs/mpy_regs.h, which mul.h's C primitives and
 * the run-time library's mspabi_hw.c use too.
 *
 * SAVE_R4_R10 / RESTORE_R4_R10: the callee-saved registers of the clang 14 MSP430 convention
 * (arguments R12..R15, R11..R15 caller-saved, R4..R10 callee-saved), pushed R10 first;
 * PUSH_REGS / POP_REGS for a subset. SHL32, SHL48, SHL64, SAR32, NEG32, ABS32, SEXT32: the
 * multi-word shifts and sign operations the kernels repeat, unrolled; MULT, RES_ADD, RES_SUB:
 * one multiplier operation and the accumulation of its result; MUL32_COL1 / MUL32_COL2: the
 * first two columns of a 32x32-bit product (below). Every macro
 * expands to exactly the instructions it replaces: the kernels' object code is the same
 * (scripts/check_same_code.py).
 */
#ifndef DQ_MSP430_MPY16_H
#define DQ_MSP430_MPY16_H

#include "dipahrs/mpy_regs.h"

#ifndef DQ_ASM_MPY_BASE
#define DQ_ASM_MPY_BASE DQ_MPY16_BASE
#endif
#define MPY    DQ_MPY_ADDR(DQ_ASM_MPY_BASE, MPY)
#define MPYS   DQ_MPY_ADDR(DQ_ASM_MPY_BASE, MPYS)
#define MAC    DQ_MPY_ADDR(DQ_ASM_MPY_BASE, MAC)
#define MACS   DQ_MPY_ADDR(DQ_ASM_MPY_BASE, MACS)
#define OP2    DQ_MPY_ADDR(DQ_ASM_MPY_BASE, OP2)
#define RESLO  DQ_MPY_ADDR(DQ_ASM_MPY_BASE, RESLO)
#define RESHI  DQ_MPY_ADDR(DQ_ASM_MPY_BASE, RESHI)
#define SUMEXT DQ_MPY_ADDR(DQ_ASM_MPY_BASE, SUMEXT)

/* ---- register save/restore ------------------------------------------------------------ */

/* PUSH_REGS / POP_REGS: one PUSH / POP per register, in the order given (a callee-saved
 * subset: PUSH_REGS r10, r9, r8 ... POP_REGS r8, r9, r10) */
    .macro PUSH_REGS regs:vararg
    .irp    reg, \regs
    push    \reg
    .endr
    .endm

    .macro POP_REGS regs:vararg
    .irp    reg, \regs
    pop     \reg
    .endr
    .endm

    .macro SAVE_R4_R10
    PUSH_REGS r10, r9, r8, r7, r6, r5, r4
    .endm

    .macro RESTORE_R4_R10
    POP_REGS r4, r5, r6, r7, r8, r9, r10
    .endm

/* ---- multi-word arithmetic, unrolled (the same instructions as written out) ------------------
 * Words are named least significant first (lo, hi / w0, w1, ...); n is a count >= 0 (.rept).
 *   SHL32 lo, hi, n      hi:lo <<= n           n x (RLA lo, RLC hi)           2 words/cycles per bit
 *   SHL48 w0, w1, w2, n  w2:w1:w0 <<= n        n x (RLA w0, RLC w1, RLC w2)   3 per bit
 *   SHL64 w0..w3, n      w3:w2:w1:w0 <<= n     n x (RLA, RLC, RLC, RLC)       4 per bit
 *   SAR32 lo, hi, n      hi:lo >>= n, arithmetic (floor): n x (RRA hi, RRC lo)   2 per bit
 *   NEG32 lo, hi         hi:lo = -hi:lo mod 2^32 (INV lo, INV hi, INC lo, ADC hi): 4 words/cycles
 *   ABS32 lo, hi         hi:lo = |hi:lo| (NEG32 when hi < 0; 2^31 stays 0x80000000 = 2^31
 *                        unsigned): TST, JGE over the NEG32
 *   SEXT32 hi, ext       ext = the sign word of hi (0 or 0xFFFF): CLR, TST, JGE, MOV #-1
 * (the last two branch to a label of their own, .Ldq_*\@: no numeric local label is used, so
 * they can sit between a caller's "jmp 1f" and its "1:")
 */
    .macro SHL32 lo, hi, n=1
    .rept   \n
    rla     \lo
    rlc     \hi
    .endr
    .endm

    .macro SHL48 w0, w1, w2, n=1
    .rept   \n
    rla     \w0
    rlc     \w1
    rlc     \w2
    .endr
    .endm

    .macro SHL64 w0, w1, w2, w3, n=1
    .rept   \n
    rla     \w0
    rlc     \w1
    rlc     \w2
    rlc     \w3
    .endr
    .endm

    .macro SAR32 lo, hi, n=1
    .rept   \n
    rra     \hi
    rrc     \lo
    .endr
    .endm

    .macro NEG32 lo, hi
    inv     \lo
    inv     \hi
    inc     \lo
    adc     \hi
    .endm

    .macro ABS32 lo, hi
    tst     \hi
    jge     .Ldq_abs\@
    NEG32   \lo, \hi
.Ldq_abs\@:
    .endm

    .macro SEXT32 hi, ext
    clr     \ext
    tst     \hi
    jge     .Ldq_sext\@
    mov     #-1, \ext
.Ldq_sext\@:
    .endm

/* ---- the multiplier ------------------------------------------------------------------------
 *   MULT reg, a, b         MOV a, &reg; MOV b, &OP2: one operation (reg = MPY, MPYS, MAC or
 *                          MACS; a, b any source operands), the result in RESLO/RESHI
 *   RES_ADD lo, hi[, c...] ADD &RESLO, lo; ADDC &RESHI, hi; then ADC of each c (the carry
 *                          into the higher words): the 32-bit result added at word lo
 *   RES_SUB lo, hi[, c...] the same with SUB, SUBC, SBC
 */
    .macro MULT reg, a, b
    mov     \a, &\reg
    mov     \b, &OP2
    .endm

    .macro RES_ADD lo, hi, carry:vararg
    add     &RESLO, \lo
    addc    &RESHI, \hi
    .ifnb   \carry
    .irp    c, \carry
    adc     \c
    .endr
    .endif
    .endm

    .macro RES_SUB lo, hi, borrow:vararg
    sub     &RESLO, \lo
    subc    &RESHI, \hi
    .ifnb   \borrow
    .irp    c, \borrow
    sbc     \c
    .endr
    .endif
    .endm

/* The column scheme of a 32x32-bit product a*b (a = ah:al, b = bh:bl, 16-bit words; the
 * unsigned partial products, callers add the sign corrections):
 *   MUL32_COL1 al, ah, bl, bh[, w0]  RES = hi(al*bl) + al*bh + ah*bl, SUMEXT = the carry of the
 *                                    last MAC (bits 16..47 of the product less its column 2);
 *                                    w0 = lo(al*bl) = bits 0..15 when given
 *   MUL32_COL2 [w1]                  w1 = RESLO = bits 16..31 when given; RES = RESHI +
 *                                    SUMEXT * 2^16: the carry word, ready for the corrections
 *                                    and the last MAC (ah*bh) of column 2
 */
    .macro MUL32_COL1 al, ah, bl, bh, w0
    MULT    MPY, \al, \bl
    .ifnb   \w0
    mov     &RESLO, \w0
    .endif
    mov     &RESHI, &RESLO
    mov     #0, &RESHI
    MULT    MAC, \al, \bh
    MULT    MAC, \ah, \bl
    .endm

    .macro MUL32_COL2 w1
    .ifnb   \w1
    mov     &RESLO, \w1
    .endif
    mov     &RESHI, &RESLO
    mov     &SUMEXT, &RESHI
    .endm

/* ---- appended (wip/pftidy): the remaining unrolled runs of pf_msp430.S ------------------------
 *   SHR32 lo, hi, n       hi:lo >>= n, logical: n x (CLRC, RRC hi, RRC lo)     3 per bit
 *   SAR48 w0, w1, w2, n   w2:w1:w0 >>= n, arithmetic: n x (RRA w2, RRC w1, RRC w0)
 *   SAR16 r, n            r >>= n, arithmetic: n x RRA r
 *   SIGNW r               r = 0xFFFF if bit 15 of r was set, else 0 (RLA, SUBC, INV)
 *   CLR_REGS r...         one CLR per register, in the order given
 *   RES_MOV lo, hi        MOV &RESLO, lo; MOV &RESHI, hi: the 32-bit result out
 */
    .macro SHR32 lo, hi, n=1
    .rept   \n
    clrc
    rrc     \hi
    rrc     \lo
    .endr
    .endm

    .macro SAR48 w0, w1, w2, n=1
    .rept   \n
    rra     \w2
    rrc     \w1
    rrc     \w0
    .endr
    .endm

    .macro SAR16 r, n=1
    .rept   \n
    rra     \r
    .endr
    .endm

    .macro SIGNW r
    rla     \r
    subc    \r, \r
    inv     \r
    .endm

    .macro CLR_REGS regs:vararg
    .irp    reg, \regs
    clr     \reg
    .endr
    .endm

    .macro RES_MOV lo, hi
    mov     &RESLO, \lo
    mov     &RESHI, \hi
    .endm

#endif /* DQ_MSP430_MPY16_H */
