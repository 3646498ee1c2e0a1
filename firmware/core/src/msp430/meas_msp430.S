/*
 * meas_msp430.S -- the heading arithmetic of the measurement step in MSP430 assembly on the
 * 16x16 hardware multiplier (engineer C2, round 4): qmath.c's dq_atan2_fast_ba (the whole
 * routine: fold, halvings, the pi/4 rotation, frac24's 23-bit division, the Horner steps,
 * the Q30 and Q31 products, the unfold), measure.c's quat_rot_z_mul (the whole routine:
 * the series, the doublings and the eight Q30 products of the tail inline) and measure.c's
 * tilt_mul16. Bit-identical to the portable C beside them (the
 * host build): the same exact integer results, checked against the Python models in the
 * simulated F1611 (tests/test_core_meas.py, meas_kernel.c) and by the whole-filter
 * MSP430-vs-host bit-exact tests.
 *
 * Selected by qmath.h's DQ_MEAS_ASM (= mul.h's DIPAHRS_MUL_ASM: MPY16 at 0x0130, clang,
 * not IRQ-safe: these routines do not disable interrupts -- ISRs must not multiply).
 * Calling convention (clang 14): args R12..R15, result R12:R13, R11..R15 caller-saved,
 * R4..R10 callee-saved (pushed here).
 */

#include "mpy16.h"

/* atan2's polynomial (qmath.c ATF_A0..A3, Q30) and 2/pi (qconst.h DQ_TWO_OVER_PI_Q31) */
#define ATF_A0 (-357906014)
#define ATF_A1 214386406
#define ATF_A2 (-147829618)
#define ATF_A3 82962426
#define TWO_OVER_PI_L 0xC1B7        /* 1367130551 = 0x517CC1B7 */
#define TWO_OVER_PI_H 0x517C

/*
 * p <- mul_u17(p, u) [+ a]: floor((p*u + 2^14 + 2^16) / 2^17) (qmath.c's mul_u17: Q30 x Q17
 * (0 <= u < 2^15) -> Q30, = dq_asr32(dq_mul_s32_s16_q15(p, u) + 2, 2)), p = R13:R12 signed,
 * u = R7. H = hi(pl*u) + ph*u (MPY, then MACS on RES = hi: exact, |H| < 2^28), l = lo(pl*u):
 * Y = (H + 1)*2^16 + (l + 2^14) and the result is floor(H' / 2), H' = H + 1 + carry.
 */
    .macro MUL_U17
    MULT    MPY, r12, r7
    mov     &RESLO, r14
    mov     &RESHI, &RESLO
    mov     #0, &RESHI
    MULT    MACS, r13, r7
    mov     &RESLO, r12
    mov     &RESHI, r13
    add     #0x4000, r14
    addc    #1, r12
    adc     r13
    rra     r13
    rrc     r12
    .endm

/* one Horner step after MUL_U17: R13:R12 += the 32-bit constant C, then R13:R12 = mul_u17(R13:R12, u) */
    .macro HORNER_ADD c
    add     #(\c & 0xFFFF), r12
    addc    #((\c >> 16) & 0xFFFF), r13
    MUL_U17
    .endm

/*
 * int32_t dq_atan2_fast_ba(int32_t y, int32_t x)   y = R13:R12, x = R15:R14
 *   the binary angle of qmath.c's portable C (see there): R10 = flags (1 rot, 2 swap,
 *   4 x < 0, 8 y < 0), R13:R12 = num (then the remainder, then p), R15:R14 = den,
 *   R9:R8 = the quotient t (Q24), R7 = u (Q17).
 */
    .section .text.dq_atan2_fast_ba, "ax", @progbits
    .global dq_atan2_fast_ba
    .type dq_atan2_fast_ba, @function
dq_atan2_fast_ba:
    PUSH_REGS r10, r9, r8, r7
    clr     r10
    tst     r13                     /* ay = |y| (uint32: 2^31 for INT32_MIN) */
    jge     1f
    bis     #8, r10
    NEG32   r12, r13
1:  tst     r15                     /* ax = |x| */
    jge     2f
    bis     #4, r10
    NEG32   r14, r15
2:  cmp     r15, r13                /* swap = ay > ax (unsigned) */
    jlo     4f
    jne     3f
    cmp     r14, r12
    jlo     4f
    jeq     4f
