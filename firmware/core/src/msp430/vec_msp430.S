/*
 * vec_msp430.S -- qmath.c's vec16 (dq_vec3_norm16 / dq_vec3_dir: 16-bit mantissas, the optional
 * norm with one Newton step) with its helpers (mant16, bitlen_w, rshr_w) and dq_invsqrt_u16 inline,
 * on the 16x16 multiplier registers (engineer E, round 5). The same values as the portable C
 * (qmath.c, the host and the F5437A build), checked in tests/test_core_meas.py's MSP430 image
 * against host/dipahrs/fixedpoint.py and by the whole-filter MSP430-vs-host bit-exact tests.
 *
 * Linked through libdqrt.a (msp430.mk); called from qmath.c when DQ_VEC_ASM (qmath.h: the
 * DIPAHRS_MUL_ASM build, F1611 MPY16). No interrupt bracket: ISRs must not multiply (mul.h).
 * Convention (clang 14): arguments R12..R15, R11..R15 caller-saved, R4..R10 callee-saved.
 */

#include "mpy16.h"

/* round half up of a 32-bit lo:hi by one bit, clamped to +-(2^15 - 1) (mant16's tail) */
    .macro ROUND16 lo, hi
    inc     \lo
    adc     \hi
    rra     \hi
    rrc     \lo
    cmp     #0x8000, \lo
    jne     91f
    mov     #0x7FFF, \lo
    tst     \hi
    jz      91f
    mov     #0x8001, \lo
91:
    .endm

/* u_i = h_i * z * 2^e (z <= 2^15 unsigned: MPYS sees 0x8000 as -2^15, corrected) */
    .macro UOUT h, off
    MULT    MPYS, \h, r5
    mov     &RESLO, r12
    mov     &RESHI, r7
    tst     r5
    jge     92f
    add     \h, r7
92: tst     r9
    jz      93f
    rla     r12
    rlc     r7
93: mov     r12, \off(r13)
    mov     r7, \off+2(r13)
    .endm

    .macro ABSOR lo, hi
    mov     \lo, r12
    mov     \hi, r15
    ABS32   r12, r15
    bis     r12, r10
    bis     r15, r11
    .endm

/*
 * int32_t dq__msp430_vec16(const int32_t *v, int32_t *u, unsigned want_norm)
 *   qmath.c's vec16 (formats in qmath.h, dq_vec3_norm16): u may be NULL; returns 0 for v = 0,
 *   else |v| (want_norm) or 1.
 */
    .section .text.dq__msp430_vec16, "ax", @progbits
    .global dq__msp430_vec16
    .type   dq__msp430_vec16, @function
dq__msp430_vec16:
    SAVE_R4_R10
    mov     @r12+, r4
    mov     @r12+, r5
    mov     @r12+, r6
    mov     @r12+, r7
    mov     @r12+, r8
    mov     @r12, r9
    clr     r10
    clr     r11
    ABSOR   r4, r5
    ABSOR   r6, r7
    ABSOR   r8, r9
    mov     r10, r12
    bis     r11, r12
    tst     r12                     /* (BIS leaves the flags) */
    jz      .Lv_zero
    /* bl = bit length of m (r15) */
    mov     #16, r15
    tst     r11
    jnz     1f
    mov     r10, r11
    clr     r15
1:  inc     r15
    clrc
    rrc     r11
    jnz     1b
    cmp     #16, r15
    jlo     .Lv_small
    /* h_i = mant16(v_i, bl - 16) */
    mov     r15, r12
    sub     #16, r12
    jz      3f
2:  rra     r5
    rrc     r4
    rra     r7
    rrc     r6
    rra     r9
    rrc     r8
    dec     r12
    jnz     2b
3:  ROUND16 r4, r5
    ROUND16 r6, r7
    ROUND16 r8, r9
    jmp     .Lv_sq
.Lv_small:
    /* h_i = v_i * 2^(15 - bl), exact */
    mov     #15, r12
    sub     r15, r12
    jz      .Lv_sq
4:  rla     r4
    rla     r6
    rla     r8
    dec     r12
    jnz     4b
