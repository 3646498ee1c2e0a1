/*
 * rot_msp430.S -- the Q15 rotation matrix and the 16-bit block-exponent rotation of
 * qmath.c's end block (engineer B, round 3) on the MPY16 register file (SLAU049 ch. 7).
 * The same values as the portable C beside them (dq_rotmat14, dq_rot16 in qmath.c; Python
 * models dipahrs.fixedpoint.rotmat14 / rot16), checked directly in tests/test_core_rot.py's
 * MSP430 image and by the whole-filter MSP430-vs-host bit-exact tests.
 *
 * Linked through libdqrt.a (msp430.mk, engineer B's block); called from qmath.c when
 * DIPAHRS_MUL_ASM (mul.h: F1611, MPY16 at 0x0130, no IRQ-safe build). They do not disable
 * interrupts: ISRs must not multiply (mul.h's rule).
 * Convention (clang 14): arguments R12..R15, R11..R15 caller-saved, R4..R10 callee-saved.
 */

#include "mpy16.h"

/*
 * Internal helpers (not ABI functions): .Lq15 converts R15:R14 to sat16(floor((x + 2^14) /
 * 2^15)) in R15 (x < 2^31 - 2^14); .Lq15x4: the four int32 at R12 (R12 advanced) to R4..R7.
 * Both clobber R14, R15 only.
 */
    .section .text.dq__msp430_rot_helpers, "ax", @progbits
.Lq15x4:
    call    #.Lq15ld
    mov     r15, r4
    call    #.Lq15ld
    mov     r15, r5
    call    #.Lq15ld
    mov     r15, r6
    call    #.Lq15ld
    mov     r15, r7
    ret
.Lq15ld:
    mov     @r12+, r14
    mov     @r12+, r15
.Lq15:
    add     #0x4000, r14
    adc     r15
    cmp     #0x4000, r15            /* >= 2^30: 32767 */
    jge     1f
    cmp     #0xC000, r15            /* < -2^30: -32768 */
    jl      2f
    rla     r14
    rlc     r15
    ret
1:  mov     #0x7FFF, r15
    ret
2:  mov     #0x8000, r15
    ret

/* off(r13) <- floor((h + 2^14) / 2^15) of the half entry h = r15:r14 (|h| <= 2^29 + 2^17:
 * no saturation; bits 15..30 after one left shift) */
    .macro FIN14 off
    add     #0x4000, r14
    adc     r15
    rla     r14
    rlc     r15
    mov     r15, \off(r13)
    .endm

/* a pair of off-diagonal entries: P = a*b, Q = c*d; offm(r13) <- P - Q, offp(r13) <- P + Q */
    .macro PAIR a, b, c, d, offm, offp
    MULT    MPYS, \a, \b
    mov     &RESLO, r8
    mov     &RESHI, r9
    MULT    MPYS, \c, \d
    mov     r8, r14
    mov     r9, r15
    RES_SUB r14, r15
    FIN14   \offm
    RES_ADD r8, r9
    mov     r8, r14
    mov     r9, r15
    FIN14   \offp
    .endm

/* a diagonal entry: off(r13) <- 2^29 - (a*a + b*b) */
    .macro DIAG a, b, off
    MULT    MPYS, \a, \a
    MULT    MACS, \b, \b
    clr     r14
    mov     #0x2000, r15
    RES_SUB r14, r15
    FIN14   \off
    .endm

/*
 * void dq__msp430_rotmat14(const int32_t q[4], int16_t r[9])   R12 = q, R13 = r (Q14)
 *   w, x, y, z (Q15) in R4..R7; R8:R9 the first product of a pair.
 */
    .section .text.dq__msp430_rotmat14, "ax", @progbits
    .global dq__msp430_rotmat14
    .type dq__msp430_rotmat14, @function
