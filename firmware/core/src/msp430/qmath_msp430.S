/*
 * qmath_msp430.S -- the Q30 sum of products, the Q30 product and the four sums of a
 * quaternion product in MSP430 assembly on the 16x16 hardware multiplier (MPY16 register
 * file; SLAU049 ch. 7). Bit-identical to the portable C of mul.h / qmath.c (dq_sum_q30,
 * dq_mul_s32_s32_q30, quat_sums): the same exact integer results,
 * checked against the Python models (tests/test_msp430_mul.py, tests/test_msp430_asm.py)
 * and by the whole-filter MSP430-vs-host bit-exact tests.
 *
 * Linked into the MSP430 images through libdqrt.a (firmware/ports/msp430/msp430.mk) and
 * called by mul.h when DIPAHRS_MUL_IMPL == DIPAHRS_MUL_MSP430_MPY16 (clang, multiplier at
 * 0x0130, DIPAHRS_MUL_IRQ_SAFE == 0: these routines do not disable interrupts, so
 * ISRs must not multiply -- mul.h's rule). DQ_ASM_MPY_BASE sets the register file's base
 * (default 0x0130; the MPY32's 16-bit-compatible registers sit at the same offsets).
 *
 * Calling convention (clang 14 / MSP430 EABI): arguments R12..R15, 32-bit result R12 (low)
 * : R13 (high); R11..R15 caller-saved, R4..R10 callee-saved (pushed/popped here).
 * Results are always read with absolute addressing (&RESLO etc.), allowed right after the
 * OP2 write.
 *
 * The 64-bit signed product of a = ah:al and b = bh:bl (ah, bh signed, al, bl unsigned) is
 * the unsigned product minus (ah < 0 ? b : 0) * 2^32 minus (bh < 0 ? a : 0) * 2^32, and its
 * bits 16..63 (floor(p / 2^16)) are
 *     hi(al*bl) + (al*bh + ah*bl) * 2^16 + ah*bh * 2^32 - corrections * 2^16
 * (bits 0..15 of p are exactly lo(al*bl), nothing else reaches them). Every partial
 * product is added straight into the accumulator words with ADD/ADDC chains. The sum's
 * accumulator is exact beyond 64 bits, so there the corrections use the unsigned a and b
 * (a_u = a + 2^32 [a < 0]) and add back 2^64 when both are negative:
 *     a*b = a_u*b_u - 2^32 b_u [a < 0] - 2^32 a_u [b < 0] + 2^64 [a < 0][b < 0].
 * The product routine works modulo 2^64 (its result fits), where that last term vanishes.
 */

#include "mpy16.h"

/*
 * The term bodies: y (R10:R9:R8:R7) += / -= floor(a_i*b_i / 2^16) with R12 -> a_i,
 * R13 -> b_i, R15 = ah, R11 = bh already loaded. Local labels 1, 2 only.
 */
    .macro TERM_ADD
    MULT    MPY, @r12, @r13         /* al * bl: its high word at y0 */
    add     &RESHI, r7
    adc     r8
    adc     r9
    adc     r10
    MULT    MPY, @r12, r11          /* al * bh + ah * bl (SUMEXT = carry) at y0 */
    MULT    MAC, r15, @r13
    add     &RESLO, r7
    addc    &RESHI, r8
    addc    &SUMEXT, r9
    adc     r10
    MULT    MPY, r15, r11           /* ah * bh at y1 */
    RES_ADD r8, r9, r10
    tst     r15                     /* ah < 0: - b at y1 */
    jge     1f
    sub     @r13, r8
    subc    r11, r9
    sbc     r10
1:  tst     r11                     /* bh < 0: - a at y1 */
    jge     2f
    sub     @r12, r8
    subc    r15, r9
    sbc     r10
    tst     r15                     /* both < 0: + 2^48 (the unsigned a's 2^32 * b's 2^32) */
    jge     2f
    inc     r10
2:
    .endm

    .macro TERM_SUB
    MULT    MPY, @r12, @r13
    sub     &RESHI, r7
    sbc     r8
    sbc     r9
    sbc     r10
    MULT    MPY, @r12, r11
    MULT    MAC, r15, @r13
    sub     &RESLO, r7
    subc    &RESHI, r8
    subc    &SUMEXT, r9
    sbc     r10
    MULT    MPY, r15, r11
    RES_SUB r8, r9, r10
    tst     r15                     /* ah < 0: + b at y1 */
    jge     1f
    add     @r13, r8
    addc    r11, r9
    adc     r10
