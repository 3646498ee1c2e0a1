/*
 * pf_msp430.S -- the particle loop of pf.c (pf_update's first pass) in MSP430 assembly on
 * the 16x16 hardware multiplier (MPY16 register file, SLAU049 ch. 7). Engineer A, round 3.
 *
 * int16_t dq__pf_particles(pf_loop_t *c, uint32_t *lanes, int16_t *gj, uint16_t *lm)
 *   For j = 0 .. c->n - 1, exactly as pf.c's portable loop (pf_particles_c, the host
 *   build and the model of this routine):
 *     three draws g of lane j (xorshift32 + Irwin-Hall byte sum - 510), stored to gj[3j..],
 *     the lane written back;
 *     f_i = sat16(floor((ev9_i + G_i0 g0 + G_i1 g1 + G_i2 g2) / 2^9))      (asr9_sat16)
 *     c->big == 0: A = fy^2 + fz^2 + eps, B = fx^2 + fz^2 + eps, C = fx^2 + fy^2 + eps
 *       (exact uint32), each normalised to its top 16 bits (norm16, truncating);
 *       any of them 0 -> L = infinity (lm = 32767, lx = 16383);
 *     c->big != 0: f to c->f, then dq__pf_big(c) (C, pf.c's weights_big) gives the
 *       mantissas c->mm and exponents c->xs;
 *     m = renorm(ma*mb), mc = renorm(m*mc) (top 16 bits of a product in [2^30, 2^32));
 *     xc = the exponent sum, made even by one more right shift of mc; ms -> 16-bit 1/sqrt
 *     (dq_invsqrt_seed + one Newton step with the carry-chain roundings of pf_invsqrt_u16),
 *     clamped to 32767; lm[j] = that, lx[j] = -22 - xc/2 (lx = lm + DIPAHRS_MAX_PARTICLES).
 *   Returns max lx[j] (INT16_MIN for n = 0); c->n and c->xmax are used as scratch.
 *
 * Register use: R4 = c, R5 = lane pointer, R6 = gj pointer, R7 = lm pointer (callee-saved,
 * so they survive the dq__pf_big call); R8..R15 scratch. The lane lives in R9:R8 during the
 * three draws, the draws in R10..R12 during f, f in R8, R9, R13; the squares' sums in
 * R11:R9 (A), R10:R8 (B), R15:R14 (C); the exponent sum xc in R12 from the three norms on.
 * Interrupts: as qmath_msp430.S (DIPAHRS_MUL_IRQ_SAFE == 0: ISRs must not multiply).
 */
#include "dipahrs/config.h"

/* the two routines that address lx = lm + DIPAHRS_MAX_PARTICLES carry the capacity in their
 * names (dq__pf_particles_m32 etc.; pf.c calls the same names): an image whose C and assembly
 * were built with different capacities does not link */
#define PF_CAT(a, b) a##b
#define PF_XCAT(a, b) PF_CAT(a, b)
#define dq__pf_particles PF_XCAT(dq__pf_particles_m, DIPAHRS_MAX_PARTICLES)
#define dq__pf_sums PF_XCAT(dq__pf_sums_m, DIPAHRS_MAX_PARTICLES)

#include "mpy16.h"

/* engineer C (round 7): MOV @Rn+, &OP2 (5 cycles; LLVM's MSP430 assembler rejects @Rn+ sources
 * with memory destinations, so the two words by hand: MOV, As = 3 (@Rn+), Ad = 1 with R2
 * (absolute), word) */
    .macro MOV_INC_OP2 reg
    .word   0x40B2 | (\reg << 8)
    .word   OP2
    .endm

/* \dst = -\src (CLR \dst, SUB \src, \dst) */
    .macro NEGW src, dst
    clr     \dst
    sub     \src, \dst
    .endm

/* pf_loop_t (pf.c; its offsets are checked there at compile time) */
#define C_G    0
#define C_N    18
#define C_EV   20
#define C_EPS  32
#define C_XMAX 36
#define C_BIG  38
#define C_F    40
#define C_MM   46
#define C_XS   52
    .equ    LX_OFF, 2 * DIPAHRS_MAX_PARTICLES     /* (an .equ: LLVM drops "(2 * n)(r7)") */

/* one draw of the lane R9:R8 into \out (temporaries R13..R15) */
    .macro DRAW out
    mov     r9, r13                 /* x ^= x << 13: bits of hi:lo:0 >> 3 */
    mov     r8, r14
    clr     r15
    SAR48   r15, r14, r13, 3
    xor     r14, r9
    xor     r15, r8
    mov     r9, r13                 /* x ^= x >> 17: lo ^= hi >> 1 */
    clrc
    rrc     r13
    xor     r13, r8
    mov     r9, r13                 /* x ^= x << 5 */
    mov     r8, r14
    SHL32   r14, r13, 5
    xor     r13, r9
    xor     r14, r8
    mov.b   r8, \out                /* the four bytes' sum - 510 */
    mov     r8, r13
    swpb    r13
    mov.b   r13, r13
    add     r13, \out
    mov.b   r9, r13
    add     r13, \out
    mov     r9, r13
    swpb    r13
    mov.b   r13, r13
    add     r13, \out
    sub     #510, \out
    .endm

/* \out = asr9_sat16(ev9[k] + G[3k..3k+2] . (R10, R11, R12)); the G row through R4 (+6),
 * \evoff relative to the advanced R4 (round 7); temporaries R14, R15. Local label 1. */
    .macro FROW goff, evoff, out
    mov     r10, &MPYS
    MOV_INC_OP2 4
    mov     r11, &MACS
    MOV_INC_OP2 4
    mov     r12, &MACS
    MOV_INC_OP2 4
    RES_MOV \out, r15
    add     \evoff(r4), \out
    addc    \evoff+2(r4), r15
    SAR32   \out, r15               /* y >> 1 */
    swpb    \out                    /* bits 9..16 of y ... */
    mov.b   \out, \out
    mov.b   r15, r14                /* ... | bits 17..24 << 8 */
    swpb    r14
    bis     r14, \out
    swpb    r14                     /* fits iff y >> 17 = bits 17..24 sign-extended */
    sxt     r14
    cmp     r14, r15
    jeq     1f
    mov     #0x7FFF, \out
    tst     r15
    jge     1f
    mov     #0x8000, \out
1:
    .endm

/* \h:\l = v > 0 -> \h = its top 16 bits, R12 -= 4 * (the left shift) + 28 (R12 counts in
 * units of 4: the table entries are 4 (7 - k)); h < 2^8 (word / byte steps first) at
 * .Lnr\id (NORM_RARE, out of line), v = 0 -> .Lpf_inf. Temporary R13. */
    .macro NORM id, h, l
    cmp     #0x100, \h
    jlo     .Lnr\id
.Lnb\id:
    mov     \h, r13                 /* k = leading zeros of the high byte ... */
    swpb    r13
    mov.b   r13, r13
    mov.b   pf_nrm_tab(r13), r13    /* ... as 4 (7 - k) */
    add     r13, r12
    add     r13, r0                 /* k shift steps of the seven */
    SHL32   \l, \h, 7
    .endm

    .macro NORM_RARE id, h, l
