/*
 * in_msp430.S -- the input side of the update (engineer D, round 3) in MSP430 assembly on the
 * 16x16 hardware multiplier (MPY16 register file): the sensor calibration of calib.c and the
 * exact-state low-pass of filter.c. The same exact integer results as the portable C beside
 * them (calib_apply, lowpass), checked against the Python models of dipahrs.fixedpoint
 * (calib_apply_model, lowpass3) in an MSP430 test image (tests/test_core_calib.py) and by the
 * whole-filter MSP430-vs-host bit-exact tests.
 *
 * Selected like qmath_msp430.S (mul.h's DIPAHRS_MUL_ASM: F1611, MPY16 at 0x0130, clang,
 * DIPAHRS_MUL_IRQ_SAFE == 0: no interrupt bracket, ISRs must not multiply). Linked through
 * libdqrt.a (firmware/ports/msp430/msp430.mk). Calling convention (clang 14): arguments
 * R12..R15, R11..R15 caller-saved, R4..R10 callee-saved (pushed/popped here).
 */

#include "mpy16.h"

/*
 * void dq__msp430_calib3(const dipahrs_sensor_cal_t *c, const int16_t counts[3], int32_t out[3])
 *   c: int16 mh[9] at 0, int16 ml[9] at 18, int32 b[3] at 36, int8 shift at 48 (calib.c
 *   checks the offsets at compile time); m_ij = mh_ij * 2^14 + ml_ij, ml in [0, 2^14),
 *   |mh| <= 2^14 (calib_set_sensor: |m| < 2^28). Per row i:
 *     A = sum_j mh_ij c_j, B = sum_j ml_ij c_j        (MPYS + 2 MACS each; |A|, |B| < 3*2^29)
 *     R = floor((A + floor((B + 2^14) / 2^14)) / 2)   (= round half up of sum m c / 2^15)
 *     out_i = clamp(dq_shift32(R - b_i, shift), +-(2^29 - 1))
 *   Left shift (shift > 0): one bit at a time, saturating as soon as |v| >= 2^29 (then
 *   |v * 2^s| >= 2^30: dq_asl32_sat's value and the clamp agree); right shift n = -shift:
 *   y = floor(v / 2^(n-1)), out = floor(y / 2) + (y & 1) (dq_rshr32).
 *   Registers: R4..R6 = c_0..c_2, R7 = shift, R9:R8 = A / the value, R11:R10 = B, R12 -> mh
 *   of the row, R15 -> b_i, R14 -> out_i, R13 temporary; the end of b on the stack.
 */
    .section .text.dq__msp430_calib3, "ax", @progbits
    .global dq__msp430_calib3
    .type dq__msp430_calib3, @function
dq__msp430_calib3:
    SAVE_R4_R10
    mov     @r13+, r4
    mov     @r13+, r5
    mov     @r13, r6
    mov.b   48(r12), r7
    sxt     r7
    mov     r12, r15
    add     #36, r15                /* -> b[0] */
    mov     r12, r13
    add     #48, r13
    push    r13                     /* end of b */
.Lcal_row:
    MULT    MPYS, 0(r12), r4        /* A = sum mh c */
    MULT    MACS, 2(r12), r5
    MULT    MACS, 4(r12), r6
    mov     &RESLO, r8
    mov     &RESHI, r9
    MULT    MPYS, 18(r12), r4       /* B = sum ml c */
    MULT    MACS, 20(r12), r5
    MULT    MACS, 22(r12), r6
    mov     &RESLO, r10
    mov     &RESHI, r11
    add     #6, r12
    add     #0x4000, r10            /* B + 2^14 (fits: |B| < 3*2^29) */
    adc     r11
    SEXT32  r11, r13                /* r13:r11 = floor((B + 2^14) / 2^14): the 48-bit */
    SHL48   r10, r11, r13, 2        /* sign-extended value shifted left by 2, top words */
    add     r11, r8                 /* A + ... */
    addc    r13, r9
    rra     r9                      /* floor(/ 2) */
    rrc     r8
    sub     @r15+, r8               /* - b_i */
    subc    @r15+, r9
    tst     r7
    jz      .Lcal_clamp
    jl      .Lcal_right
    mov     r7, r13                 /* left shift by r13 >= 1, saturating */