dq__msp430_rotmat14:
    PUSH_REGS r9, r8, r7, r6, r5, r4
    call    #.Lq15x4
    PAIR    r5, r6, r4, r7, 2, 6    /* r01 = xy - wz, r10 = xy + wz */
    PAIR    r5, r7, r4, r6, 12, 4   /* r20 = xz - wy, r02 = xz + wy */
    PAIR    r6, r7, r4, r5, 10, 14  /* r12 = yz - wx, r21 = yz + wx */
    DIAG    r6, r7, 0               /* r00 = 1 - 2(yy + zz) */
    DIAG    r5, r7, 8               /* r11 = 1 - 2(xx + zz) */
    DIAG    r5, r6, 16              /* r22 = 1 - 2(xx + yy) */
    POP_REGS r4, r5, r6, r7, r8, r9
    ret
    .size dq__msp430_rotmat14, . - dq__msp430_rotmat14

    .section .rodata.dq__msp430_rot_zero, "a", @progbits
    .p2align 1
.Lzero32:
    .word   0, 0, 0, 0, 0, 0
.Lpow2:
    .word   1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192, 16384, 32768

/* vl, vh = bits 0..13 (>= 0), bits 14..29 of the int32 at off(r13), halved first (floor) when
 * r10 != 0; uses r11 */
    .macro SPLIT off, vl, vh
    mov     \off(r13), \vl
    mov     \off+2(r13), \vh
    tst     r10
    jz      1f
    rra     \vh
    rrc     \vl
1:  mov     \vl, r11
    SHL32   r11, \vh, 2
    and     #0x3FFF, \vl
    .endm

/* r10 = 1 if the int32 at off(r13) is outside [-2^29, 2^29); uses r8 */
    .macro RANGE off
    mov     \off+2(r13), r8
    add     #0x2000, r8
    cmp     #0x4000, r8
    jlo     1f
    mov     #1, r10
1:
    .endm

/*
 * void dq__msp430_rot16(const int16_t m[9], const int32_t v[3], int32_t out[3], unsigned ctl)
 *   R12 = m, R13 = v, R14 = out (may alias v: v is split first), R15 = ctl (q = ctl & 0xFF,
 *   14..30; bit 8: add v). h = 1 when some v_i is outside [-2^29, 2^29) (then v' = floor(v/2),
 *   else v' = v); v'_j = vh_j 2^14 + vl_j (vh = bits 14..29, vl = bits 0..13), A = sum m vl,
 *   B = sum m vh (MPYS/MACS, modulo 2^32), G = B + floor((A + 2^(q-1)) / 2^14) (modulo 2^32),
 *   d = floor(G / 2^(q-14)) * 2^h (k = q - 14 >= 2: the multiplier's floor(G 2^(16-k) / 2^16)),
 *   out = [v +] d. vl in R4..R6, vh in R7..R9; frame: 0(SP) 2^(q-1) low word, 2 its high word,
 *   4 h, 6 2^(16-k) (0 for k = 0; 2^15 for k = 1: one shift), 8 the end of m; R13 = v, or a
 *   zero vector when not adding.
 */
    .section .text.dq__msp430_rot16, "ax", @progbits
    .global dq__msp430_rot16
    .type dq__msp430_rot16, @function
dq__msp430_rot16:
    SAVE_R4_R10
    clr     r10
    RANGE   0
    RANGE   4
    RANGE   8
    SPLIT   0, r4, r7
    SPLIT   4, r5, r8
    SPLIT   8, r6, r9
    mov     r12, r11
    add     #18, r11
    push    r11                     /* the end of m */
    mov.b   r15, r11
    sub     #14, r11                /* k = q - 14: 2^(16-k) for k >= 1, 0 for k = 0 */
    tst     r11
    jz      1f
    sub     #16, r11
    inv     r11
    inc     r11
    rla     r11
    mov     .Lpow2(r11), r11
1:  push    r11
    push    r10                     /* h */
    mov.b   r15, r11
    dec     r11                     /* q - 1 */
    clr     r10
    cmp     #16, r11
    jhs     1f
    rla     r11
    mov     .Lpow2(r11), r10        /* 2^(q-1) = 0:lo */
    clr     r11
    jmp     2f
1:  sub     #16, r11
    rla     r11
    mov     .Lpow2(r11), r11        /* = hi:0 */
2:  push    r11
    push    r10
    bit     #0x100, r15
    jnz     .Lrot_row
    mov     #.Lzero32, r13