.Lnr\id:
    tst     \h
    jnz     1f
    tst     \l
    jz      .Lpf_inf
    mov     \l, \h                  /* word step */
    clr     \l
    sub     #64, r12
    cmp     #0x100, \h
    jhs     .Lnb\id
1:  swpb    \h                      /* byte step */
    mov     \l, r13
    swpb    r13
    mov.b   r13, r13
    bis     r13, \h
    mov.b   \l, \l
    swpb    \l
    sub     #32, r12
    jmp     .Lnb\id
    .endm

/* R11 = renorm(R11 \m): the top 16 bits of the product, one more left shift (R12 -= 4)
 * when it is < 2^31. Temporary R13. */
    .macro RENORM m
    MULT    MPY, r11, \m
    mov     &RESHI, r11
    tst     r11
    jn      .Lrn\@
    mov     &RESLO, r13
    SHL32   r13, r11
    sub     #4, r12
.Lrn\@:
    .endm

/* \z = the 16-bit 1/sqrt of \m in [2^14, 2^16) before its clamp: z0 = seed[(m >> 8) - 64],
 * zz = pf_zz_tab's (z0^2 + 2^14) >> 15, xzz = (m zz + 2^15) >> 16, h = xzz >= 24576 ? 0 :
 * 49152 - 2 xzz, z = (z0 h + 2^14) >> 15 (pf_invsqrt_u16's roundings). Temporaries \t
 * (the table index), \zz (then xzz), \h. */
    .macro INVSQRT16 m, t, z, zz, h
    mov     \m, \t                  /* z0 = seed[(m >> 8) - 64] */
    swpb    \t
    mov.b   \t, \t
    rla     \t
    mov     dq_invsqrt_seed-128(\t), \z
    mov     pf_zz_tab-128(\t), \zz   /* zz = (z0^2 + 2^14) >> 15 */
    MULT    MPY, \m, \zz             /* xzz = (m zz + 2^15) >> 16 */
    RES_MOV \h, \zz
    rla     \h                       /* + bit 15 of the low word: the 2^15 rounding */
    adc     \zz
    clr     \h                       /* h = xzz >= 24576 ? 0 : 49152 - 2 xzz */
    cmp     #24576, \zz
    jhs     .Lis\@
    mov     #49152, \h
    sub     \zz, \h
    sub     \zz, \h
.Lis\@:
    MULT    MPY, \z, \h              /* z = (z0 h + 2^14) >> 15 */
    RES_MOV \h, \z
    SHL32   \h, \z                   /* bits 15..30 ... */
    rla     \h                       /* ... + bit 14: the 2^14 rounding (z < 2^16) */
    adc     \z
    .endm

/* pf_zz_tab[i] = (seed_i^2 + 2^14) >> 15 for dq_invsqrt_seed[i] (tables.c): the first rounded
 * square of pf_invsqrt_u16, one load instead of a product (tests/test_msp430_pf.py checks it
 * against fixedpoint's seeds). pf_nrm_tab[t] = 4 (7 - k), k = the leading zeros of the byte
 * t = 1..255: the entry point into NORM's seven unrolled shift steps. */
    .section .rodata.pf_msp430_tabs, "a", @progbits
    .p2align 1
    .global pf_zz_tab
pf_zz_tab:
    .word   32514, 32018, 31536, 31069, 30615, 30175, 29747, 29331, 28926, 28532, 28149, 27776
    .word   27415, 27061, 26715, 26380, 26051, 25733, 25420, 25116, 24819, 24528, 24245, 23967
    .word   23697, 23431, 23173, 22920, 22671, 22429, 22191, 21960, 21733, 21509, 21290, 21077
    .word   20867, 20662, 20460, 20262, 20069, 19878, 19692, 19508, 19329, 19151, 18979, 18809
    .word   18641, 18477, 18315, 18157, 18001, 17849, 17697, 17549, 17404, 17260, 17120, 16981
    .word   16845, 16710, 16578, 16448, 16320, 16194, 16069, 15948, 15828, 15709, 15593, 15477
    .word   15363, 15252, 15142, 15034, 14927, 14820, 14717, 14614, 14514, 14413, 14315, 14219
    .word   14123, 14028, 13934, 13843, 13752, 13663, 13574, 13486, 13401, 13315, 13231, 13149
    .word   13066, 12986, 12905, 12826, 12749, 12672, 12596, 12520, 12446, 12372, 12300, 12228
    .word   12157, 12088, 12019, 11950, 11882, 11815, 11749, 11683, 11619, 11554, 11492, 11429
    .word   11366, 11305, 11245, 11184, 11125, 11067, 11009, 10951, 10894, 10838, 10783, 10728
    .word   10673, 10618, 10565, 10513, 10459, 10407, 10357, 10305, 10255, 10206, 10155, 10106
    .word   10059, 10010, 9963, 9915, 9869, 9823, 9777, 9731, 9687, 9642, 9598, 9554
    .word   9511, 9468, 9425, 9383, 9342, 9300, 9259, 9218, 9178, 9138, 9099, 9059
    .word   9020, 8981, 8943, 8905, 8867, 8830, 8793, 8756, 8720, 8684, 8648, 8612
    .word   8577, 8543, 8508, 8473, 8439, 8405, 8372, 8339, 8305, 8273, 8240, 8208
    .global pf_nrm_tab
pf_nrm_tab:
    .byte   0, 0, 4, 4, 8, 8, 8, 8, 12, 12, 12, 12, 12, 12, 12, 12
    .byte   16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16
    .byte   20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20
    .byte   20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20, 20
    .byte   24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24
    .byte   24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24
    .byte   24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24
    .byte   24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24, 24
    .byte   28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28
    .byte   28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28
    .byte   28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28
    .byte   28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28
    .byte   28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28
    .byte   28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28
    .byte   28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28
    .byte   28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28, 28

    .section .text.dq__pf_particles, "ax", @progbits
    .global dq__pf_particles
    .type dq__pf_particles, @function
dq__pf_particles:
    SAVE_R4_R10
    mov     r12, r4
    mov     r13, r5
    mov     r14, r6
    mov     r15, r7
    mov     #0x8000, C_XMAX(r4)
    tst     C_N(r4)
    jz      .Lpf_done