3:  bis     #2, r10                 /* num = ax, den = ay */
    mov     r12, r8
    mov     r14, r12
    mov     r8, r14
    mov     r13, r8
    mov     r15, r13
    mov     r8, r15
4:  tst     r15                     /* den = 0 (then num = 0): 0 */
    jnz     6f
    tst     r14
    jnz     6f
    clr     r12
    clr     r13
    jmp     .Latan_ret
5:  clrc                            /* num >>= 1, den >>= 1 while den >= 2^28 */
    rrc     r13
    rrc     r12
    clrc
    rrc     r15
    rrc     r14
6:  cmp     #0x1000, r15
    jhs     5b
    mov     r12, r8                 /* t = 5 num (< 2^31) */
    mov     r13, r9
    SHL32   r8, r9, 2
    add     r12, r8
    addc    r13, r9
    mov     r14, r11                /* 2 den - t: no borrow (C) iff t <= 2 den */
    mov     r15, r7
    rla     r11
    rlc     r7
    sub     r8, r11
    subc    r9, r7
    jc      7f
    bis     #1, r10                 /* pi/4 rotation: num = den - num, den += num */
    mov     r14, r8
    mov     r15, r9
    sub     r12, r8
    subc    r13, r9
    add     r12, r14
    addc    r13, r15
    mov     r8, r12
    mov     r9, r13
    /* frac24: floor(num*2^24 / den), 2 num < den < 2^29, as a non-restoring division (the
     * same quotient bits as the C's restoring one): the remainder r (R13:R12, in [-den, den))
     * starts at 2 num (bit 23 = 0); per bit r <- 2r - den (r >= 0) or 2r + den (r < 0), the
     * bit = (r >= 0) = the carry of that subtraction / addition, which also picks the next
     * step (the bit's own path: no sign test). The quotient R9:R8 starts with a sentinel at
     * bit 9: it leaves R9 into C after the 23 bits. */
7:  rla     r12
    rlc     r13
    mov     #0x0200, r8
    clr     r9
.Ldsub:
    rla     r12
    rlc     r13
    sub     r14, r12
    subc    r15, r13
    jnc     .Ld0
.Ld1:
    rlc     r8                      /* C = 1: bit 1, r >= 0 */
    rlc     r9
    jnc     .Ldsub
    jmp     .Ldone
.Ldadd:
    rla     r12
    rlc     r13
    add     r14, r12
    addc    r15, r13
    jc      .Ld1
.Ld0:
    rlc     r8                      /* C = 0: bit 0, r < 0 */
    rlc     r9
    jnc     .Ldadd
.Ldone:
    /* u = floor(t17^2 / 2^17), t17 = t >> 7 = bits 8..23 of 2t (2t < 2^24) */
    mov     r8, r11
    mov     r9, r7
    rla     r11
    rlc     r7
    swpb    r11
    mov.b   r11, r11
    swpb    r7
    bis     r7, r11
    MULT    MPY, r11, r11
    mov     &RESHI, r7
    clrc
    rrc     r7
    /* Horner: p = A3, p <- mul_u17(p, u) + A2, + A1, + A0, then p <- mul_u17(p, u) */
    mov     #(ATF_A3 & 0xFFFF), r12
    mov     #((ATF_A3 >> 16) & 0xFFFF), r13
    MUL_U17
    HORNER_ADD ATF_A2
    HORNER_ADD ATF_A1
    HORNER_ADD ATF_A0
    /* r30 = t30 + dq_mul_s32_s32_q30(t30, p), t30 = t << 6 (< 2^29) */
    mov     r12, r14
    mov     r13, r15
    SHL32   r8, r9, 6
    /* dq_mul_s32_s32_q30(t30, p) inline (dq__msp430_mul_q30's sequence): t30 = R9:R8 >= 0
     * (no correction for it), |t30·p| < 2^58 (no saturation) */
    MUL32_COL1 r8, r9, r14, r15
    MUL32_COL2 r11
    tst     r15                     /* p < 0: - t30 at bit 32 */
    jge     11f
    sub     r8, &RESLO
    subc    r9, &RESHI