.Lrot_row:
    MULT    MPYS, @r12, r4          /* A = sum m vl */
    MULT    MACS, 2(r12), r5
    MULT    MACS, 4(r12), r6
    mov     &RESLO, r10
    mov     &RESHI, r11
    MULT    MPYS, @r12, r7          /* B = sum m vh */
    MULT    MACS, 2(r12), r8
    MULT    MACS, 4(r12), r9
    add     #6, r12
    add     @r1, r10                /* A + 2^(q-1), then its bits 14.. (sign-extended) */
    addc    2(r1), r11
    mov     r11, r15
    rla     r15
    subc    r15, r15
    inv     r15
    SHL48   r10, r11, r15, 2
    RES_ADD r11, r15                /* G */
    mov     6(r1), r10              /* floor(G / 2^k) */
    tst     r10
    jz      2f
    cmp     #0x8000, r10
    jne     5f
    rra     r15
    rrc     r11
    jmp     2f
5:  MULT    MPY, r11, r10           /* k >= 2: G 2^(16-k) / 2^16 as (lo(G) m >> 16) + hi(G) m */
    mov     &RESHI, &RESLO
    clr     &RESHI
    MULT    MACS, r15, r10
    mov     &RESLO, r11
    mov     &RESHI, r15
2:  tst     4(r1)
    jz      3f
    rla     r11
    rlc     r15
3:  add     @r13+, r11
    addc    @r13+, r15
    mov     r11, 0(r14)
    mov     r15, 2(r14)
    add     #4, r14
    cmp     8(r1), r12
    jne     .Lrot_row
    add     #10, r1
    RESTORE_R4_R10
    ret
    .size dq__msp430_rot16, . - dq__msp430_rot16

/* C = a1*b1 + a2*b2 - a3*b3 - a4*b4 (exact int32), reg <- floor((C + 2^15) / 2^16);
 * uses r12, r13 */
    .macro CMAC a1, b1, a2, b2, a3, b3, a4, b4, reg
    MULT    MPYS, \a1, \b1
    MULT    MACS, \a2, \b2
    mov     &RESLO, r12
    mov     &RESHI, r13
    MULT    MPYS, \a3, \b3
    MULT    MACS, \a4, \b4
    RES_SUB r12, r13
    rla     r12
    adc     r13
    push    r13
    .endm

/* r8 = floor((P + 2^(K-1)) / 2^K) of the product (sum) P in the multiplier (|P| < 2^30):
 * hi = floor(P / 2^16) + 2^(K-17) (r14; K >= 17), then floor(hi / 2^(K-16)) as the high word of
 * hi * 2^(32-K) (r15, <= 2^15 - 1: K >= 18) */
    .section .text.dq__msp430_rot_helpers, "ax", @progbits
.Lso2:
    mov     &RESHI, r8
    add     r14, r8
    MULT    MPYS, r8, r15
    mov     &RESHI, r8
    ret

/*
 * unsigned dq__msp430_lpc16(const int32_t qp[4], const int32_t qm[4], int16_t e[9])
 *   R12 = qp (q+), R13 = qm (q-), R14 = e. qmath.c's dq_lpc16: the near-identity matrix
 *   E = R(c) - I of c = q+ (x) q-* in units of 2^-(K-1) and the dq_rot16 control word.
 *   d = q+ - q- is kept in e[0..7] (e is unspecified when 0 or 0xFFFF is returned);
 *   Q15 q- in R4..R7, md in R8..R11, sd in R15, mc in R4..R6.
 */
    .section .text.dq__msp430_lpc16, "ax", @progbits
    .global dq__msp430_lpc16
    .type dq__msp430_lpc16, @function
dq__msp430_lpc16:
    SAVE_R4_R10
    push    r14                     /* e at 2(SP), qm at 0(SP) */
    push    r13
    clr     r10                     /* |d_0| | ... | |d_3| in r11:r10 */
    clr     r11
    mov     #4, r9
1:  mov     @r12+, r6
    mov     @r12+, r7
    sub     @r13+, r6
    subc    @r13+, r7
    mov     r6, 0(r14)
    mov     r7, 2(r14)
    add     #4, r14
    ABS32   r6, r7
    bis     r6, r10
    bis     r7, r11
    dec     r9
    jnz     1b
    cmp     #0x40, r11              /* max |d_i| >= 2^22: the exact path */
    jhs     .Llpc_far
    mov     r10, r9
    bis     r11, r9                 /* (BIS sets no flags) */
    tst     r9
    jz      .Llpc_none              /* d = 0 */
    mov     @r1, r12
    call    #.Lq15x4                /* Q15 q- in R4..R7 */
    clr     r15                     /* sd: max |d_i| < 2^(14 + sd) */