1:  tst     r11                     /* bh < 0: + a at y1 */
    jge     2f
    add     @r12, r8
    addc    r15, r9
    adc     r10
    tst     r15                     /* both < 0: - 2^48 */
    jge     2f
    dec     r10
2:
    .endm

/* result = bits 14..45 of Y into R13:R12, saturated: it fits iff bits 45..63 agree.
 * Local labels 3..8 only. */
    .macro SUM_FINISH
    tst     r10
    jnz     3f
    cmp     #0x2000, r9
    jhs     5f
4:  SHL48   r7, r8, r9, 2
    mov     r8, r12
    mov     r9, r13
    jmp     7f
3:  cmp     #-1, r10
    jne     6f
    cmp     #0xE000, r9
    jhs     4b
8:  clr     r12
    mov     #0x8000, r13
    jmp     7f
6:  tst     r10
    jn      8b
5:  mov     #-1, r12
    mov     #0x7FFF, r13
7:
    .endm

/*
 * int32_t dq__msp430_sum_q30(const int32_t *a, const int32_t *b, unsigned ctl)
 *   R12 = a, R13 = b, R14 = ctl = neg | (1 << n), 1 <= n <= 14 (bit i of neg, i < n:
 *   term i is subtracted). Result: Y = 2^13 + sum_i (+-) floor(a_i*b_i / 2^16) (exact,
 *   64-bit accumulator y3:y2:y1:y0 = R10:R9:R8:R7), then floor(Y / 2^14) saturated to
 *   int32 -- round half up of the exact sum of the Q30 products, one rounding, as the C.
 *   Registers: R15 = ah, R11 = bh of the current term.
 */
    .section .text.dq__msp430_sum_q30, "ax", @progbits
    .global dq__msp430_sum_q30
    .type dq__msp430_sum_q30, @function
dq__msp430_sum_q30:
    PUSH_REGS r10, r9, r8, r7
    mov     #0x2000, r7             /* y = 2^13 */
    clr     r8
    clr     r9
    clr     r10
.Lsum_next:
    mov     2(r12), r15             /* ah */
    mov     2(r13), r11             /* bh */
    rra     r14                     /* C = neg bit of this term */
    jc      .Lsum_sub
    TERM_ADD
    add     #4, r12
    add     #4, r13
    cmp     #1, r14
    jne     .Lsum_next
    jmp     .Lsum_fin
.Lsum_sub:
    TERM_SUB
    add     #4, r12
    add     #4, r13
    cmp     #1, r14
    jne     .Lsum_next
.Lsum_fin:
    SUM_FINISH
    POP_REGS r7, r8, r9, r10
    ret
    .size dq__msp430_sum_q30, . - dq__msp430_sum_q30

/*
 * void dq__msp430_quat_sums(const int32_t a[4], const int32_t b[4], const uint8_t neg[4],
 *                           int32_t out[4])
 *   out[k] = dq_sum_q30(a, (b[0^k], b[1^k], b[2^k], b[3^k]), 4, neg[k]) for k = 0..3 (the
 *   quaternion products of qmath.c's quat_sums); out may alias a or b (the four results
 *   are kept on the stack and stored at the end). b's permuted order is walked with a
 *   start offset and two alternating pointer steps per k (.Lqtab): R6 = step, R5 = step1 ^
 *   step2. Stack: 0 a, 2 b, 4 neg pointer, 6 result pointer, 8 out, 10..25 the results.
 */
    .section .rodata.dq__msp430_quat_tab, "a", @progbits
    .p2align 1
.Lqtab:
    .word   0, 4, 0                 /* k = 0: b0 b1 b2 b3 */
    .word   4, -4, 0xFFF0           /* k = 1: b1 b0 b3 b2: -4 +12 -4 */
    .word   8, 4, 0xFFF0            /* k = 2: b2 b3 b0 b1: +4 -12 +4 */
    .word   12, -4, 0               /* k = 3: b3 b2 b1 b0 */