11: MULT    MAC, r9, r15
    mov     &RESLO, r12
    mov     &RESHI, r13
    add     #0x2000, r11
    adc     r12
    adc     r13
    SHL48   r11, r12, r13, 2
    add     r8, r12                 /* r30 = t30 + that */
    addc    r9, r13
    /* th = dq_mul_s32_s32_q31(r30, 2/pi): both operands in [0, 2^31): the unsigned product,
     * floor((p + 2^30) / 2^31) = bits 31..62 of p + 2^30 (lo(al*bl) cannot carry into them) */
    MUL32_COL1 r12, r13, #TWO_OVER_PI_L, #TWO_OVER_PI_H
    MUL32_COL2 r14
    MULT    MAC, r13, #TWO_OVER_PI_H
    mov     &RESLO, r12
    mov     &RESHI, r13
    add     #0x4000, r14
    adc     r12
    adc     r13
    SHL48   r14, r12, r13
    /* unfold: rot th = 2^29 - th, swap 2^30 - th, x < 0 2^31 - th, y < 0 -th (mod 2^32) */
    bit     #1, r10
    jz      8f
    NEG32   r12, r13
    add     #0x2000, r13
8:  bit     #2, r10
    jz      9f
    NEG32   r12, r13
    add     #0x4000, r13
9:  bit     #4, r10
    jz      10f
    NEG32   r12, r13
    add     #0x8000, r13
10: bit     #8, r10
    jz      .Latan_ret
    NEG32   r12, r13
.Latan_ret:
    POP_REGS r7, r8, r9, r10
    ret
    .size dq_atan2_fast_ba, . - dq_atan2_fast_ba

/*
 * r = floor((a*b + 2^29) / 2^30) saturated (dq__msp430_mul_q30's sequence, in registers):
 * a = ah:al (kept), b = bh:bl (overwritten by the result when rl, rh are bl, bh), w = a
 * scratch register; the result in rh:rl.
 */
    .macro MULQ30 al, ah, bl, bh, w, rl, rh
    MUL32_COL1 \al, \ah, \bl, \bh
    MUL32_COL2 \w
    tst     \ah
    jge     1f
    sub     \bl, &RESLO
    subc    \bh, &RESHI
1:  tst     \bh
    jge     2f
    sub     \al, &RESLO
    subc    \ah, &RESHI
2:  MULT    MAC, \ah, \bh
    mov     &RESLO, \rl
    mov     &RESHI, \rh
    add     #0x2000, \w
    adc     \rl
    adc     \rh
    cmp     #0x2000, \rh
    jge     3f
    cmp     #0xE000, \rh
    jl      4f
    SHL48   \w, \rl, \rh, 2
    jmp     5f
3:  mov     #-1, \rl
    mov     #0x7FFF, \rh
    jmp     5f
4:  clr     \rl
    mov     #0x8000, \rh
5:
    .endm

/*
 * void quat_rot_z_mul(int32_t angle_ba, const int32_t q[4], int32_t out[4])
 *   measure.c's portable C, step for step (its comment has the formats): angle = R13:R12,
 *   q = R14, out = R15 (must not alias q). R = dq_mul_s32_s32_q30 (the scalar products call
 *   dq__msp430_mul_q30, which uses R11..R15 only; the tail's eight run inline).
 *   a = R(floor(angle / 2) * pi/2); while |a| >= 2^25: a = floor((a + 1) / 2), k++;
 *   a2 = R(a*a), a2s = R(a2 * DQ_ASIN_C3), p = R(a2*a2s), c = 2^30 - floor((a2 + 1) / 2)
 *   + floor((p + 2) / 4), s = a - R(a*a2s); k times: s2 = R(c*s), ss = R(s*s),
 *   c = 2^30 - 2 ss, s = 2 s2; then out[i] = R(c*q[i]) - R(s*q[3-i]) (i = 0, 1), + (i = 2, 3).
 *   R5:R4 = a2, then c; R7:R6 = a, then s; R8 -> q[i]; R9 = k, then -> q[3-i]; R10 -> out[i].
 */
    .section .text.quat_rot_z_mul, "ax", @progbits
    .global quat_rot_z_mul
    .type quat_rot_z_mul, @function
quat_rot_z_mul:
    SAVE_R4_R10
    mov     r14, r8
    mov     r15, r10
    rra     r13                     /* floor(angle / 2) */
    rrc     r12
    mov     #0xED51, r14            /* DQ_PI_OVER_2_Q30 = 1686629713 = 0x6487ED51 */
    mov     #0x6487, r15
    call    #dq__msp430_mul_q30
    clr     r9