.Lpf_part:
    mov     @r5+, r8                /* the lane */
    mov     @r5+, r9
    DRAW    r10
    DRAW    r11
    DRAW    r12
    mov     r8, -4(r5)
    mov     r9, -2(r5)
    mov     r10, 0(r6)
    mov     r11, 2(r6)
    mov     r12, 4(r6)
    add     #6, r6
    FROW    C_G, C_EV-6, r8     /* fx (G through R4 = c + 6 .. c + 18: the ev9 offsets less) */
    FROW    C_G+6, C_EV+4-12, r9    /* fy */
    FROW    C_G+12, C_EV+8-18, r13  /* fz */
    sub     #18, r4
    tst     C_BIG(r4)
    jnz     .Lpf_big
    MULT    MPYS, r8, r8            /* the squares (<= 2^30) */
    RES_MOV r8, r10                 /* px = R10:R8 */
    MULT    MPYS, r9, r9
    RES_MOV r9, r11                 /* py = R11:R9 */
    MULT    MPYS, r13, r13
    RES_MOV r13, r12                /* pz = R12:R13 */
    add     C_EPS(r4), r13          /* pz + eps */
    addc    C_EPS+2(r4), r12
    mov     r8, r14                 /* C = px + py + eps */
    mov     r10, r15
    add     r9, r14
    addc    r11, r15
    add     C_EPS(r4), r14
    addc    C_EPS+2(r4), r15
    add     r13, r9                 /* A = py + pz + eps */
    addc    r12, r11
    add     r13, r8                 /* B = px + pz + eps */
    addc    r12, r10
    mov     #4*80-3*28, r12         /* 4 xc: 3 * 16 + the renorms' 2 * 16, the tables' 7s */
    NORM    1, r11, r9
    NORM    2, r10, r8
    NORM    3, r15, r14
.Lpf_renorm:                        /* ma = R11, mb = R10, mc = R15 */
    RENORM  r10
    RENORM  r15
    SAR16   r12, 2                  /* xc */
    bit     #1, r12                 /* xc odd: ms = mc >> 1, xc + 1 */
    jz      3f
    clrc
    rrc     r11
    inc     r12
3:  rra     r12
    inv     r12                     /* lx = -22 - xc / 2 */
    sub     #21, r12
    INVSQRT16 r11, r13, r10, r14, r13   /* z1 = 1/sqrt(ms) in R10, then clamped */
    cmp     #0x8000, r10
    jlo     .Lpf_store
    mov     #0x7FFF, r10
.Lpf_store:
    mov     r10, 0(r7)
    mov     r12, LX_OFF(r7)
    incd    r7
    cmp     C_XMAX(r4), r12
    jl      5f
    mov     r12, C_XMAX(r4)
5:  dec     C_N(r4)
    jnz     .Lpf_part
.Lpf_done:
    mov     C_XMAX(r4), r12
    RESTORE_R4_R10
    ret
.Lpf_inf:                           /* c = 0: L = infinity */
    mov     #0x7FFF, r10
    mov     #16383, r12
    jmp     .Lpf_store
.Lpf_big:                           /* eps >= 2^31: the factor mantissas in C */
    mov     r8, C_F(r4)
    mov     r9, C_F+2(r4)
    mov     r13, C_F+4(r4)
    mov     r4, r12
    call    #dq__pf_big
    mov     C_MM(r4), r11
    mov     C_MM+2(r4), r10
    mov     C_MM+4(r4), r15
    tst     r11
    jz      .Lpf_inf
    mov     C_XS(r4), r12
    add     C_XS+2(r4), r12
    add     C_XS+4(r4), r12
    add     #32, r12
    rla     r12                     /* in units of 4 */
    rla     r12
    jmp     .Lpf_renorm
    NORM_RARE 1, r11, r9
    NORM_RARE 2, r10, r8
    NORM_RARE 3, r15, r14
    .size dq__pf_particles, . - dq__pf_particles

/*
 * uint32_t dq__pf_sums(const uint16_t *lm, const int16_t *gj, unsigned n, int xmax,
 *                      int32_t gam[3])
 *   The second pass in one loop over the particles (pf.c's pf_align + three pf_macs_sum):
 *   l_j = floor(lm[j] / 2^(xmax - lx[j])) (0 for a difference >= 16; lx = lm +
 *   DIPAHRS_MAX_PARTICLES; lm is not written), returns W = sum l_j (exact), and
 *   gam[i] = sum l_j gj[3j + i] (exact int32 sums of 16x16 products, |l g| < 2^24, n <= 64).
 *   R12 = lm, R13 = gj, R14 = n, R15 = xmax, gam at 2(SP) on entry. Accumulators:
 *   Γ0 R5:R4, Γ1 R7:R6, Γ2 R9:R8, W R11:R10; n and xmax on the stack.
 */
    .section .rodata.pf_msp430_p2, "a", @progbits
    .p2align 1
pf_p2_tab:                          /* 2^(16 - k), k = 1..15: (l 2^(16-k)) >> 16 = l >> k */
    .word   0, 32768, 16384, 8192, 4096, 2048, 1024, 512, 256, 128, 64, 32, 16, 8, 4, 2

    .section .text.dq__pf_sums, "ax", @progbits
    .global dq__pf_sums
    .type dq__pf_sums, @function
dq__pf_sums:
    SAVE_R4_R10
    push    r15                     /* 2(r1): xmax */
    push    r14                     /* 0(r1): n */
    CLR_REGS r4, r5, r6, r7, r8, r9, r10, r11
    tst     r14
    jz      .Ls_done
.Ls_next:
    mov     2(r1), r15              /* d = xmax - lx[j] */
    sub     LX_OFF(r12), r15
    mov     @r12+, r14              /* l */
    tst     r15
    jz      2f
    cmp     #16, r15
    jlo     1f
    add     #6, r13                 /* l = 0: nothing to add */
    jmp     3f
1:  mov     r14, &MPY               /* l >> d on the multiplier */
    rla     r15
    mov     pf_p2_tab(r15), &OP2
    mov     &RESHI, r14
2:  add     r14, r10                /* W */
    adc     r11
    mov     r14, &MPYS              /* the three products l g_i (l < 2^15), g through R13 */
    MOV_INC_OP2 13
    RES_ADD r4, r5
    MOV_INC_OP2 13
    RES_ADD r6, r7
    MOV_INC_OP2 13
    RES_ADD r8, r9
3:  dec     0(r1)
    jnz     .Ls_next
.Ls_done:
    mov     20(r1), r15             /* gam (9 words pushed + the return address) */
    mov     r4, 0(r15)
    mov     r5, 2(r15)
    mov     r6, 4(r15)
    mov     r7, 6(r15)
    mov     r8, 8(r15)
    mov     r9, 10(r15)
    mov     r10, r12
    mov     r11, r13
    add     #4, r1
    RESTORE_R4_R10
    ret
    .size dq__pf_sums, . - dq__pf_sums

/*
 * void dq__pf_qconjmul16(const int16_t a[4], const int16_t b[4], int32_t out[4],
 *                        unsigned want_w)
 *   out = a* (x) b of int16 quaternions as exact int32 sums of four 16x16 products (pf.c's
 *   qconjmul16): out[0] = a.b (only if want_w != 0; else out[0] is not written),
 *   out[1] = a0 b1 - a1 b0 - a2 b3 + a3 b2, out[2] = a0 b2 - a2 b0 - a3 b1 + a1 b3,
 *   out[3] = a0 b3 - a3 b0 - a1 b2 + a2 b1 (|a_i| <= 2^15 - 1: the negations are exact;
 *   the sums are taken modulo 2^32 by MPYS/MACS, exact when they fit, as the callers
 *   guarantee). a in R8..R11, b in R4..R7, -a1, -a2, -a3 in R12, R13, R15.
 */