.Lcal_left:
    cmp     #0x2000, r9             /* v >= 2^29: +VEC_LIMIT */
    jge     .Lcal_pos
    cmp     #0xE000, r9             /* v < -2^29: -VEC_LIMIT */
    jl      .Lcal_neg
    rla     r8
    rlc     r9
    dec     r13
    jnz     .Lcal_left
    jmp     .Lcal_clamp
.Lcal_right:
    mov     r7, r13
    inv     r13                     /* -shift - 1 = n - 1 >= 0 */
    jz      2f
3:  rra     r9                      /* y = floor(v / 2^(n-1)) */
    rrc     r8
    dec     r13
    jnz     3b
2:  rra     r9                      /* floor(y / 2) + (y & 1) */
    rrc     r8
    adc     r8
    adc     r9
.Lcal_clamp:                        /* clamp to [-(2^29 - 1), 2^29 - 1] */
    cmp     #0x2000, r9
    jge     .Lcal_pos
    cmp     #0xE000, r9
    jl      .Lcal_neg
    jne     .Lcal_store
    tst     r8
    jnz     .Lcal_store
.Lcal_neg:
    mov     #1, r8                  /* -(2^29 - 1) = 0xE0000001 */
    mov     #0xE000, r9
    jmp     .Lcal_store
.Lcal_pos:
    mov     #-1, r8                 /* 2^29 - 1 = 0x1FFFFFFF */
    mov     #0x1FFF, r9
.Lcal_store:
    mov     r8, 0(r14)
    mov     r9, 2(r14)
    add     #4, r14
    cmp     @r1, r15
    jne     .Lcal_row
    add     #2, r1
    RESTORE_R4_R10
    ret
    .size dq__msp430_calib3, . - dq__msp430_calib3

/*
 * void dq__msp430_lowpass3(int32_t hi[3], int32_t lo[3], const int32_t x[3], const int32_t *alpha)
 *   filter.c's lowpass, per i = 0..2 (x may not alias hi/lo at another index; element i of x
 *   is read before hi[i] is written):
 *     d = x_i - hi_i saturated to int32 (SUBC's V flag: the signed overflow; then the sum's
 *         sign is the opposite of x_i's, INT32_MAX if the wrapped result is negative)
 *     P = d * alpha exactly (64 bits, w3:w2:w1:w0: the unsigned 16x16 products, then
 *         - (dh < 0 ? alpha : 0) * 2^32 - (alpha_h < 0 ? d : 0) * 2^32 modulo 2^64)
 *     L = w1:w0 + lo_i (carry c), H = w3:w2 + c
 *     hi_i = sat32(hi_i + 4 H + (L >> 30))   (48-bit sum: 4H and hi_i sign-extended)
 *     lo_i = L & (2^30 - 1)
 *   Registers: R10:R9 = alpha, R8:R7 = d, R11 = w0, R6 = w1, R5 = w2, R4 = w3; the end
 *   of hi on the stack.
 */
    .section .text.dq__msp430_lowpass3, "ax", @progbits
    .global dq__msp430_lowpass3
    .type dq__msp430_lowpass3, @function
dq__msp430_lowpass3:
    SAVE_R4_R10
    mov     @r15+, r9               /* alpha */
    mov     @r15, r10
    mov     r12, r15
    add     #12, r15
    push    r15                     /* end of hi */
.Llp_next:
    mov     @r14+, r7               /* d = x - hi, saturated */
    mov     @r14+, r8
    sub     0(r12), r7
    subc    2(r12), r8
    bit     #0x100, r2              /* V: signed overflow */
    jz      .Llp_dok
    tst     r8
    jn      1f
    clr     r7                      /* x < 0, wrapped to >= 0: INT32_MIN */
    mov     #0x8000, r8
    jmp     .Llp_dok