.Lrz_half:
    mov     r13, r14                /* high word of |a| (|a| < 2^31 here) */
    tst     r13
    jge     1f
    mov     r12, r15
    NEG32   r15, r14
1:  cmp     #0x0200, r14
    jlo     .Lrz_series
    add     #1, r12                 /* a = floor((a + 1) / 2) (= dq_shift32(a, -1), no overflow) */
    adc     r13
    rra     r13
    rrc     r12
    inc     r9
    jmp     .Lrz_half
.Lrz_series:
    mov     r12, r6                 /* a */
    mov     r13, r7
    mov     r12, r14
    mov     r13, r15
    call    #dq__msp430_mul_q30     /* a2 = R(a*a) */
    mov     r12, r4
    mov     r13, r5
    mov     #0xAAAB, r14            /* DQ_ASIN_C3 = 178956971 = 0x0AAAAAAB */
    mov     #0x0AAA, r15
    call    #dq__msp430_mul_q30     /* a2s = R(a2 * C3) */
    push    r13
    push    r12
    mov     r12, r14
    mov     r13, r15
    mov     r4, r12
    mov     r5, r13
    call    #dq__msp430_mul_q30     /* p = R(a2*a2s) */
    add     #2, r12                 /* floor((p + 2) / 4) */
    adc     r13
    SAR32   r12, r13, 2
    add     #1, r4                  /* floor((a2 + 1) / 2) */
    adc     r5
    rra     r5
    rrc     r4
    mov     #0, r14                 /* c = 2^30 - that + floor((p + 2) / 4) */
    mov     #0x4000, r15
    sub     r4, r14
    subc    r5, r15
    add     r12, r14
    addc    r13, r15
    mov     r14, r4
    mov     r15, r5
    pop     r14                     /* a2s */
    pop     r15
    mov     r6, r12
    mov     r7, r13
    call    #dq__msp430_mul_q30     /* s = a - R(a*a2s) */
    sub     r12, r6
    subc    r13, r7
.Lrz_dbl:
    tst     r9
    jz      .Lrz_tail
    mov     r4, r12
    mov     r5, r13
    mov     r6, r14
    mov     r7, r15
    call    #dq__msp430_mul_q30     /* s2 = R(c*s) */
    push    r13
    push    r12
    mov     r6, r12
    mov     r7, r13
    mov     r6, r14
    mov     r7, r15
    call    #dq__msp430_mul_q30     /* ss = R(s*s) */
    mov     #0, r4                  /* c = 2^30 - ss - ss */
    mov     #0x4000, r5
    sub     r12, r4
    subc    r13, r5
    sub     r12, r4
    subc    r13, r5
    pop     r6                      /* s = 2 s2 */
    pop     r7
    rla     r6
    rlc     r7
    dec     r9
    jmp     .Lrz_dbl
    /* the tail: R5:R4 = c, R7:R6 = s, R8 -> q[i], R9 -> q[3-i], R10 -> out[i]; i >= 2 iff
     * R8 (advanced) > R9 */
.Lrz_tail:
    mov     r8, r9
    add     #12, r9
.Lrz_next:
    mov     @r8+, r14
    mov     @r8+, r15
    MULQ30  r4, r5, r14, r15, r11, r12, r13
    mov     @r9, r14
    mov     2(r9), r15
    MULQ30  r6, r7, r14, r15, r11, r14, r15
    cmp     r8, r9                  /* R9 = q + 12 - 4i, R8 = q + 4i + 4: i < 2 iff R9 >= R8 */
    jlo     .Lrz_add
    sub     r14, r12
    subc    r15, r13
    jmp     .Lrz_store
.Lrz_add:
    add     r14, r12
    addc    r15, r13
.Lrz_store:
    mov     r12, 0(r10)
    mov     r13, 2(r10)
    add     #4, r10
    sub     #4, r9
    mov     r8, r11                 /* R8 - R9 = 8i - 4: 20 after i = 3 */
    sub     r9, r11
    cmp     #20, r11
    jne     .Lrz_next
    RESTORE_R4_R10
    ret
    .size quat_rot_z_mul, . - quat_rot_z_mul