.Lqtab_end:

    .section .text.dq__msp430_quat_sums, "ax", @progbits
    .global dq__msp430_quat_sums
    .type dq__msp430_quat_sums, @function
dq__msp430_quat_sums:
    SAVE_R4_R10
    sub     #16, r1                 /* the four results */
    push    r15                     /* out */
    mov     r1, r4
    add     #2, r4
    push    r4                      /* result pointer */
    push    r14                     /* neg */
    push    r13                     /* b */
    push    r12                     /* a */
    mov     #.Lqtab, r4
.Lq_next:
    mov     @r1, r12
    mov     2(r1), r13
    add     @r4+, r13               /* b + 4 (0 ^ k) */
    mov     @r4+, r6
    mov     @r4+, r5
    mov     4(r1), r14
    mov.b   @r14, r14
    inc     4(r1)
    and     #15, r14
    bis     #16, r14                /* ctl = neg[k] | (1 << 4) */
    mov     #0x2000, r7
    clr     r8
    clr     r9
    clr     r10
.Lq_term:
    mov     2(r12), r15
    mov     2(r13), r11
    rra     r14
    jc      .Lq_sub
    TERM_ADD
    add     #4, r12
    add     r6, r13
    xor     r5, r6
    cmp     #1, r14
    jne     .Lq_term
    jmp     .Lq_fin
.Lq_sub:
    TERM_SUB
    add     #4, r12
    add     r6, r13
    xor     r5, r6
    cmp     #1, r14
    jne     .Lq_term
.Lq_fin:
    SUM_FINISH
    mov     6(r1), r15
    mov     r12, 0(r15)
    mov     r13, 2(r15)
    add     #4, 6(r1)
    cmp     #.Lqtab_end, r4
    jne     .Lq_next
    mov     8(r1), r15              /* out[] = the results */
    .irp    k, 0, 2, 4, 6, 8, 10, 12, 14
    mov     10+\k(r1), \k(r15)
    .endr
    add     #26, r1
    RESTORE_R4_R10
    ret
    .size dq__msp430_quat_sums, . - dq__msp430_quat_sums

/*
 * int32_t dq__msp430_mul_q30(int32_t a, int32_t b)
 *   a = R13:R12, b = R15:R14. floor((a*b + 2^29) / 2^30) saturated to int32 (round half
 *   up; only a*b >= 2^61 - 2^29 or < -2^61 - 2^29 saturates), as dq_mul_s32_s32_q30.
 *   The corrections are subtracted from the multiplier's accumulator before the last MAC,
 *   so only one extra register (R11, caller-saved) holds bits 16..31 of the product.
 */
    .section .text.dq__msp430_mul_q30, "ax", @progbits
    .global dq__msp430_mul_q30
    .type dq__msp430_mul_q30, @function
dq__msp430_mul_q30:
    MUL32_COL1 r12, r13, r14, r15   /* hi(al * bl) + al * bh + ah * bl (SUMEXT = carry) */
    MUL32_COL2 r11                  /* w1 = bits 16..31; column 2: carry word + SUMEXT * 2^16 ... */
    tst     r13                     /* ... - (ah < 0 ? b : 0) ... */
    jge     1f
    sub     r14, &RESLO
    subc    r15, &RESHI
1:  tst     r15                     /* ... - (bh < 0 ? a : 0) (mod 2^32) ... */
    jge     2f
    sub     r12, &RESLO
    subc    r13, &RESHI
2:  MULT    MAC, r13, r15           /* ... + ah * bh = w3:w2 */
    mov     &RESLO, r12
    mov     &RESHI, r13
    add     #0x2000, r11            /* Y = p + 2^29 */
    adc     r12
    adc     r13
    cmp     #0x2000, r13            /* result = bits 30..61 of Y; fits iff bits 61..63 agree */
    jge     .Lmul_max
    cmp     #0xE000, r13
    jl      .Lmul_min
    SHL48   r11, r12, r13, 2
    ret
.Lmul_max:
    mov     #-1, r12
    mov     #0x7FFF, r13
    ret
.Lmul_min:
    clr     r12
    mov     #0x8000, r13
    ret
    .size dq__msp430_mul_q30, . - dq__msp430_mul_q30
