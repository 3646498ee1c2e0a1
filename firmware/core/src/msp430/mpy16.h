/*
 * mpy16.h -- the one definition of the 16x16 hardware multiplier's register file for the
 * MSP430 assembly kernels in firmware/core/src/msp430 (the .S files; included by the C preprocessor
 * that clang runs on .S files).
 *
 * DQ_ASM_MPY_BASE: where the 16-bit multiplier registers are -- 0x0130 on the F1611's MPY16,
 * 0x04C0 on the F5xx MPY32, whose 16-bit-compatible registers keep the same offsets
 * (msp430.mk passes -DDQ_ASM_MPY_BASE per MCU). Offsets from SLAU049 ch. 7 (MSP430x1xx
 * user's guide): MPY (unsigned multiply), MPYS (signed), MAC (unsigned multiply-accumulate),
 * MACS (signed), OP2 (second operand, starts the operation), RESLO/RESHI (the 32-bit result
 * or accumulator), SUMEXT (carry / sign extension of the last operation).
 * mul.h's MPY16 C path and the run-time library's mspabi_hw.c use the same layout.
 *
 * SAVE_R4_R10 / RESTORE_R4_R10: the callee-saved registers of the clang 14 MSP430 convention
 * (arguments R12..R15, R11..R15 caller-saved, R4..R10 callee-saved), pushed R10 first.
 */
#ifndef DQ_MSP430_MPY16_H
#define DQ_MSP430_MPY16_H

#ifndef DQ_ASM_MPY_BASE
#define DQ_ASM_MPY_BASE 0x0130
#endif
#define MPY    (DQ_ASM_MPY_BASE + 0x0)
#define MPYS   (DQ_ASM_MPY_BASE + 0x2)
#define MAC    (DQ_ASM_MPY_BASE + 0x4)
#define MACS   (DQ_ASM_MPY_BASE + 0x6)
#define OP2    (DQ_ASM_MPY_BASE + 0x8)
#define RESLO  (DQ_ASM_MPY_BASE + 0xA)
#define RESHI  (DQ_ASM_MPY_BASE + 0xC)
#define SUMEXT (DQ_ASM_MPY_BASE + 0xE)

    .macro SAVE_R4_R10
    push    r10
    push    r9
    push    r8
    push    r7
    push    r6
    push    r5
    push    r4
    .endm

    .macro RESTORE_R4_R10
    pop     r4
    pop     r5
    pop     r6
    pop     r7
    pop     r8
    pop     r9
    pop     r10
    .endm

#endif /* DQ_MSP430_MPY16_H */