/*
 * void dq__msp430_tilt_mul16(const int16_t th[3], const int32_t q[4], int32_t out[4])
 *   measure.c's tilt_mul16 (T ⊗ q with 16-bit operands, its comment has the formats):
 *   c_i = round(q_i / 2^15) saturated (the high word of (q_i + 2^14)·2; 2^15 for a positive
 *   q_i reads as 0x8000 and becomes 0x7FFF), per component one MPYS/MACS/MACS sum of three
 *   16x16 products (exact, |sum| < 2^30.6), out_i = q_i + floor((sum + 2^5) / 2^6).
 *   R12 -> th (h1 = @R12, h2 = 2(R12)), R15 = -h1, R11 = -h2, R10 = -d, R9..R6 = c0..c3,
 *   R5:R4 the sum, R13 -> q, R14 -> out.
 */
    .macro TILT_C i, creg
    mov     4*\i(r13), r4
    mov     4*\i+2(r13), \creg
    add     #0x4000, r4
    adc     \creg
    rla     r4
    rlc     \creg
    tst     \creg
    jge     1f
    tst     4*\i+2(r13)             /* 0x8000 from q_i >= 2^30 - 2^14 (> 0): 2^15 - 1 */
    jn      1f
    mov     #0x7FFF, \creg
1:
    .endm

    /* RES = a*b + c*d + e*f (signed) */
    .macro TILT_SUM a, b, c, d, e, f
    MULT    MPYS, \a, \b
    MULT    MACS, \c, \d
    MULT    MACS, \e, \f
    .endm

    .macro TILT_OUT i
    mov     &RESLO, r4
    mov     &RESHI, r5
    add     #32, r4
    adc     r5
    SAR32   r4, r5, 6
    add     4*\i(r13), r4
    addc    4*\i+2(r13), r5
    mov     r4, 4*\i(r14)
    mov     r5, 4*\i+2(r14)
    .endm

    .section .text.dq__msp430_tilt_mul16, "ax", @progbits
    .global dq__msp430_tilt_mul16
    .type dq__msp430_tilt_mul16, @function
dq__msp430_tilt_mul16:
    SAVE_R4_R10
.Ltm16_body:                        /* round 5: measure_tilt's small-tilt path enters here */
    TILT_C  0, r9
    TILT_C  1, r8
    TILT_C  2, r7
    TILT_C  3, r6
    mov     @r12, r15               /* -h1, -h2, -d */
    inv     r15
    inc     r15
    mov     2(r12), r11
    inv     r11
    inc     r11
    mov     4(r12), r10
    inv     r10
    inc     r10
    TILT_SUM r8, r15, r7, r11, r9, r10      /* s0 = c1·(-h1) + c2·(-h2) + c0·(-d) */
    TILT_OUT 0
    TILT_SUM r9, @r12, r6, 2(r12), r8, r10  /* s1 = c0·h1 + c3·h2 + c1·(-d) */
    TILT_OUT 1
    TILT_SUM r9, 2(r12), r6, r15, r7, r10   /* s2 = c0·h2 + c3·(-h1) + c2·(-d) */
    TILT_OUT 2
    TILT_SUM r7, @r12, r8, r11, r6, r10     /* s3 = c2·h1 + c1·(-h2) + c3·(-d) */
    TILT_OUT 3
    mov     #1, r12                 /* measure_tilt's 'true' (void for the C's tilt_mul16) */
    RESTORE_R4_R10
    ret
    .size dq__msp430_tilt_mul16, . - dq__msp430_tilt_mul16