.Llpc_exp:
    tst     r11
    jnz     .Llpc_inc
    cmp     #0x4000, r10
    jlo     .Llpc_mant
.Llpc_inc:
    clrc
    rrc     r11
    rrc     r10
    inc     r15
    jmp     .Llpc_exp
.Llpc_mant:
    mov     2(r1), r12              /* md_i = floor((d_i + 2^(sd-1)) / 2^sd), pushed */
    mov     #4, r9
1:  mov     @r12+, r13
    mov     @r12+, r14
    mov     r15, r8
    tst     r8
    jz      4f
    dec     r8
    jz      3f
2:  rra     r14
    rrc     r13
    dec     r8
    jnz     2b
3:  inc     r13
    adc     r14
    rra     r14
    rrc     r13
4:  push    r13
    dec     r9
    jnz     1b
    pop     r11                     /* md_z */
    pop     r10
    pop     r9
    pop     r8                      /* md_w */
    /* c_x = pw mdx + py mdz - mdw px - mdy pz, c_y = pw mdy + pz mdx - mdw py - mdz px,
     * c_z = pw mdz + px mdy - mdw pz - mdx py; mc pushed */
    CMAC    r4, r9, r6, r11, r8, r5, r10, r7
    CMAC    r4, r10, r7, r9, r8, r6, r11, r5
    CMAC    r4, r11, r5, r10, r8, r7, r9, r6
    pop     r6                      /* mc_z */
    pop     r5
    pop     r4                      /* mc_x */
    mov     r4, r8
    bis     r5, r8
    bis     r6, r8
    tst     r8
    jz      .Llpc_none              /* mc = 0 */
    mov     2(r1), r7               /* e */
    mov     #28, r12                /* q = K - 1 = 28 - sd */
    sub     r15, r12
    mov     r15, r9                 /* 2^(K-17) = 2^(12-sd), 2^(32-K) = 2^(3+sd) */
    sub     #12, r9
    inv     r9
    inc     r9
    rla     r9
    mov     .Lpow2(r9), r14
    add     #3, r15
    rla     r15
    mov     .Lpow2(r15), r15
    MULT    MPYS, r5, r5            /* E00 = -rshr(yy + zz, K) */
    MULT    MACS, r6, r6
    call    #.Lso2
    inv     r8
    inc     r8
    mov     r8, 0(r7)
    MULT    MPYS, r4, r4            /* E11 = -rshr(xx + zz, K) */
    MULT    MACS, r6, r6
    call    #.Lso2
    inv     r8
    inc     r8
    mov     r8, 8(r7)
    MULT    MPYS, r4, r4            /* E22 = -rshr(xx + yy, K) */
    MULT    MACS, r5, r5
    call    #.Lso2
    inv     r8
    inc     r8
    mov     r8, 16(r7)
    MULT    MPYS, r4, r5            /* E01 = rshr(xy, K) - mc_z, E10 = + mc_z */
    call    #.Lso2
    mov     r8, r9
    sub     r6, r8
    mov     r8, 2(r7)
    add     r6, r9
    mov     r9, 6(r7)
    MULT    MPYS, r4, r6            /* E02 = rshr(xz, K) + mc_y, E20 = - mc_y */
    call    #.Lso2
    mov     r8, r9
    add     r5, r8
    mov     r8, 4(r7)
    sub     r5, r9
    mov     r9, 12(r7)
    MULT    MPYS, r5, r6            /* E12 = rshr(yz, K) - mc_x, E21 = + mc_x */
    call    #.Lso2
    mov     r8, r9
    sub     r4, r8
    mov     r8, 10(r7)
    add     r4, r9
    mov     r9, 14(r7)
    bis     #0x100, r12
    jmp     .Llpc_ret
.Llpc_far:
    mov     #0xFFFF, r12
    jmp     .Llpc_ret
.Llpc_none:
    clr     r12
.Llpc_ret:
    add     #4, r1
    RESTORE_R4_R10
    ret
    .size dq__msp430_lpc16, . - dq__msp430_lpc16