1:  mov     #-1, r7                 /* x >= 0, wrapped to < 0: INT32_MAX */
    mov     #0x7FFF, r8
.Llp_dok:
    MUL32_COL1 r7, r8, r9, r10, r11 /* hi(dl * al) + dl * ah + dh * al (SUMEXT = carry), w0 */
    MUL32_COL2 r6                   /* w1 */
    tst     r8                      /* dh < 0: - alpha at w2 */
    jge     3f
    sub     r9, &RESLO
    subc    r10, &RESHI
3:  tst     r10                     /* alpha_h < 0: - d at w2 */
    jge     4f
    sub     r7, &RESLO
    subc    r8, &RESHI
4:  MULT    MAC, r8, r10            /* + dh * ah */
    mov     &RESLO, r5              /* w2 */
    mov     &RESHI, r4              /* w3 */
    add     @r13, r11               /* L = w1:w0 + lo */
    addc    2(r13), r6
    adc     r5                      /* H = w3:w2 + carry */
    adc     r4
    mov     r11, 0(r13)             /* lo = L & (2^30 - 1) */
    mov     r6, r11
    and     #0x3FFF, r11
    mov     r11, 2(r13)
    add     #4, r13
    clr     r7                      /* r7 = L >> 30 */
    SHL32   r6, r7, 2
    SEXT32  r4, r8                  /* r8:r4:r5 = 4 H (48-bit, sign-extended) */
    SHL48   r5, r4, r8, 2
    add     r7, r5                  /* + (L >> 30) */
    adc     r4
    adc     r8
    mov     2(r12), r7              /* + hi (sign-extended into r11) */
    SEXT32  r7, r11
    add     0(r12), r5
    addc    r7, r4
    addc    r11, r8
    SEXT32  r4, r7                  /* saturate: fits iff r8 = the sign word of r4 */
    cmp     r7, r8
    jeq     .Llp_store
    tst     r8
    jn      8f
    mov     #-1, r5
    mov     #0x7FFF, r4
    jmp     .Llp_store
8:  clr     r5
    mov     #0x8000, r4
.Llp_store:
    mov     r5, 0(r12)
    mov     r4, 2(r12)
    add     #4, r12
    cmp     @r1, r12
    jne     .Llp_next
    add     #2, r1
    RESTORE_R4_R10
    ret
    .size dq__msp430_lowpass3, . - dq__msp430_lowpass3

/*
 * void dq__msp430_quat_add_mul14(const int32_t q[4], const int32_t r[4], int32_t qq[4])
 *   filter.c's quat_add_mul14: qq = q + q14 (x) r with q14_i = floor((q_i + 2^15) / 2^16)
 *   (the high word plus the carry of lo + 0x8000) and e_i = q_i - 2^16 q14_i (the low word,
 *   signed), r_j = rh_j * 2^14 + rl_j (rh = bits 14..29 of r_j, rl = its low 14 bits); per
 *   output k: A_k = sum +-q14_i rh_j, B_k = the same with rl, C_k = the same as A with e_i
 *   (MPYS/MACS chains, the subtracted terms against -rh / -rl), qq_k = q_k + A_k +
 *   floor((C_k + 2^15) / 2^16) + floor((B_k + 2^13) / 2^14); the C chain's rounded value is
 *   loaded back into RES and the A chain accumulates onto it. qq may alias q (q_k is read
 *   before qq_k is written).
 *   Registers: R4..R7 = q14_0..3, R12 -> q, R14 -> qq, R15 -> .Lq14_tab; the stack frame holds
 *   rh_0..3 (0..6), rl_0..3 (8..14), -rh_1..3 (16..20), -rl_1..3 (22..26), e_0..3 (28..34).
 */

    .macro CTERM off, op
    mov     @r13+, r10
    add     r1, r10
    mov     \off(r1), &\op
    mov     @r10, &OP2
    .endm

    .macro QTERM reg, op
    mov     @r15+, r10              /* the operand's frame offset */
    add     r1, r10
    mov     \reg, &\op
    mov     @r10, &OP2
    .endm

    /* q_i (R12 -> it, advanced): e_i = its low word to off(r1), q14 = its high word + the
     * carry of lo + 0x8000 */
    .macro Q14_SPLIT off, q14
    mov     @r12+, r8
    mov     r8, \off(r1)
    add     #0x8000, r8
    mov     @r12+, \q14
    adc     \q14
    .endm


    .section .rodata.dq__msp430_quat_add_mul14, "a", @progbits
    .p2align 1