/* one component: RES = a b + c d + e f + g h (MPYS, then three MACS), stored to \off(R14) */
    .macro QC_SUM a, b, c, d, e, f, g, h, off
    MULT    MPYS, \a, \b
    MULT    MACS, \c, \d
    MULT    MACS, \e, \f
    MULT    MACS, \g, \h
    RES_MOV \off(r14), \off+2(r14)
    .endm

    .section .text.dq__pf_qconjmul16, "ax", @progbits
    .global dq__pf_qconjmul16
    .type dq__pf_qconjmul16, @function
dq__pf_qconjmul16:
    SAVE_R4_R10
    mov     @r12+, r8
    mov     @r12+, r9
    mov     @r12+, r10
    mov     @r12, r11
    mov     @r13+, r4
    mov     @r13+, r5
    mov     @r13+, r6
    mov     @r13, r7
    tst     r15
    jz      1f
    QC_SUM  r8, r4, r9, r5, r10, r6, r11, r7, 0     /* w = a . b */
1:  NEGW    r9, r12                 /* -a1, -a2, -a3 */
    NEGW    r10, r13
    NEGW    r11, r15
    QC_SUM  r8, r5, r12, r4, r13, r7, r11, r6, 4    /* x = a0 b1 - a1 b0 - a2 b3 + a3 b2 */
    QC_SUM  r8, r6, r13, r4, r15, r5, r9, r7, 8     /* y = a0 b2 - a2 b0 - a3 b1 + a1 b3 */
    QC_SUM  r8, r7, r15, r4, r12, r6, r10, r5, 12   /* z = a0 b3 - a3 b0 - a1 b2 + a2 b1 */
    RESTORE_R4_R10
    ret
    .size dq__pf_qconjmul16, . - dq__pf_qconjmul16

/* ---- engineer A2 (round 4): the per-sample conversions of pf_update as batches ----------
 *
 * void dq__pf_shiftn(const int32_t *x, void *y, unsigned nm, int s)
 *   n = nm & 0xFF values, mode = nm >> 8; per value t = pf.c's pf_shift(x[j], s):
 *     s >= 0: x << s (modulo 2^32; the callers keep |x << s| < 2^31, s <= 31);
 *     -31 <= s < 0: floor((x + 2^(k-1)) / 2^k), k = -s (as pf_rshr_var: floor(x / 2^(k-1))
 *       by a word step, a byte step and 0..7 RRA/RRC pairs (a computed jump), then
 *       floor((y + 1) / 2)); s < -31: 0;
 *   mode 0: ((int32_t *)y)[j] = t (y may be x); mode 1: ((int16_t *)y)[j] = the low word of t;
 *   mode 2: ((int16_t *)y)[j] = sat16(t).
 *   The shift's decomposition is decided once per call (one dispatch address in R8).
 */
    .section .text.dq__pf_shiftn, "ax", @progbits
    .global dq__pf_shiftn
    .p2align 1
/* per value: load, BR R10 (the first step: word, byte, the RRA/RRC pairs, left or zero),
 * the word step BRs to R9 (byte step or pairs), the byte step falls into BR R8 (pairs), the
 * rounding BRs to R14 (the store of the mode) */
dq__pf_shiftn:
    PUSH_REGS r10, r9, r8, r7, r6, r5
    mov.b   r14, r11                /* n */
    swpb    r14
    mov.b   r14, r14                /* mode -> the store's address */
    mov     #.Lsh_st32, r5
    cmp     #1, r14
    jlo     1f
    mov     #.Lsh_s16, r5
    jeq     1f
    mov     #.Lsh_sat, r5
1:  mov     r5, r14
    tst     r11
    jz      .Lsh_end
    tst     r15
    jge     .Lsh_left
    inv     r15                     /* k - 1 */
    cmp     #31, r15
    jhs     .Lsh_zero               /* k >= 32: 0 */
    clr     r10                     /* bit 0: word step, bit 1: byte step */
    cmp     #16, r15
    jlo     1f
    mov     #1, r10
    sub     #16, r15
1:  cmp     #8, r15
    jlo     2f
    bis     #2, r10
    sub     #8, r15
2:  rla     r15                     /* 4 bytes per RRA/RRC pair */
    rla     r15
    mov     #.Lsh_b0, r8
    sub     r15, r8
    mov     r8, r9                  /* after the word step: the pairs ... */
    bit     #2, r10
    jz      3f
    mov     #.Lsh_pb, r9            /* ... or the byte step */
3:  bit     #1, r10
    mov     #.Lsh_pw, r10           /* first step: word, byte or the pairs */
    jnz     .Lsh_loop
    mov     r9, r10
    jmp     .Lsh_loop
.Lsh_left:
    mov     #.Lsh_l, r10
    jmp     .Lsh_loop
.Lsh_zero:
    mov     #.Lsh_z, r10
.Lsh_loop:
    mov     @r12+, r6               /* lo */
    mov     @r12+, r7               /* hi */
    br      r10
.Lsh_pw:
    mov     r7, r6                  /* 16 steps: lo = hi, hi = the sign */
    SIGNW   r7
    br      r9
.Lsh_pb:
    swpb    r6                      /* 8 steps */
    mov.b   r6, r6
    mov     r7, r5
    swpb    r5
    and     #0xff00, r5
    bis     r5, r6
    swpb    r7
    sxt     r7
    br      r8
    SAR32   r6, r7, 7
.Lsh_b0:
    inc     r6                      /* floor((y + 1) / 2) */
    adc     r7
    SAR32   r6, r7
    br      r14
.Lsh_z:
    clr     r6
    clr     r7
    br      r14
.Lsh_l:
    mov     r15, r5
    tst     r5
    jz      4f
5:  rla     r6
    rlc     r7
    dec     r5
    jnz     5b
4:  br      r14
.Lsh_st32:
    mov     r6, 0(r13)
    mov     r7, 2(r13)
    add     #4, r13
    jmp     .Lsh_next
.Lsh_sat:
    mov     r6, r5                  /* fits iff hi = the sign extension of lo */
    SIGNW   r5
    cmp     r5, r7
    jeq     .Lsh_s16
    mov     #0x7fff, r6
    tst     r7
    jge     .Lsh_s16
    mov     #0x8000, r6
.Lsh_s16:
    mov     r6, 0(r13)
    incd    r13
.Lsh_next:
    dec     r11
    jnz     .Lsh_loop
.Lsh_end:
    POP_REGS r5, r6, r7, r8, r9, r10
    ret
    .size dq__pf_shiftn, . - dq__pf_shiftn