.Lv_sq:
    /* n2 = sum h_i^2 (< 2^32: the accumulator's low 32 bits) -> r10:r11 */
    MULT    MPYS, r4, r4
    MULT    MACS, r6, r6
    MULT    MACS, r8, r8
    mov     &RESLO, r10
    mov     &RESHI, r11
    clr     r9                      /* e */
    cmp     #0x4000, r11
    jhs     5f
    SHL32   r10, r11, 2
    mov     #1, r9
5:  /* z = dq_invsqrt_u16(m16 = r11 >= 2^14) -> r5 */
    mov     r11, r12
    swpb    r12
    and     #0xFF, r12
    rla     r12
    mov     dq_invsqrt_seed-128(r12), r5    /* z0 */
    MULT    MPY, r5, r5
    mov     &RESLO, r12
    mov     &RESHI, r7
    add     #0x4000, r12
    adc     r7
    rla     r12
    rlc     r7                      /* zz */
    MULT    MPY, r11, r7
    mov     &RESLO, r12
    mov     &RESHI, r7
    add     #0x8000, r12
    adc     r7                      /* xzz < 2^15 */
    rla     r7
    mov     #49152, r12
    sub     r7, r12                 /* h = 3*2^14 - 2*xzz, 0 if negative */
    jc      6f
    clr     r12
6:  MULT    MPY, r5, r12
    mov     &RESLO, r7
    mov     &RESHI, r5
    add     #0x4000, r7
    adc     r5
    rla     r7
    rlc     r5                      /* z1 */
    cmp     #0x8001, r5
    jlo     7f
    mov     #0x8000, r5
7:  tst     r13
    jz      .Lv_nou
    UOUT    r4, 0
    UOUT    r6, 4
    UOUT    r8, 8
.Lv_nou:
    tst     r14
    jnz     .Lv_norm
    mov     #1, r12
    clr     r13
    jmp     .Lv_ret
.Lv_norm:
    /* s0 = min(2^16 - 1, floor(m16 * z / 2^14)) -> r6 */
    MULT    MPY, r11, r5
    mov     &RESLO, r12
    mov     &RESHI, r7
    mov     #-1, r6
    cmp     #0x4000, r7
    jhs     1f
    SHL32   r12, r7, 2
    mov     r7, r6
1:  MULT    MPY, r6, r6
    RES_SUB r10, r11                /* en = n2 - s0^2 */
    SAR32   r10, r11, 6             /* e16 = floor(en / 2^6) */
    MULT    MPYS, r10, r5
    mov     &RESHI, r12             /* ph */
    tst     r5
    jge     2f
    add     r10, r12
2:  .rept   6
    rra     r12
    .endr
    inc     r12
    rra     r12                     /* d = mant16(ph, 6) */
    clr     r7
    SHL32   r6, r7, 2               /* 4 * s0 */
    SEXT32  r12, r11
    add     r12, r6
    addc    r11, r7                 /* s1 = r6:r7 */
    sub     #17, r15
    sub     r9, r15                 /* k = bl - 17 - e */
    tst     r15
    jge     .Lv_left
    inv     r15                     /* -k - 1 */
    jz      5f
4:  clrc
    rrc     r7
    rrc     r6
    dec     r15
    jnz     4b
5:  inc     r6
    adc     r7
    clrc
    rrc     r7
    rrc     r6
    jmp     .Lv_out
.Lv_left:
    jz      .Lv_out
6:  cmp     #0x4000, r7
    jhs     .Lv_sat
    rla     r6
    rlc     r7
    dec     r15
    jnz     6b
.Lv_out:
    mov     r6, r12
    mov     r7, r13
    jmp     .Lv_ret
.Lv_sat:
    mov     #-1, r12
    mov     #0x7FFF, r13
    jmp     .Lv_ret
.Lv_zero:
    tst     r13
    jz      1f
    .irp    k, 0, 2, 4, 6, 8, 10
    clr     \k(r13)
    .endr
1:  clr     r12
    clr     r13
.Lv_ret:
    RESTORE_R4_R10
    ret
    .size   dq__msp430_vec16, .-dq__msp430_vec16