.Lq14_tab:                          /* per output: the 4 rh operands, then the 4 rl ones */
    .word   0, 16, 18, 20, 8, 22, 24, 26    /* w: a0 r0 - a1 r1 - a2 r2 - a3 r3 */
    .word   2, 0, 6, 18, 10, 8, 14, 24      /* x: a0 r1 + a1 r0 + a2 r3 - a3 r2 */
    .word   4, 20, 0, 2, 12, 26, 8, 10      /* y: a0 r2 - a1 r3 + a2 r0 + a3 r1 */
    .word   6, 4, 16, 0, 14, 12, 22, 8      /* z: a0 r3 + a1 r2 - a2 r1 + a3 r0 */
.Lq14_tab_end:

    .section .text.dq__msp430_quat_add_mul14, "ax", @progbits
    .global dq__msp430_quat_add_mul14
    .type dq__msp430_quat_add_mul14, @function
dq__msp430_quat_add_mul14:
    SAVE_R4_R10
    sub     #36, r1
    Q14_SPLIT 28, r4                /* e_i = lo (signed), q14_i = hi + carry(lo + 0x8000) */
    Q14_SPLIT 30, r5
    Q14_SPLIT 32, r6
    Q14_SPLIT 34, r7
    sub     #16, r12
    mov     r1, r11                 /* rh_j at 2j, rl_j at 8 + 2j, -rh_j at 14 + 2j, -rl_j */
    mov     #4, r15                 /* at 20 + 2j (j = 0's negatives land on rl_3 and -rh_3, */
.Lq14_prep:                         /* stored later) */
    mov     @r13+, r8               /* r_j */
    mov     @r13+, r9
    mov     r8, r10
    and     #0x3FFF, r10            /* rl */
    SHL32   r8, r9, 2               /* rh = bits 14..29 */
    mov     r9, 0(r11)
    mov     r10, 8(r11)
    inv     r9
    inc     r9
    mov     r9, 14(r11)
    inv     r10
    inc     r10
    mov     r10, 20(r11)
    incd    r11
    dec     r15
    jnz     .Lq14_prep
    mov     #.Lq14_tab, r15
.Lq14_row:
    mov     r15, r13                /* C = sum +-e_i rh_j (the A operands) */
    CTERM   28, MPYS
    CTERM   30, MACS
    CTERM   32, MACS
    CTERM   34, MACS
    add     #0x8000, &RESLO         /* RES = floor((C + 2^15) / 2^16), sign-extended */
    adc     &RESHI
    mov     &RESHI, r8
    mov     r8, &RESLO
    SEXT32  r8, r9
    mov     r9, &RESHI
    QTERM   r4, MACS                /* + A = sum +-q14_i rh_j */
    QTERM   r5, MACS
    QTERM   r6, MACS
    QTERM   r7, MACS
    mov     &RESLO, r8
    mov     &RESHI, r9
    QTERM   r4, MPYS                /* B = sum +-q14_i rl_j */
    QTERM   r5, MACS
    QTERM   r6, MACS
    QTERM   r7, MACS
    mov     &RESLO, r10
    mov     &RESHI, r11
    add     #0x2000, r10            /* floor((B + 2^13) / 2^14) into r13:r11 */
    adc     r11
    SEXT32  r11, r13
    SHL48   r10, r11, r13, 2
    add     r11, r8
    addc    r13, r9
    add     @r12+, r8               /* + q_k */
    addc    @r12+, r9
    mov     r8, 0(r14)
    mov     r9, 2(r14)
    add     #4, r14
    cmp     #.Lq14_tab_end, r15
    jne     .Lq14_row
    add     #36, r1
    RESTORE_R4_R10
    ret
    .size dq__msp430_quat_add_mul14, . - dq__msp430_quat_add_mul14