/* void dq__pf_q15n(const int32_t *x, int16_t *y, unsigned n, unsigned sym)
 *   y[j] = pf.c's rshr15_sat16(x[j]) (Q30 -> Q15: (x + 2^14) / 2^15, floor, saturated to
 *   int16 when bits 31, 30 of x + 2^14 differ; |x| < 2^31 - 2^14), and for sym != 0 -2^15
 *   replaced by -(2^15 - 1) (rshr15_sym16).
 */
    .section .text.dq__pf_q15n, "ax", @progbits
    .global dq__pf_q15n
    .p2align 1
dq__pf_q15n:
    PUSH_REGS r10, r9
    tst     r14
    jz      .Lq_end
    tst     r15                     /* R15 = what -2^15 becomes: itself or -(2^15 - 1) */
    mov     #0x8000, r15
    jz      .Lq_loop
    mov     #0x8001, r15
.Lq_loop:
    mov     @r12+, r10              /* lo */
    mov     @r12+, r11              /* hi */
    add     #0x4000, r10
    adc     r11
    mov     r11, r9
    rla     r9
    xor     r11, r9
    jn      .Lq_sat                 /* bits 31, 30 differ */
    SHL32   r10, r11
    cmp     #0x8000, r11
    jne     .Lq_st
    mov     r15, r11
.Lq_st:
    mov     r11, 0(r13)
    incd    r13
    dec     r14
    jnz     .Lq_loop
.Lq_end:
    POP_REGS r9, r10
    ret
.Lq_sat:
    tst     r11
    mov     #0x7fff, r11
    jge     .Lq_st
    mov     r15, r11
    jmp     .Lq_st
    .size dq__pf_q15n, . - dq__pf_q15n

/* void dq__pf_gmat(const int16_t h[14], int16_t G[9])   (engineer A2, round 4)
 *   G_ik = rshr15_sat16(a_t K_ik + kw_i u_k): the exact int32 MPYS/MACS sum, + 2^14, saturated
 *   to int16 when bits 31, 30 differ, else bits 15..30 (pf.c's pf_gmat, the model);
 *   h = (e_w, -e_x, -e_y, -e_z, e_x, e_y, e_z, kw_0..2, u_0..2, a_t); K's rows are
 *   h[0, 3, 5], h[6, 0, 1], h[2, 4, 0] (byte offsets 0 6 10, 12 0 2, 4 8 0).
 */
.macro PF_GENT ureg                  /* one entry: K_ik's offset from the table at R8 */
    mov.b   @r8+, r10
    add     r12, r10
    MULT    MPYS, r11, @r10
    MULT    MACS, r9, \ureg
    RES_MOV r14, r15
    add     #0x4000, r14
    adc     r15
    mov     r15, r10
    rla     r10
    xor     r15, r10
    jn      2f
    SHL32   r14, r15
    jmp     3f
2:  tst     r15
    mov     #0x7fff, r15
    jge     3f
    mov     #0x8000, r15
3:  mov     r15, 0(r13)
    incd    r13
.endm
    .section .rodata.pf_gk, "a", @progbits
pf_gk:                                  /* per row: kw_i's byte offset, then K_i0..K_i2's */
    .byte   14, 0, 6, 10, 16, 12, 0, 2, 18, 4, 8, 0
    .section .text.dq__pf_gmat, "ax", @progbits
    .global dq__pf_gmat
    .p2align 1
dq__pf_gmat:
    PUSH_REGS r10, r9, r8, r7, r6, r5
    mov     26(r12), r11            /* a_t */
    mov     20(r12), r5             /* u_0..u_2 */
    mov     22(r12), r6
    mov     24(r12), r7
    mov     #pf_gk, r8
1:  mov.b   @r8+, r9                /* kw_i */
    add     r12, r9
    mov     @r9, r9
    PF_GENT r5
    PF_GENT r6
    PF_GENT r7
    cmp     #pf_gk + 12, r8
    jne     1b
    POP_REGS r5, r6, r7, r8, r9, r10
    ret
    .size dq__pf_gmat, . - dq__pf_gmat

/* ---- engineer C (round 7): pf_update's per-sample tail as one routine --------------------
 *
 * unsigned dq__pf_post(pf_post_t *p, int32_t q_post[4])
 *   pf.c's pf_post (the portable model, the same values; tests/test_msp430_pf.py compares the
 *   two case by case): from W (p+0, in [2^14, 2^21)) and Γ (p+4):
 *     mw, xw = norm16(W) (truncating); z = the 16-bit 1/sqrt of mw (seed table + one Newton
 *     step, pf_invsqrt_u16's roundings, z <= 2^15); r = z^2 >= 2^30 ? 2^15 - 1 : z^2 >> 15;
 *     v_i = floor((Γ_i r + 2^14) / 2^15) (exact 48-bit product; r < 2^15: no saturation);
 *     ḡ_i = sat16(pf_shift(v_i, -(8 + xw))) (round half up);
 *     ug5 = floor((u.ḡ + 2^15) / 2^16); v_i = a_t ḡ_i + 2 w_i ug5 (exact MPYS/MACS sums), to
 *     p->v (p+16);
 *     bl = the bit length of max |v_i| (of their OR: the same); bl > E + 5: returns 1
 *     (q_post[0..1] then hold scratch: pf_update's general case writes q_post);
 *     else sv = max(bl - 14, 0), v16_i = the low word of pf_shift(v_i, -sv);
 *     c = q16 (x) (0, v16) (four exact sums), h = pf_shift(|v16|^2, 2 sv - 1 - 2E),
 *     c_i = pf_shift(c_i, sv - E); racc = sum dq_i (int16)(floor((c_i + 2^6) / 2^7)),
 *     dq_i = ((qp_i + 2^14) & 0x7FFF) - 2^14 on the low words; h += floor((racc + 2^22) / 2^23);
 *     q_post_i = qp_i + c_i - floor((q16_i h + 2^14) / 2^15) (h's low word); returns 0.
 *   pf_post_t: W 0, Γ 4, v 16, u 28, a_t 34, w 36, E 42, qp 44, q16 46 (checked in pf.c).
 *   R4 = p, R5 = q_post (ḡ's scratch, then c in place); .Lps_shift is pf_shift on R11:R10
 *   by R9 (clobbers R8, R9).
 */
    .section .text.dq__pf_post, "ax", @progbits
    .p2align 1
/* R11:R10 = pf_shift(R11:R10, R9): s >= 0: << s (modulo 2^32); s < -31: 0; else
 * floor((x + 2^(k-1)) / 2^k), k = -s: floor(x / 2^(k-1)) by a word step, a byte step and
 * 0..7 unrolled RRA/RRC pairs (entered by a computed jump), then floor((y + 1) / 2).
 * Temporary R8. */
.Lps_shift:
    tst     r9
    jge     .Lps_left
    inv     r9                      /* k - 1 */
    cmp     #31, r9
    jhs     .Lps_zero
    cmp     #16, r9
    jlo     1f
    mov     r11, r10                /* 16 steps */
    SIGNW   r11
    sub     #16, r9
1:  cmp     #8, r9
    jlo     2f
    swpb    r10                     /* 8 steps */
    mov.b   r10, r10
    mov     r11, r8
    swpb    r8
    and     #0xff00, r8
    bis     r8, r10
    swpb    r11
    sxt     r11
    sub     #8, r9
