/*
 * mspabi_hw.c -- the multiply helpers clang 14 calls when a hardware multiplier is
 * selected: -mhwmult=16bit (what -mmcu=msp430f1611 implies) -> __mspabi_mpy{i,l,ll}_hw,
 * -mhwmult=f5series -> __mspabi_mpy{i,l,ll}_f5hw.
 *
 * One source for both: compiled with -DDQ_RT_SUFFIX=_hw -DDQ_RT_MPY_BASE=0x0130 (F1xx
 * MPY) and with -DDQ_RT_SUFFIX=_f5hw -DDQ_RT_MPY_BASE=0x04C0 (the F5xx MPY32, through
 * its 16-bit-compatible registers at the same offsets -- the layout is
 * dipahrs/mpy_regs.h's, shared with mul.h and the assembly kernels; MPY32CTL0 must stay at its
 * reset value: no saturation, no fractional mode). The tests also build the _f5hw
 * code at base 0x0130 to run it on mspdebug's simulated F1xx multiplier.
 *
 * Each helper disables interrupts while it owns the multiplier and restores SR
 * afterwards, because the compiler may emit these calls anywhere -- including code an
 * ISR interrupts. (The inline primitives of dipahrs/mul.h leave that choice to
 * DIPAHRS_MUL_IRQ_SAFE; see the interrupt rule there.)
 *
 * Conventions (clang 14): mpyi a R12, b R13 -> R12; mpyl a R12:R13, b R14:R15 ->
 * R12:R13; mpyll_hw/_f5hw take a in R12..R15 and b on the stack (the ordinary
 * convention -- unlike the software __mspabi_mpyll, see mspabi_ll.S) -> R12..R15.
 * Must be compiled with -mhwmult=none: nothing here may call another helper.
 */
#include <stdint.h>

#include "dipahrs/mpy_regs.h"

#ifndef DQ_RT_SUFFIX
#error "define DQ_RT_SUFFIX (_hw or _f5hw)"
#endif
#ifndef DQ_RT_MPY_BASE
#error "define DQ_RT_MPY_BASE (DQ_MPY16_BASE 0x0130 or DQ_MPY32_BASE 0x04C0)"
#endif

#define DQ_CAT2(a, b) a##b
#define DQ_CAT(a, b) DQ_CAT2(a, b)
#define DQ_MPYI DQ_CAT(__mspabi_mpyi, DQ_RT_SUFFIX)
#define DQ_MPYL DQ_CAT(__mspabi_mpyl, DQ_RT_SUFFIX)
#define DQ_MPYLL DQ_CAT(__mspabi_mpyll, DQ_RT_SUFFIX)

/* the registers used here, at DQ_RT_MPY_BASE (layout: dipahrs/mpy_regs.h) */
#define DQ_RT_REG(reg) (*(volatile uint16_t *)DQ_MPY_ADDR(DQ_RT_MPY_BASE, reg))
#define MPY DQ_RT_REG(MPY)
#define MAC DQ_RT_REG(MAC)
#define OP2 DQ_RT_REG(OP2)
#define RESLO DQ_RT_REG(RESLO)
#define RESHI DQ_RT_REG(RESHI)
#define SUMEXT DQ_RT_REG(SUMEXT)

static inline uint16_t irq_save(void)
{
    uint16_t sr;
    __asm__ __volatile__("mov r2, %0\n\tdint\n\tnop" : "=r"(sr) : : "memory");
    return sr;
}

static inline void irq_restore(uint16_t sr)
{
    __asm__ __volatile__("nop\n\tmov %0, r2\n\tnop" : : "r"(sr) : "memory");
}

int16_t DQ_MPYI(int16_t a, int16_t b);
int32_t DQ_MPYL(int32_t a, int32_t b);
int64_t DQ_MPYLL(int64_t a, int64_t b);

int16_t DQ_MPYI(int16_t a, int16_t b)
{
    uint16_t sr = irq_save();
    uint16_t r;
    MPY = (uint16_t)a;           /* the low word is the same for signed and unsigned */
    OP2 = (uint16_t)b;
    r = RESLO;
    irq_restore(sr);
    return (int16_t)r;
}

int32_t DQ_MPYL(int32_t a, int32_t b)
{
    /* low 32 bits of a*b: al*bl + ((al*bh + ah*bl) mod 2^16) * 2^16 */
    uint16_t al = (uint16_t)a, ah = (uint16_t)((uint32_t)a >> 16);
    uint16_t bl = (uint16_t)b, bh = (uint16_t)((uint32_t)b >> 16);
    uint16_t lo, hi;
    uint16_t sr = irq_save();
    MPY = al;
    OP2 = bl;
    lo = RESLO;
    RESLO = RESHI;
    MAC = al;
    OP2 = bh;
    MAC = ah;
    OP2 = bl;
    hi = RESLO;
    irq_restore(sr);
    return (int32_t)(((uint32_t)hi << 16) | lo);
}

typedef union {
    int64_t s;
    uint16_t w[4]; /* little endian: w[0] = least significant */
} dq_w64;

int64_t DQ_MPYLL(int64_t a, int64_t b)
{
    /* column by column: column k = sum of a_i * b_j with i + j = k, accumulated in the
     * multiplier's 32-bit RES; SUMEXT gives each MAC's carry out of 32 bits, which is
     * worth 2^16 in the next column's RESHI. Column 3 needs only its low word. */
    dq_w64 x, y, r;
    uint16_t c, sr;
    x.s = a;
    y.s = b;
    sr = irq_save();
    MPY = x.w[0];                 /* column 0 */
    OP2 = y.w[0];
    r.w[0] = RESLO;
    RESLO = RESHI;                /* column 1 */
    RESHI = 0;
    MAC = x.w[0];
    OP2 = y.w[1];
    c = SUMEXT;
    MAC = x.w[1];
    OP2 = y.w[0];
    c = (uint16_t)(c + SUMEXT);
    r.w[1] = RESLO;
    RESLO = RESHI;                /* column 2 */
    RESHI = c;
    MAC = x.w[0];
    OP2 = y.w[2];
    MAC = x.w[1];
    OP2 = y.w[1];
    MAC = x.w[2];
    OP2 = y.w[0];
    r.w[2] = RESLO;
    RESLO = RESHI;                /* column 3, low word only */
    MAC = x.w[0];
    OP2 = y.w[3];
    MAC = x.w[1];
    OP2 = y.w[2];
    MAC = x.w[2];
    OP2 = y.w[1];
    MAC = x.w[3];
    OP2 = y.w[0];
    r.w[3] = RESLO;
    irq_restore(sr);
    return r.s;
}