/* ---- engineer D2, round 4: the magnetometer lag step in 16x16 products ------------------- */

/*
 * int dq__msp430_lag16(int32_t mag[3], const int32_t gyr_q23[3], int32_t lag_dt_q30)
 *   filter.c's lag16 (same values; returns 0 when done (lag_dt = 0: nothing to do), 1 with mag
 *   untouched when |lag_dt| >= 2^25 or some |f_i| > 32766); nlag = -lag_dt:
 *     f_i = floor((w_i * nlag + 2^36) / 2^37)   (bits 37.. of the exact signed 64-bit product:
 *           lowpass3's unsigned 16x16 chain with the sign corrections at the high word pair,
 *           the low pair never read; + 2^36 is bit 4 of that pair)
 *     v = 2^16 h + e (h = hi + carry(lo + 0x8000), e = lo): m, then s
 *     s_k = A_k + floor((C_k + 2^15) / 2^16), t_k = floor((A'_k + floor(C'_k / 2^16) + 1) / 2)
 *     (A = f_i h_j - f_j h_i, C = f_i e_j - f_j e_i, (k, i, j) cyclic: MPYS/MACS against
 *     -f_j; A read, then C's rounded high word added to it sign-extended)
 *     mag_k = clamp(mag_k + s_k + t_k, +-(2^29 - 1))
 *   Loops over k (flash: the unrolled form took 1,282 bytes) on a frame with the cyclic
 *   operands repeated, so that component k reads all of them at fixed offsets from
 *   R13 = frame + 2k: h_0 h_1 h_2 h_0 h_1 (0..8), e the same (10..18), f (20..28), -f (30..38),
 *   s_0..2 (40..51). R15:R14 = nlag (then R14 the rounded C word); R11:R10 temporary / the
 *   result of LAG_X; R12 -> mag; R9, R8 loop pointer and count.
 */
    .macro LAG_PHI
    mov     @r13+, r10              /* w */
    mov     @r13+, r11
    MUL32_COL1 r10, r11, r14, r15   /* hi(wl * nl) + wl * nh + wh * nl (SUMEXT = carry) */
    MUL32_COL2                      /* (the low pair never read) */
    tst     r11                     /* wh < 0: - nlag at the high pair */
    jge     1f
    sub     r14, &RESLO
    subc    r15, &RESHI
1:  tst     r15                     /* nh < 0: - w at the high pair */
    jge     2f
    sub     r10, &RESLO
    subc    r11, &RESHI
2:  MULT    MAC, r11, r15           /* + wh * nh */
    add     #0x10, &RESLO           /* + 2^36 */
    adc     &RESHI
    mov     &RESLO, r10
    mov     &RESHI, r11
    SAR32   r10, r11, 5             /* floor(/ 2^5) */
    tst     r11                     /* |f| <= 32766 */
    jz      3f
    inv     r11
    jnz     .Llag_fail
    cmp     #0x8002, r10
    jlo     .Llag_fail
    jmp     4f
3:  cmp     #0x7FFF, r10
    jhs     .Llag_fail
4:
    .endm

    /* r11:r10 = A_k + floor((C_k + rnd) / 2^16), r13 = the frame + 2k; t = 0: rnd = 2^15,
     * t = 1: rnd = 2^16 (the C chain's rounded high word added to A, sign-extended) */
    .macro LAG_X t
    MULT    MPYS, 22(r13), 4(r13)   /* A = f_i h_j - f_j h_i */
    MULT    MACS, 34(r13), 2(r13)
    mov     &RESLO, r10
    mov     &RESHI, r11
    MULT    MPYS, 22(r13), 14(r13)  /* C = f_i e_j - f_j e_i */
    MULT    MACS, 34(r13), 12(r13)
    .if \t
    mov     &RESHI, r14
    inc     r14                     /* floor(C / 2^16) + 1 <= 2^15 - 2 */
    .else
    add     #0x8000, &RESLO
    adc     &RESHI
    mov     &RESHI, r14
    .endif
    add     r14, r10
    adc     r11
    tst     r14
    jge     8f
    dec     r11