2:  rla     r9                      /* 0..7 RRA/RRC pairs: a computed jump (4 bytes a pair) */
    rla     r9
    mov     #.Lps_b0, r8
    sub     r9, r8
    br      r8
    SAR32   r10, r11, 7
.Lps_b0:
    inc     r10                     /* floor((y + 1) / 2) */
    adc     r11
    SAR32   r10, r11
    ret
.Lps_left:
    jz      6f
5:  rla     r10
    rlc     r11
    dec     r9
    jnz     5b
6:  ret
.Lps_zero:
    clr     r10
    clr     r11
    ret


/* v_i = a_t ḡ_i + w_i ug5 + w_i ug5 (ug5 in R11) to \voff(R4) */
    .macro PP_V gm, woff, voff
    MULT    MPYS, 34(r4), \gm
    MULT    MACS, \woff(r4), r11
    MULT    MACS, \woff(r4), r11
    RES_MOV \voff(r4), \voff+2(r4)
    .endm


/* c_i = a b + c d + e f (MPYS, two MACS) to q_post[\off / 4] (R5) */
    .macro PP_C a, b, c, d, e, f, off
    MULT    MPYS, \a, \b
    MULT    MACS, \c, \d
    MULT    MACS, \e, \f
    RES_MOV \off(r5), \off+2(r5)
    .endm


/* \out = the low word of pf_shift(v, R7) for v at \voff(R4) */
    .macro PP_V16 voff, out
    mov     \voff(r4), r10
    mov     \voff+2(r4), r11
    mov     r7, r9
    call    #.Lps_shift
    mov     r10, \out
    .endm




    .global dq__pf_post
    .type dq__pf_post, @function
dq__pf_post:
    SAVE_R4_R10
    mov     r12, r4
    mov     r13, r5
    mov     @r4, r12                /* norm16(W): R13 = mw, R14 = xw */
    mov     2(r4), r13
    mov     #16, r14
    tst     r13
    jnz     1f
    mov     r12, r13
    clr     r12
    clr     r14
1:  cmp     #0x100, r13
    jhs     2f
    swpb    r13
    mov     r12, r15
    swpb    r15
    mov.b   r15, r15
    bis     r15, r13
    mov.b   r12, r12
    swpb    r12
    sub     #8, r14
2:  tst     r13
    jn      3f
    rla     r12
    rlc     r13
    dec     r14
    jmp     2b
3:  INVSQRT16 r13, r15, r10, r11, r12   /* z1 = 1/sqrt(mw) in R10 */
    mov     #0x7fff, r6             /* r = z1 >= 2^15 ? 2^15 - 1 : z1^2 >> 15 */
    cmp     #0x8000, r10
    jhs     5f
    MULT    MPY, r10, r10
    RES_MOV r12, r6
    SHL32   r12, r6
5:  mov     #-8, r7                 /* ḡ_i = sat16(pf_shift(v_i, -(8 + xw))) to q_post[0..2] */
    sub     r14, r7
    mov     r4, r14
    add     #4, r14                 /* Γ */
    mov     r5, r13
    mov     #3, r15
6:  mov     @r14+, r10              /* al r (unsigned, r < 2^15) */
    MULT    MPY, r10, r6
    mov     &RESLO, r8
    mov     &RESHI, &RESLO          /* + ah r (signed) on the high word */
    clr     &RESHI
    mov     @r14+, r11
    MULT    MACS, r11, r6
    RES_MOV r10, r11
    add     #0x4000, r8             /* + 2^14, bits 15..46: v_i */
    adc     r10
    adc     r11
    SHL48   r8, r10, r11
    mov     r7, r9
    call    #.Lps_shift
    mov     r10, r12                /* sat16: fits iff hi = the sign extension of lo */
    mov     r10, r8
    SIGNW   r8
    cmp     r8, r11
    jeq     7f
    mov     #0x7fff, r12
    tst     r11
    jge     7f
    mov     #0x8000, r12
7:  mov     r12, 0(r13)
    incd    r13
    dec     r15
    jnz     6b
    mov     0(r5), r12              /* ḡ in R12, R13, R15 */
    mov     2(r5), r13
    mov     4(r5), r15
    MULT    MPYS, 28(r4), r12       /* ug5 = (u.ḡ + 2^15) >> 16 */
    MULT    MACS, 30(r4), r13
    MULT    MACS, 32(r4), r15
    RES_MOV r10, r11
    add     #0x8000, r10
    adc     r11
    PP_V    r12, 36, 16
    PP_V    r13, 38, 20
    PP_V    r15, 40, 24
    clr     r12                     /* bl = the bit length of |v0| | |v1| | |v2| */
    clr     r13
    mov     r4, r14
    add     #16, r14
    mov     #3, r15
6:  mov     @r14+, r10
    mov     @r14+, r11
    ABS32   r10, r11
    bis     r10, r12
    bis     r11, r13
    dec     r15
    jnz     6b
    mov     #32, r14
    tst     r13
    jnz     1f
    mov     r12, r13
    mov     #16, r14
    tst     r13
    jnz     1f
    clr     r14                     /* v = 0 */
    jmp     3f
1:  cmp     #0x100, r13
    jhs     2f
    swpb    r13
    sub     #8, r14
2:  tst     r13
    jn      3f
    rla     r13
    dec     r14
    jmp     2b
3:  mov     42(r4), r15             /* bl > E + 5: the general case (pf_update) */
    add     #5, r15
    cmp     r14, r15
    jl      .Lpp_general
    sub     #14, r14                /* sv = max(bl - 14, 0) */
    jge     4f
    clr     r14
4:  clr     r7
    sub     r14, r7
    PP_V16  16, r12                 /* v16 */
    PP_V16  20, r13
    PP_V16  24, r15
    mov     46(r4), r6              /* q16 */
    NEGW    r12, r8                 /* -v16 */
    NEGW    r13, r9
    NEGW    r15, r10
    PP_C    2(r6), r8, 4(r6), r9, 6(r6), r10, 0     /* c0 = -(q1 v0 + q2 v1 + q3 v2) */
    PP_C    @r6, r12, 4(r6), r15, 6(r6), r9, 4      /* c1 = q0 v0 + q2 v2 - q3 v1 */
    PP_C    @r6, r13, 6(r6), r12, 2(r6), r10, 8     /* c2 = q0 v1 + q3 v0 - q1 v2 */
    PP_C    @r6, r15, 2(r6), r13, 4(r6), r8, 12     /* c3 = q0 v2 + q1 v1 - q2 v0 */
    MULT    MPYS, r12, r12          /* h = pf_shift(|v16|^2, 2 sv - 1 - 2E) */
    MULT    MACS, r13, r13
    MULT    MACS, r15, r15
    RES_MOV r10, r11
    mov     r14, r9
    sub     42(r4), r9
    mov     r9, r7                  /* sv - E */
    rla     r9
    dec     r9
    call    #.Lps_shift
    mov     r10, r12                /* h in R13:R12 */
    mov     r11, r13
    mov     r5, r15                 /* c = pf_shift(c, sv - E) in place */
    mov     #4, r14