/*
 * bool measure_tilt(const int32_t q_prior[4], const int32_t up_e[3], int32_t q_tilt[4],
 *                   int16_t th[3])   R12 -> q_prior, R13 -> up_e, R14 -> q_tilt, R15 -> th
 *   (round 5, engineer F) measure.c's measure_tilt, the same values: the small-tilt test
 *   (u_z > 0, |u_x|, |u_y| < 2^-5) and tilt_th16 (its comment has the formats) here, then
 *   tilt_mul16's body above (same section, entered after its SAVE_R4_R10; it returns 1);
 *   otherwise (th untouched) a tail jump to measure.c's dq__measure_tilt_exact (the exact
 *   normalisation, returns 0) with the arguments as they came.
 *   The bounds in one test per component: a = u + 2^9 (32 bits), |u| < 2^25 and
 *   round(u/2^10) != -2^15 <=> hi(a) + 0x200 < 0x400 (unsigned) and hi(a·2^6) != 0x8000
 *   (u in [2^25 - 2^9, 2^25): the first refuses what the C's 0x8000 refuses; below -2^25
 *   round(u/2^10) = -2^15). rnd27(p) = (hi(p) + 0x400) >> 11 arithmetic (SWPB/SXT, three
 *   RRA); h = u16 + rnd27 in 16 bits: overflow (V: BIT #0x100 of SR) or 0x8000 refuses
 *   (|h| > 2^15 - 1). x = (h1^2 + h2^2) >> 15 (MPYS/MACS, < 2^16); d = ((x + 1) >> 1)
 *   + ((x*x >> 29) + 1) >> 1 (= (RESHI + 0x2000) >> 14, the carry as bit 2), clamped to
 *   2^15 - 1; d21 = (d + 32) >> 6. R5 = x16, R7 = y16, R11 = c, R8 = h1, R9 = h2.
 */
    .macro TH_U off, lo, hi
    mov     \off(r13), \lo
    mov     \off+2(r13), \hi
    add     #512, \lo
    adc     \hi
    mov     \hi, r11
    add     #0x200, r11
    cmp     #0x400, r11
    jhs     .Lmt_exact
    SHL32   \lo, \hi, 6
    cmp     #0x8000, \hi
    jeq     .Lmt_exact
    .endm

    .macro TH_RND27 reg
    mov     &RESHI, \reg
    add     #0x400, \reg
    swpb    \reg
    sxt     \reg
    rra     \reg
    rra     \reg
    rra     \reg
    .endm

    .section .text.dq__msp430_tilt_mul16, "ax", @progbits
    .global measure_tilt
    .type measure_tilt, @function
measure_tilt:
    SAVE_R4_R10
    tst     10(r13)                 /* up_e[2] > 0 */
    jl      .Lmt_exact
    jnz     1f
    tst     8(r13)
    jz      .Lmt_exact
1:
    TH_U    0, r4, r5               /* x16 = r5 */
    TH_U    4, r6, r7               /* y16 = r7 */
    MULT    MPYS, r5, r5            /* c = hi(x16^2 + y16^2) */
    MULT    MACS, r7, r7
    mov     &RESHI, r11
    MULT    MPYS, r7, r11           /* h1 = y16 + rnd27(y16·c) */
    TH_RND27 r8
    add     r7, r8
    bit     #0x100, r2
    jnz     .Lmt_exact
    cmp     #0x8000, r8
    jeq     .Lmt_exact
    MULT    MPYS, r5, r11           /* s = x16 + rnd27(x16·c), h2 = -s */
    TH_RND27 r9
    add     r5, r9
    bit     #0x100, r2
    jnz     .Lmt_exact
    cmp     #0x8000, r9
    jeq     .Lmt_exact
    inv     r9
    inc     r9
    mov     r8, 0(r15)
    mov     r9, 2(r15)
    MULT    MPYS, r8, r8            /* x = (h1^2 + h2^2) >> 15 */
    MULT    MACS, r9, r9
    mov     &RESLO, r4
    mov     &RESHI, r5
    rla     r4
    rlc     r5
    MULT    MPY, r5, r5             /* x*x (unsigned) */
    add     #1, r5                  /* (x + 1) >> 1: x <= 65534, no carry */
    rrc     r5
    mov     &RESHI, r4
    clr     r6
    add     #0x2000, r4
    rlc     r6
    SHL32   r4, r6, 2
    add     r6, r5                  /* d <= 2^15 + 3 */
    cmp     #0x8000, r5
    jlo     2f
    mov     #0x7FFF, r5
2:
    add     #32, r5                 /* (d + 32) >> 6: no carry */
    rrc     r5
    .rept   5
    rra     r5
    .endr
    mov     r5, 4(r15)
    mov     r12, r13                /* tilt_mul16(th, q_prior, q_tilt) */
    mov     r15, r12
    jmp     .Ltm16_body
.Lmt_exact:
    RESTORE_R4_R10
    br      #dq__measure_tilt_exact
    .size measure_tilt, . - measure_tilt