8:
    .endm

    .section .text.dq__msp430_lag16, "ax", @progbits
    .global dq__msp430_lag16
    .type dq__msp430_lag16, @function
dq__msp430_lag16:
    tst     r15                     /* lag_dt = 0: done */
    jnz     1f
    tst     r14
    jnz     1f
    clr     r12
    ret
1:  cmp     #512, r15               /* |lag_dt| < 2^25, else the Q30 path */
    jge     2f
    cmp     #-512, r15
    jl      2f
    jne     3f
    tst     r14
    jnz     3f
2:  mov     #1, r12
    ret
3:  NEG32   r14, r15                /* nlag = -lag_dt */
    PUSH_REGS r10, r9, r8
    sub     #52, r1
    mov     r1, r9
    add     #20, r9                 /* -> f_0 */
    mov     #3, r8
.Llag_phi:
    LAG_PHI
    mov     r10, 0(r9)              /* f_k */
    inv     r10
    inc     r10
    mov     r10, 10(r9)             /* -f_k */
    incd    r9
    dec     r8
    jnz     .Llag_phi
    mov     20(r1), 26(r1)          /* f_3 = f_0, -f_3, -f_4 */
    mov     30(r1), 36(r1)
    mov     32(r1), 38(r1)
    mov     r12, r11                /* split m */
    mov     r1, r10
    call    #.Llag_split
    mov     r1, r13                 /* s = f x m */
    mov     r1, r9
    add     #40, r9
    mov     #3, r8
.Llag_sl:
    LAG_X   0
    mov     r10, 0(r9)
    mov     r11, 2(r9)
    add     #4, r9
    incd    r13
    dec     r8
    jnz     .Llag_sl
    mov     r1, r11                 /* split s */
    add     #40, r11
    mov     r1, r10
    call    #.Llag_split
    mov     r1, r13                 /* m + s + (f x s) / 2 */
    mov     r1, r9
    add     #40, r9
    mov     #3, r8
.Llag_tl:
    LAG_X   1
    rra     r11                     /* t = T / 2 */
    rrc     r10
    add     0(r12), r10             /* + m_k */
    addc    2(r12), r11
    add     @r9+, r10               /* + s_k */
    addc    @r9+, r11
    cmp     #0x2000, r11            /* clamp to +-(2^29 - 1) */
    jge     5f
    cmp     #0xE000, r11
    jl      6f
    jne     7f
    tst     r10
    jnz     7f
6:  mov     #1, r10
    mov     #0xE000, r11
    jmp     7f
5:  mov     #-1, r10
    mov     #0x1FFF, r11
7:  mov     r10, 0(r12)
    mov     r11, 2(r12)
    add     #4, r12
    incd    r13
    dec     r8
    jnz     .Llag_tl
    clr     r12
.Llag_ret:
    add     #52, r1
    POP_REGS r8, r9, r10
    ret
.Llag_fail:                         /* mag untouched */
    mov     #1, r12
    jmp     .Llag_ret

/* r11 -> v[3] (int32), r10 = the frame: h_j at 2j, e_j at 10 + 2j, j = 0..2, then h_3, h_4,
 * e_3, e_4 = h_0, h_1, e_0, e_1 (clobbers r10, r11, r13, r14) */
.Llag_split:
    mov     #3, r13