6:  mov     @r15+, r10
    mov     @r15+, r11
    mov     r7, r9
    call    #.Lps_shift
    mov     r10, -4(r15)
    mov     r11, -2(r15)
    dec     r14
    jnz     6b
    mov     44(r4), r15             /* racc = sum dq_i (int16)(floor((c_i + 2^6) / 2^7)) */
    mov     r5, r14
    mov     #4, r7
    clr     &RESLO
    clr     &RESHI
6:  mov     @r15+, r8               /* dq = ((qp + 2^14) & 0x7FFF) - 2^14 (the low word) */
    incd    r15
    add     #0x4000, r8
    and     #0x7fff, r8
    sub     #0x4000, r8
    mov     @r14+, r10
    mov     @r14+, r11
    add     #64, r10                /* bits 7..22 of c + 2^6 */
    adc     r11
    SHL32   r10, r11
    swpb    r10
    mov.b   r10, r10
    swpb    r11
    and     #0xff00, r11
    bis     r11, r10
    MULT    MACS, r8, r10
    dec     r7
    jnz     6b
    mov     &RESHI, r11             /* h += floor((racc + 2^22) / 2^23) = y >> 1 + (y & 1), */
    SAR16   r11, 7                  /* y = floor(racc / 2^22) */
    adc     r11
    mov     r11, r10
    SIGNW   r10
    add     r11, r12
    addc    r10, r13
    mov     44(r4), r15             /* q_post_i = qp_i + c_i - floor((q16_i h + 2^14) / 2^15) */
    mov     r5, r14
    mov     #4, r13
6:  mov     @r6+, r8
    MULT    MPYS, r8, r12
    RES_MOV r10, r11
    add     #0x4000, r10
    adc     r11
    SHL32   r10, r11
    mov     r11, r10                /* its sign extension */
    SIGNW   r10
    mov     @r15+, r8
    mov     @r15+, r9
    add     @r14, r8
    addc    2(r14), r9
    sub     r11, r8
    subc    r10, r9
    mov     r8, 0(r14)
    mov     r9, 2(r14)
    add     #4, r14
    dec     r13
    jnz     6b
    clr     r12
    RESTORE_R4_R10
    ret
.Lpp_general:
    mov     #1, r12
    RESTORE_R4_R10
    ret
    .size dq__pf_post, . - dq__pf_post
/* ---- end engineer C (round 7) ---- */

/* ---- engineer C (round 7): Δ and the e term of the bound --------------------------------
 *
 * uint32_t dq__pf_dl(const int32_t qp[4], const int32_t qm[4], int32_t dl[4], unsigned neg)
 *   pf.c's pf_dl (the model): dl_i = neg ? qp_i + qm_i : qp_i - qm_i (modulo 2^32; exact for
 *   the callers' |Δ_i| < 2^31), returns (max |dl_i| >> 3) + 1 (|.| as uint32, the shift
 *   truncating). R12 = qp, R13 = qm, R14 = dl, R15 = neg; the max in R11:R10.
 */
    .section .text.dq__pf_dl, "ax", @progbits
    .global dq__pf_dl
    .p2align 1
dq__pf_dl:
    PUSH_REGS r10, r9, r8, r7
    clr     r10
    clr     r11
    mov     #4, r9
1:  mov     @r12+, r8
    mov     @r12+, r7
    tst     r15
    jz      2f
    add     @r13+, r8
    addc    @r13+, r7
    jmp     3f
2:  sub     @r13+, r8
    subc    @r13+, r7
3:  mov     r8, 0(r14)
    mov     r7, 2(r14)
    add     #4, r14
    ABS32   r8, r7                  /* |d| */
    cmp     r7, r11                 /* the max (unsigned) */
    jlo     5f
    jne     6f
    cmp     r8, r10
    jhs     6f
5:  mov     r8, r10
    mov     r7, r11
6:  dec     r9
    jnz     1b
    SHR32   r10, r11, 3             /* >> 3, + 1 */
    inc     r10
    adc     r11
    mov     r10, r12
    mov     r11, r13
    POP_REGS r7, r8, r9, r10
    ret
    .size dq__pf_dl, . - dq__pf_dl
/* ---- end engineer C (round 7) ---- */

/* ---- engineer C (round 7): w, -e_v, K.w, then G -----------------------------------------
 *
 * void dq__pf_kwg(int16_t h[14], int16_t G[9], int16_t ah, int16_t w16[3])
 *   pf.c's pf_kwg (the model): w_i = floor((ah u_i + 2^14) / 2^15) (u = h[10..12]; 2^15 - 1
 *   for the one product 2^30) to w16; h[1..3] = -h[4..6]; h[7..9] = rshr15_sat16 of
 *   K.w = e_w w + e_v x w (e_w = h[0], e_v = h[4..6]; three exact MPYS/MACS sums:
 *   e_w w0 + e_y w2 - e_z w1, e_w w1 + e_z w0 - e_x w2, e_w w2 + e_x w1 - e_y w0); then
 *   branches to dq__pf_gmat (R12 = h, R13 = G). w in R5..R7, e_v in R8..R10, e_w in R11;
 *   the two roundings as local subroutines (.Lpk_w, .Lpk_r).
 */
    .section .text.dq__pf_kwg, "ax", @progbits
    .p2align 1
.Lpk_w:                             /* R4 = floor((R14 R4 + 2^14) / 2^15), 2^15 - 1 for 2^30 */
    MULT    MPYS, r14, r4
    RES_MOV r11, r4
    add     #0x4000, r11
    adc     r4
    cmp     #0x4000, r4
    jl      1f
    mov     #0x7fff, r4
    ret
1:  SHL32   r11, r4
    ret
.Lpk_r:                             /* R15 = rshr15_sat16(RES); temporaries R14, R4 */
    RES_MOV r14, r15
    add     #0x4000, r14
    adc     r15
    mov     r15, r4
    rla     r4
    xor     r15, r4
    jn      1f
    SHL32   r14, r15
    ret
1:  tst     r15
    mov     #0x7fff, r15
    jge     2f
    mov     #0x8000, r15
2:  ret
/* w_k = .Lpk_w(u_k) (u_k = h[10 + k], \off = 2k) to \reg and w16[k] (R15) */
    .macro PK_W off, reg
    mov     20+\off(r12), r4
    call    #.Lpk_w
    mov     r4, \reg
    mov     r4, \off(r15)
    .endm
/* h[\off / 2] = -\src (through R11) */
    .macro PK_NEG src, off
    NEGW    \src, r11
    mov     r11, \off(r12)
    .endm
/* h[\off / 2] = rshr15_sat16(e_w a + b c + d e) (e_w in R11) */
    .macro PK_KW a, b, c, d, e, off
    MULT    MPYS, r11, \a
    MULT    MACS, \b, \c
    MULT    MACS, \d, \e
    call    #.Lpk_r
    mov     r15, \off(r12)
    .endm
    .global dq__pf_kwg
