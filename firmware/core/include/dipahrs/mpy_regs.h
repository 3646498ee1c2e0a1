/*
 * mpy_regs.h -- the one definition of the MSP430 hardware multiplier's register layout.
 *
 * Preprocessor-only (plain integer #defines: no casts, no C types, no U suffixes), so that
 * C and assembly share it:
 *   - C: dipahrs/mul.h (the MPY16 / MPY32 inline primitives, DQ__MPY ... DQ__SUMEXT) and the
 *     run-time library's firmware/ports/msp430/src/mspabi_hw.c add their volatile casts;
 *   - assembly: firmware/core/src/msp430/mpy16.h (included by every .S kernel) maps the
 *     short names MPY ... SUMEXT onto DQ_MPY_ADDR(DQ_ASM_MPY_BASE, ...);
 *   - inline asm strings: DQ_MPY_STR(DQ_MPY_OFS_RESLO) is "0xA", e.g. for an
 *     indexed operand "0xA(%[base])" off a register that holds the base.
 *
 * Layout (SLAU049 ch. 7, MSP430x1xx family user's guide, the 16x16 MPY; SLAU208 ch. 27,
 * MSP430x5xx: the MPY32 block keeps the same 16-bit-compatible registers at the same
 * offsets from its own base -- its 32-bit registers, from offset 0x10 on, are not used here):
 *
 *   offset  register  function
 *   0x0     MPY       operand 1, unsigned multiply
 *   0x2     MPYS      operand 1, signed multiply
 *   0x4     MAC       operand 1, unsigned multiply-accumulate
 *   0x6     MACS      operand 1, signed multiply-accumulate
 *   0x8     OP2       operand 2; writing it starts the operation
 *   0xA     RESLO     result / accumulator, low word
 *   0xC     RESHI     result / accumulator, high word
 *   0xE     SUMEXT    sum extension: carry (MAC) or sign (MPYS, MACS) of the last operation
 *
 * Bases: DQ_MPY16_BASE 0x0130 (MSP430x1xx MPY, the F1611), DQ_MPY32_BASE 0x04C0 (MSP430F5xx
 * MPY32, the F5437A; its reset state MPYSAT = MPYFRAC = 0 is assumed by every user).
 * The build may still place the registers elsewhere (mul.h's DIPAHRS_MUL_MPY_BASE,
 * mspabi_hw.c's DQ_RT_MPY_BASE, the kernels' DQ_ASM_MPY_BASE; the tests run the MPY32 code
 * at 0x0130 on mspdebug's simulated F1xx multiplier); the offsets are fixed.
 */
#ifndef DIPAHRS_MPY_REGS_H
#define DIPAHRS_MPY_REGS_H

#define DQ_MPY16_BASE 0x0130
#define DQ_MPY32_BASE 0x04C0

#define DQ_MPY_OFS_MPY    0x0
#define DQ_MPY_OFS_MPYS   0x2
#define DQ_MPY_OFS_MAC    0x4
#define DQ_MPY_OFS_MACS   0x6
#define DQ_MPY_OFS_OP2    0x8
#define DQ_MPY_OFS_RESLO  0xA
#define DQ_MPY_OFS_RESHI  0xC
#define DQ_MPY_OFS_SUMEXT 0xE

/* The address of register REG (MPY, MPYS, MAC, MACS, OP2, RESLO, RESHI or SUMEXT) of the
 * multiplier at BASE: an integer constant expression, usable in C and in assembly. */
#define DQ_MPY_ADDR(base, reg) ((base) + DQ_MPY_OFS_##reg)

/* A macro's expansion as a string literal, for inline asm: DQ_MPY_STR(DQ_MPY_OFS_OP2) is "0x8";
 * DQ_MPY_OFS_STR(OP2) is the same, e.g. "mov %[t], " DQ_MPY_OFS_STR(OP2) "(%[b])" with %[b]
 * a register holding the base (an indexed operand). */
#define DQ_MPY_STR(x) DQ_MPY_STR_(x)
#define DQ_MPY_STR_(x) #x
#define DQ_MPY_OFS_STR(reg) DQ_MPY_STR(DQ_MPY_OFS_##reg)

#endif /* DIPAHRS_MPY_REGS_H */