1:  mov     @r11+, r14
    mov     r14, 10(r10)            /* e = the low word */
    add     #0x8000, r14
    mov     @r11+, r14
    adc     r14                     /* h = hi + carry */
    mov     r14, 0(r10)
    incd    r10
    dec     r13
    jnz     1b
    mov     -6(r10), 0(r10)
    mov     -4(r10), 2(r10)
    mov     4(r10), 10(r10)
    mov     6(r10), 12(r10)
    ret

    .size dq__msp430_lag16, . - dq__msp430_lag16

/*
 * int32_t dq__msp430_norm_g(const int32_t q[4])
 *   filter.c's norm_g (propagate's near-unit test; engineer D2, round 4): the value of
 *   dq_dot3_q30(q + 1, q + 1) + dq_mul_s32_s32_q30(q[0], q[0]) - 2^30 (modulo 2^32):
 *     from u_i = |q_i| = uh_i 2^16 + ul_i (unsigned halves), floor(u^2 / 2^16) =
 *     uh^2 2^16 + 2 uh ul + floor(ul^2 / 2^16) exactly, so dq_sum_q30's
 *     S = 2^13 + sum_i floor(q_i^2 / 2^16) = T3 2^16 + 2 T2 + T1 + 2^13 with
 *     T1 = sum floor(ul^2 / 2^16), T2 = sum uh ul (48-bit: the MAC carries), T3 = sum uh^2
 *     (< 3 2^30); dot3 = min(floor(S / 2^14), 2^31 - 1); then dq__msp430_mul_q30(q_0, q_0)
 *     (its own square inline cost ~35 cycles less for ~120 bytes more: dropped, flash).
 *   Registers: R5:R4, R7:R6, R9:R8 = u_1..u_3, R11:R10 = T1, R15:R14:R13 = S (dot3 then in
 *   R9:R8 across the call).
 */
    .macro NG_ABS off, lo, hi
    mov     \off(r12), \lo
    mov     \off+2(r12), \hi
    ABS32   \lo, \hi
    .endm

    .section .text.dq__msp430_norm_g, "ax", @progbits
    .global dq__msp430_norm_g
    .type dq__msp430_norm_g, @function
dq__msp430_norm_g:
    SAVE_R4_R10
    NG_ABS  4, r4, r5
    NG_ABS  8, r6, r7
    NG_ABS  12, r8, r9
    MULT    MPY, r4, r4             /* T1 = sum floor(ul^2 / 2^16) */
    mov     &RESHI, r10
    clr     r11
    MULT    MPY, r6, r6
    add     &RESHI, r10
    adc     r11
    MULT    MPY, r8, r8
    add     &RESHI, r10
    adc     r11
    clr     r15                     /* T2 = sum ul uh, the carries in r15 */
    MULT    MPY, r4, r5
    MULT    MAC, r6, r7
    add     &SUMEXT, r15
    MULT    MAC, r8, r9
    add     &SUMEXT, r15
    mov     &RESLO, r13
    mov     &RESHI, r14
    SHL48   r13, r14, r15           /* S = 2 T2 + T1 + 2^13 + T3 2^16 */
    add     r10, r13
    addc    r11, r14
    adc     r15
    add     #0x2000, r13
    adc     r14
    adc     r15
    MULT    MPY, r5, r5             /* T3 = sum uh^2 */
    MULT    MAC, r7, r7
    MULT    MAC, r9, r9
    RES_ADD r14, r15
    clr     r10                     /* floor(S / 2^14): (S << 2) >> 16 */
    SHL64   r13, r14, r15, r10, 2
    tst     r10
    jnz     1f
    tst     r15
    jge     2f
1:  mov     #-1, r14                /* saturated */
    mov     #0x7FFF, r15
2:  mov     r14, r8                 /* + dq__msp430_mul_q30(q_0, q_0) - 2^30 */
    mov     r15, r9
    mov     @r12+, r14
    mov     @r12, r15
    mov     r14, r12
    mov     r15, r13
    call    #dq__msp430_mul_q30
    add     r8, r12
    addc    r9, r13
    sub     #0x4000, r13
    RESTORE_R4_R10
    ret
    .size dq__msp430_norm_g, . - dq__msp430_norm_g