dq__pf_kwg:
    SAVE_R4_R10
    PK_W    0, r5                   /* w = a_h u */
    PK_W    2, r6
    PK_W    4, r7
    mov     8(r12), r8              /* e_v, -e_v to h[1..3] */
    mov     10(r12), r9
    mov     12(r12), r10
    PK_NEG  r8, 2
    PK_NEG  r9, 4
    PK_NEG  r10, 6
    mov     @r12, r11               /* e_w */
    PK_KW   r5, r9, r7, 6(r12), r6, 14      /* e_w w0 + e_y w2 - e_z w1 */
    PK_KW   r6, r10, r5, 2(r12), r7, 16     /* e_w w1 + e_z w0 - e_x w2 */
    PK_KW   r7, r8, r6, 4(r12), r5, 18      /* e_w w2 + e_x w1 - e_y w0 */
    RESTORE_R4_R10
    br      #dq__pf_gmat
    .size dq__pf_kwg, . - dq__pf_kwg
/* ---- end engineer C (round 7) ---- */

/* ---- engineer G (round 8): pf_update's per-sample front half --------------------------------
 *
 * uint32_t dq__pf_e(const int32_t qp[4], const int32_t qm[4], int16_t gh[22], int32_t dl[4])
 *   pf.c's pf_e (the model): q̃16 = rshr15_sym16(q̃) to gh[14..17], q⁻16 = rshr15_sym16(q⁻) to
 *   gh[18..21] (Q30 -> Q15, round half up, saturated to ±(2^15 - 1)); t = q̃16* ⊗ q⁻16 (exact
 *   Q30 sums, dq__pf_qconjmul16) in dl; σ = the sign of t_w (neg = t_w < 0); e_w =
 *   rshr15_sym16(|t_w|) to gh[0]; e_v = σ·rshr15_sym16(t_v) to gh[4..6]; σ·q̃16 to gh[14..17]
 *   (negated when neg: exact, |·| <= 2^15 - 1); then Δ and the bound's e term by dq__pf_dl
 *   (dl overwritten). Returns dq__pf_dl's (max|Δ_i| >> 3) + 1 (< 2^29) | neg << 31.
 *   R4 = qp, R5 = qm, R6 = gh, R7 = dl, R8 = neg; .Lpe_q15 converts R14 values from R15 to R11.
 */
    .section .text.dq__pf_e, "ax", @progbits
    .p2align 1
.Lpe_q15:                               /* rshr15_sym16 of R14 int32 at R15 -> int16 at R11 */
1:  mov     @r15+, r12
    mov     @r15+, r13
    add     #0x4000, r12
    adc     r13
    add     #0x4000, r13            /* bits 31, 30 differ iff bit 31 is set now */
    jn      3f
    sub     #0x4000, r13
    SHL32   r12, r13
    cmp     #0x8000, r13
    jne     2f
4:  mov     #0x8001, r13            /* -2^15 -> -(2^15 - 1) */
2:  mov     r13, 0(r11)
    incd    r11
    dec     r14
    jnz     1b
    ret
3:  bit     #0x4000, r13            /* saturate: bit 30 now = the sign */
    mov     #0x7fff, r13
    jz      2b
    jmp     4b
.Lpe_neg:                               /* R14 int16 at R11 negated */
1:  inv     0(r11)
    inc     0(r11)
    incd    r11
    dec     r14
    jnz     1b
    ret
    .global dq__pf_e
    .type dq__pf_e, @function
dq__pf_e:
    PUSH_REGS r8, r7, r6, r5, r4
    mov     r12, r4
    mov     r13, r5
    mov     r14, r6
    mov     r15, r7
    mov     r5, r15                 /* q̃16, q⁻16 */
    mov     r6, r11
    add     #28, r11
    mov     #4, r14
    call    #.Lpe_q15
    mov     r4, r15
    mov     #4, r14
    call    #.Lpe_q15
    mov     r6, r12                 /* t = q̃16* ⊗ q⁻16 in dl */
    add     #28, r12
    mov     r6, r13
    add     #36, r13
    mov     r7, r14
    mov     #1, r15
    call    #dq__pf_qconjmul16
    clr     r8
    tst     2(r7)
    jge     1f
    mov     #1, r8                  /* neg: t_w = -t_w */
    NEG32   0(r7), 2(r7)
1:  mov     r7, r15                 /* e_w, e_v */
    mov     r6, r11
    mov     #1, r14
    call    #.Lpe_q15
    mov     r6, r11
    add     #8, r11
    mov     #3, r14
    call    #.Lpe_q15
    tst     r8
    jz      2f
    mov     r6, r11                 /* σ e_v, σ q̃16 */
    add     #8, r11
    mov     #3, r14
    call    #.Lpe_neg
    add     #14, r11
    mov     #4, r14
    call    #.Lpe_neg
2:  mov     r4, r12                 /* Δ, the e term */
    mov     r5, r13
    mov     r7, r14
    mov     r8, r15
    call    #dq__pf_dl
    tst     r8
    jz      3f
    bis     #0x8000, r13
3:  POP_REGS r4, r5, r6, r7, r8
    ret
    .size dq__pf_e, . - dq__pf_e

/* void dq__pf_ev9(const int16_t sq[4], int32_t dl[4], int32_t ev9[3], int s)
 *   pf.c's pf_ev9 (the model): dm = the low words of pf_shift(dl_i, s) (dq__pf_shiftn mode 1;
 *   here in ev9's words), es = sq* ⊗ dm (dq__pf_qconjmul16 without w, into dl[1..3]; sq = σ·q̃16,
 *   so es = σ·(q̃16* ⊗ Δ)_v exactly), ev9_i = floor(es_i / 2^5) + 2^8.
 */
    .section .text.dq__pf_ev9, "ax", @progbits
    .global dq__pf_ev9
    .type dq__pf_ev9, @function
    .p2align 1
dq__pf_ev9:
    PUSH_REGS r10, r9, r8
    mov     r12, r10
    mov     r13, r9
    mov     r14, r8
    mov     r13, r12                /* dm = (int16) pf_shift(dl, s) at ev9 */
    mov     r14, r13
    mov     #0x104, r14
    call    #dq__pf_shiftn
    mov     r10, r12                /* es = sq* ⊗ dm in dl[1..3] */
    mov     r8, r13
    mov     r9, r14
    clr     r15
    call    #dq__pf_qconjmul16
    add     #4, r9
    mov     #3, r10
1:  mov     @r9+, r12
    mov     @r9+, r13
    SAR32   r12, r13, 5
    add     #256, r12
    adc     r13
    mov     r12, 0(r8)
    mov     r13, 2(r8)
    add     #4, r8
    dec     r10
    jnz     1b
    POP_REGS r8, r9, r10
    ret
    .size dq__pf_ev9, . - dq__pf_ev9
/* ---- end engineer G (round 8) ---- */
