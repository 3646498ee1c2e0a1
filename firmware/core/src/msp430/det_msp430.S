/*
 * det_msp430.S -- the exact sum of squares of qmath.c's unit_n (dq_vec3_unit: the field's
 * unit vector in detect_distortion, the calibration's; dq_vec2_unit; dq_quat_normalize's full
 * path) on the 16x16 multiplier registers (engineer B2, round 4). The same values as the
 * portable C beside it (unit_n's int64 sum and its rounding shift), checked directly in
 * tests/test_core_det.py's MSP430 image and by the whole-filter MSP430-vs-host bit-exact tests.
 *
 * Linked through libdqrt.a (msp430.mk, engineer B2's block); called from qmath.c when DQ_DET_ASM
 * (qmath.h: clang, F1611 MPY16 at 0x0130 or the F5437A's MPY32 16-bit registers at 0x04C0, no
 * IRQ-safe build). No interrupt bracket: ISRs must not multiply (mul.h's rule).
 * Convention (clang 14): arguments R12..R15, R11..R15 caller-saved, R4..R10 callee-saved.
 */

#include "mpy16.h"

/*
 * uint32_t dq__msp430_unit_w(const int32_t *v, int32_t *w, unsigned n, unsigned s)
 *   unit_n's block normalisation and exact sum of squares in one pass (w may be v).
 *   w_i = v_i * 2^s (0 <= s <= 28; no overflow: |w_i| <= 2^29, unit_n's s makes max |w_i| in
 *   [2^28, 2^29]), stored to w[0..n-1] (a word move for s >= 16, then s mod 16 unrolled
 *   RLA/RLC steps by a computed jump); n >= 1.
 *   S = sum of w_i^2, exact (< 2^62: 64 bits, R8:R9:R10:R11 = bits 48..63, 32..47, 16..31, 0..15),
 *   from |w_i| = H*2^16 + L (H <= 2^13, unsigned): w^2 = H^2*2^32 + 2*H*L*2^16 + L^2, three
 *   unsigned MPY products (2*H*L < 2^30: added twice).
 *   Returns S >= 2^58: floor((S + 2^29) / 2^30) | 2^31 (k = 29),
 *           else:      floor((S + 2^27) / 2^28)         (k = 28),
 *   the rounded value in bits 0..30 (< 2^31 for S < 2^61).
 */
    .section .text.dq__msp430_unit_w, "ax", @progbits
    .global dq__msp430_unit_w
    .type   dq__msp430_unit_w, @function
dq__msp430_unit_w:
    PUSH_REGS r4, r5, r6, r7, r8, r9, r10
    clr     r4                      /* word move flag */
    cmp     #16, r15
    jlo     1f
    sub     #16, r15
    mov     #1, r4
1:  mov     #15, r7                 /* jump offset 4 * (15 - (s mod 16)) */
    sub     r15, r7
    rla     r7
    rla     r7
    clr     r8
    clr     r9
    clr     r10
    clr     r11
.Luw_loop:
    mov     @r12+, r5               /* lo */
    mov     @r12+, r6               /* hi */
    tst     r4
    jz      2f
    mov     r5, r6
    clr     r5
2:  add     r7, r0                  /* the last (s mod 16) steps of fifteen (4 bytes each) */
    SHL32   r5, r6, 15
    mov     r5, 0(r13)
    mov     r6, 2(r13)
    add     #4, r13
    ABS32   r5, r6                  /* |w| */
    MULT    MPY, r5, r5             /* L^2 at bit 0 */
    RES_ADD r11, r10, r9, r8
    MULT    MPY, r6, r5             /* 2*H*L at bit 16 */
    RES_ADD r10, r9, r8
    RES_ADD r10, r9, r8
    MULT    MPY, r6, r6             /* H^2 at bit 32 */
    RES_ADD r9, r8
    dec     r14
    jnz     .Luw_loop
    /* R8:R9:R10 = bits 16..63 of S -> R12:R13 = the rounded value (k flag in bit 31) */
    cmp     #0x0400, r8             /* S >= 2^58 ? */
    jlo     3f
    add     #0x2000, r10            /* + 2^29 */
    adc     r9
    adc     r8
    SHL48   r10, r9, r8, 2          /* bits 30..61 = (R8:R9:R10 << 2) >> 16 */
    bis     #0x8000, r8
    jmp     4f
3:  add     #0x0800, r10            /* + 2^27 */
    adc     r9
    adc     r8
    SHL48   r10, r9, r8, 4          /* bits 28..59 = (R8:R9:R10 << 4) >> 16 */
4:  mov     r9, r12
    mov     r8, r13
    POP_REGS r10, r9, r8, r7, r6, r5, r4
    ret
    .size   dq__msp430_unit_w, .-dq__msp430_unit_w

/*
 * uint32_t dq__msp430_rest_d2(const int32_t g[3], const int32_t b[3], uint32_t rg)
 *   track_bias's rest statistic (filter.c, DQ_DET_ASM): d_i = g_i - b_i (|d_i| < 2^30, modulo
 *   2^32 as the C), a_i = |d_i|; the first a_i >= rg returns 0xFFFFFFFF (not at rest; rg <= 2^23
 *   by the settings). Else, a = h*2^16 + l (h < 2^7): the sum over i of
 *   floor((l^2 + 2^15) / 2^16) + 2*h*l + h^2*2^16 (= floor(((128 a)^2 + 2^29) / 2^30), each term
 *   < 2^30, the sum < 2^32 - 1), unsigned MPY products (the two with h skipped for h = 0).
 */
    .section .text.dq__msp430_rest_d2, "ax", @progbits
    .global dq__msp430_rest_d2
    .type   dq__msp430_rest_d2, @function
dq__msp430_rest_d2:
    PUSH_REGS r5, r6, r8, r9, r10
    clr     r8                      /* d2 (lo) */
    clr     r9                      /* d2 (hi) */
    mov     #3, r5
1:  mov     @r12+, r10              /* d = g - b */
    mov     @r12+, r11
    sub     @r13+, r10
    subc    @r13+, r11
    ABS32   r10, r11                /* a = |d| */
    cmp     r15, r11                /* a >= rg: not at rest */
    jlo     3f
    jne     5f
    cmp     r14, r10
    jhs     5f
3:  MULT    MPY, r10, r10           /* floor((l^2 + 2^15) / 2^16) */
    mov     &RESLO, r6
    add     #0x8000, r6             /* the rounding's carry (MOV keeps the flags) */
    mov     &RESHI, r6
    adc     r6
    add     r6, r8
    adc     r9
    tst     r11
    jz      4f
    MULT    MPY, r11, r10           /* 2*h*l */
    RES_ADD r8, r9
    RES_ADD r8, r9
    MULT    MPY, r11, r11           /* h^2 * 2^16 */
    add     &RESLO, r9
4:  dec     r5
    jnz     1b
    mov     r8, r12
    mov     r9, r13
    jmp     6f
5:  mov     #-1, r12
    mov     #-1, r13
6:  POP_REGS r10, r9, r8, r6, r5
    ret
    .size   dq__msp430_rest_d2, .-dq__msp430_rest_d2
