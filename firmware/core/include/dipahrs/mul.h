/*
 * dipahrs/mul.h -- exact and Q-format multiply primitives.
 *
 * Header-only, C99, depends on <stdint.h> alone. Every function is `static inline`.
 *
 * Implementation, chosen at build time by DIPAHRS_MUL_IMPL:
 *
 *   DIPAHRS_MUL_PORTABLE      plain C on int32_t/int64_t (the host build). Free of
 *                             undefined and implementation-defined behaviour: no signed
 *                             overflow, no shift of a negative value, no right shift of
 *                             a negative value, no out-of-range signed conversion.
 *   DIPAHRS_MUL_MSP430_MPY16  the MSP430x1xx 16x16 hardware multiplier (MSP430F1611: base
 *                             DQ_MPY16_BASE = 0x0130, register offsets in dipahrs/mpy_regs.h,
 *                             the layout's one definition; SLAU049 ch. 7).
 *                             Operands go through volatile pointers; no 64-bit
 *                             arithmetic at all (wider products are built from 16x16
 *                             partial products and a 32-bit accumulator).
 *   DIPAHRS_MUL_MSP430_MPY32  the MSP430F5xx MPY32 block (DQ_MPY32_BASE = 0x04C0 on the
 *                             MSP430F5437A, SLAU208 ch. "32-Bit Hardware Multiplier"),
 *                             driven through its 16-bit-compatible registers, which sit
 *                             at the same offsets from the base as on the F1xx. So this
 *                             is the MPY16 code at another base address. It needs the
 *                             reset state MPYSAT = MPYFRAC = 0 in MPY32CTL0: do not set
 *                             saturation or fractional mode anywhere in the firmware.
 *
 * Default: MPY32 when __MSP430F5437A__ (or __MSP430_HAS_MPY32__) is defined, MPY16 when
 * __MSP430F1611__ (or __MSP430_HAS_MPY__) is defined, PORTABLE otherwise. Any other
 * value of DIPAHRS_MUL_IMPL -- including a misspelled macro name, which the
 * preprocessor reads as 0 -- stops the build with #error, so a test can never silently
 * exercise the wrong path. DIPAHRS_MUL_IMPL_NAME names the selected path as a string.
 *
 * DIPAHRS_MUL_MPY_BASE overrides the multiplier's base address (default 0x0130 for
 * MPY16, 0x04C0 for MPY32). It exists so the MPY32 code can be run on a simulated
 * F1xx multiplier in the tests; firmware leaves it alone.
 *
 * ---- Interrupts ------------------------------------------------------------------
 * The hardware multiplier is one shared peripheral whose mode (the address OP1 was
 * written to) cannot be read back, so it cannot be saved and restored by an interrupt
 * handler. An ISR that multiplies (through these functions OR through a plain `*`,
 * which the compiler turns into a call to __mspabi_mpy*_hw) between a main-line
 * operand write and result read corrupts the main-line result, silently.
 * The rule: **ISRs must not multiply.** If one must, build everything with
 * DIPAHRS_MUL_IRQ_SAFE=1: each MPY16/MPY32 primitive then saves SR, disables
 * interrupts for the few instructions that touch the multiplier (DINT + NOP) and
 * restores SR afterwards (six one-word instructions, about 6 cycles per call). The project's
 * __mspabi_*_hw helpers always do this. The portable path needs nothing.
 *
 * ---- Formats ---------------------------------------------------------------------
 * Qn: a signed integer x represents x / 2^n. "round half up" means floor(p + 1/2) of
 * the exact product p, i.e. floor((a*b + 2^(n-1)) / 2^n) in integers: ties go toward
 * +infinity (-0.5 -> 0, +0.5 -> 1). "Saturated" means clamped to [MIN, MAX] of the
 * result type. All results are exact functions of the inputs: the three
 * implementations agree bit for bit (tested against Python integers).
 */
#ifndef DIPAHRS_MUL_H
#define DIPAHRS_MUL_H

#include <stdint.h>
#include "dipahrs/mpy_regs.h" /* DQ_MPY16_BASE, DQ_MPY32_BASE, DQ_MPY_ADDR */
#define DIPAHRS_MUL_PORTABLE 1
#define DIPAHRS_MUL_MSP430_MPY16 2
#define DIPAHRS_MUL_MSP430_MPY32 3

#ifndef DIPAHRS_MUL_IMPL
#if defined(__MSP430F5437A__) || defined(__MSP430_HAS_MPY32__)
#define DIPAHRS_MUL_IMPL DIPAHRS_MUL_MSP430_MPY32
#elif defined(__MSP430F1611__) || defined(__MSP430_HAS_MPY__)
#define DIPAHRS_MUL_IMPL DIPAHRS_MUL_MSP430_MPY16
#else
#define DIPAHRS_MUL_IMPL DIPAHRS_MUL_PORTABLE
#endif
#endif

#if DIPAHRS_MUL_IMPL == DIPAHRS_MUL_PORTABLE
#define DIPAHRS_MUL_IMPL_NAME "portable"
#elif DIPAHRS_MUL_IMPL == DIPAHRS_MUL_MSP430_MPY16
#define DIPAHRS_MUL_IMPL_NAME "msp430-mpy16"
#ifndef DIPAHRS_MUL_MPY_BASE
#define DIPAHRS_MUL_MPY_BASE DQ_MPY16_BASE
#endif
#elif DIPAHRS_MUL_IMPL == DIPAHRS_MUL_MSP430_MPY32
#define DIPAHRS_MUL_IMPL_NAME "msp430-mpy32"
#ifndef DIPAHRS_MUL_MPY_BASE
#define DIPAHRS_MUL_MPY_BASE DQ_MPY32_BASE
#endif
#else
#error "DIPAHRS_MUL_IMPL must be DIPAHRS_MUL_PORTABLE, DIPAHRS_MUL_MSP430_MPY16 or DIPAHRS_MUL_MSP430_MPY32"
#endif

#if DIPAHRS_MUL_IMPL != DIPAHRS_MUL_PORTABLE && !defined(__MSP430__)
#error "DIPAHRS_MUL_IMPL selects an MSP430 hardware multiplier but the target is not an MSP430"
#endif

/* 1 when the multiplier sits at its part's standard base (DQ_MPY16_BASE for MPY16,
 * DQ_MPY32_BASE for MPY32): the assembly kernels are assembled for those bases only. */
#define DIPAHRS_MUL_AT_STD_BASE                                                             \
    ((DIPAHRS_MUL_IMPL == DIPAHRS_MUL_MSP430_MPY16 && DIPAHRS_MUL_MPY_BASE == DQ_MPY16_BASE) || \
     (DIPAHRS_MUL_IMPL == DIPAHRS_MUL_MSP430_MPY32 && DIPAHRS_MUL_MPY_BASE == DQ_MPY32_BASE))

/* DQ_FORCE_INLINE: the one- and few-instruction helpers are always inlined on the MSP430
 * (the port builds the core with -fno-inline to keep the Q30 products and every larger
 * routine out of line: 40 KB instead of 74 KB of code), so that constant shift counts
 * and the 16x16 products stay inline. -DDIPAHRS_NO_FORCE_INLINE turns it off (smaller,
 * slower). Results are the same either way. */
#if defined(__MSP430__) && !defined(DIPAHRS_NO_FORCE_INLINE)
#define DQ_FORCE_INLINE static inline __attribute__((always_inline))
#else
#define DQ_FORCE_INLINE static inline
#endif

/* DQ_COLD: set-up, rest-calibration, validation and API functions (run once per
 * configuration or outside the per-sample path). On the MSP430 they are optimised for size
 * (clang: minsize + cold; GCC: cold, which implies -Os for the function) while the per-sample
 * path keeps the build's -Os and forced inlining; nothing on the host. Results are the same
 * either way (an optimisation attribute, no change of arithmetic). -DDIPAHRS_NO_COLD turns it
 * off. */
#if defined(__MSP430__) && !defined(DIPAHRS_NO_COLD) && defined(__clang__)
#define DQ_COLD __attribute__((minsize, cold))
#elif defined(__MSP430__) && !defined(DIPAHRS_NO_COLD) && defined(__GNUC__)
#define DQ_COLD __attribute__((cold))
#else
#define DQ_COLD
#endif

#ifndef DIPAHRS_MUL_IRQ_SAFE
#define DIPAHRS_MUL_IRQ_SAFE 0
#endif
#if DIPAHRS_MUL_IRQ_SAFE != 0 && DIPAHRS_MUL_IRQ_SAFE != 1
#error "DIPAHRS_MUL_IRQ_SAFE must be 0 or 1"
#endif

/* ================================================================================ */
#if DIPAHRS_MUL_IMPL == DIPAHRS_MUL_PORTABLE

/* floor(x / 2^s) for any int64_t x, 0 < s < 63, without shifting a negative value:
 * shift the value offset by 2^63 (always non-negative as uint64) and remove the offset.
 * The result is in range of int64_t by construction. */
static inline int64_t dq__floor_shr64(int64_t x, unsigned s)
{
    uint64_t biased = (uint64_t)x + UINT64_C(0x8000000000000000);
    uint64_t shifted = biased >> s;           /* = floor(x / 2^s) + 2^(63 - s) */
    uint64_t offset = UINT64_C(1) << (63u - s);
    return (shifted >= offset) ? (int64_t)(shifted - offset)
                               : -(int64_t)(offset - shifted);
}

static inline int32_t dq__sat_s32(int64_t x)
{
    return (x > INT32_MAX) ? INT32_MAX : ((x < INT32_MIN) ? INT32_MIN : (int32_t)x);
}

static inline int32_t dq_mul_s16(int16_t a, int16_t b)
{
    return (int32_t)a * (int32_t)b;
}

static inline uint32_t dq_mul_u16(uint16_t a, uint16_t b)
{
    return (uint32_t)a * (uint32_t)b;
}

static inline int32_t dq_mul_s16_u16(int16_t a, uint16_t b)
{
    return (int32_t)a * (int32_t)b;
}

static inline int16_t dq_mul_s16_q15(int16_t a, int16_t b)
{
    int64_t r = dq__floor_shr64((int64_t)a * b + 16384, 15u);
    return (r > INT16_MAX) ? INT16_MAX : (int16_t)r;  /* only -1 * -1 overflows */
}

static inline int32_t dq_mul_s32_s16_q15(int32_t a, int16_t b)
{
    return dq__sat_s32(dq__floor_shr64((int64_t)a * b + (INT64_C(1) << 14), 15u));
}

static inline int32_t dq_mul_s32_s32_q30(int32_t a, int32_t b)
{
    return dq__sat_s32(dq__floor_shr64((int64_t)a * b + (INT64_C(1) << 29), 30u));
}

static inline int32_t dq_mul_s32_s32_q31(int32_t a, int32_t b)
{
    return dq__sat_s32(dq__floor_shr64((int64_t)a * b + (INT64_C(1) << 30), 31u));
}

static inline int64_t dq_mul_s32_s32_s64(int32_t a, int32_t b)
{
    return (int64_t)a * b;
}

static inline int32_t dq_mul_s32_s32_rshr(int32_t a, int32_t b, unsigned n)
{
    return dq__sat_s32(dq__floor_shr64((int64_t)a * b + (INT64_C(1) << (n - 1u)), n));
}

static inline int32_t dq_sum_q30(const int32_t *a, const int32_t *b, unsigned n, unsigned neg)
{
    int64_t s = INT64_C(1) << 13;
    unsigned i;
    for (i = 0; i < n; i++) {
        int64_t t = dq__floor_shr64((int64_t)a[i] * b[i], 16u);     /* |t| <= 2^46 */
        s = (((neg >> i) & 1u) != 0u) ? s - t : s + t;
    }
    return dq__sat_s32(dq__floor_shr64(s, 14u));
}

/* ================================================================================ */
#else /* MSP430 hardware multiplier, MPY16 or the MPY32's 16-bit-compatible registers */

/* The code below relies on what this target's compilers (clang, msp430-elf-gcc) define:
 * two's-complement conversions and arithmetic right shifts of signed values. */

#define DQ__MPY (*(volatile uint16_t *)DQ_MPY_ADDR(DIPAHRS_MUL_MPY_BASE, MPY)) /* OP1, unsigned */
#define DQ__MPYS (*(volatile uint16_t *)DQ_MPY_ADDR(DIPAHRS_MUL_MPY_BASE, MPYS)) /* OP1, signed */
#define DQ__MAC (*(volatile uint16_t *)DQ_MPY_ADDR(DIPAHRS_MUL_MPY_BASE, MAC)) /* OP1, unsigned MAC */
#define DQ__MACS (*(volatile uint16_t *)DQ_MPY_ADDR(DIPAHRS_MUL_MPY_BASE, MACS)) /* OP1, signed MAC */
#define DQ__OP2 (*(volatile uint16_t *)DQ_MPY_ADDR(DIPAHRS_MUL_MPY_BASE, OP2)) /* write starts it */
#define DQ__RESLO (*(volatile uint16_t *)DQ_MPY_ADDR(DIPAHRS_MUL_MPY_BASE, RESLO))
#define DQ__RESHI (*(volatile uint16_t *)DQ_MPY_ADDR(DIPAHRS_MUL_MPY_BASE, RESHI))
#define DQ__SUMEXT (*(volatile uint16_t *)DQ_MPY_ADDR(DIPAHRS_MUL_MPY_BASE, SUMEXT))

/* Results are read with absolute addressing (&RESLO), which SLAU049 allows right after
 * the OP2 write; never through a pointer held in a register (indirect mode needs one
 * instruction in between). The volatile absolute accesses above keep it that way. */

#if DIPAHRS_MUL_IRQ_SAFE
typedef uint16_t dq__irqstate_t;
static inline dq__irqstate_t dq__irq_save(void)
{
    dq__irqstate_t sr;
    __asm__ __volatile__("mov r2, %0\n\tdint\n\tnop" : "=r"(sr) : : "memory");
    return sr;
}
static inline void dq__irq_restore(dq__irqstate_t sr)
{
    __asm__ __volatile__("nop\n\tmov %0, r2\n\tnop" : : "r"(sr) : "memory");
}
#define DQ__IRQ_SAVE() dq__irqstate_t dq__sr = dq__irq_save()
#define DQ__IRQ_RESTORE() dq__irq_restore(dq__sr)
#else
#define DQ__IRQ_SAVE() ((void)0)
#define DQ__IRQ_RESTORE() ((void)0)
#endif

DQ_FORCE_INLINE int32_t dq__join(uint16_t hi, uint16_t lo)
{
    return (int32_t)(((uint32_t)hi << 16) | lo);
}

DQ_FORCE_INLINE int32_t dq_mul_s16(int16_t a, int16_t b)
{
    uint16_t lo, hi;
    DQ__IRQ_SAVE();
    DQ__MPYS = (uint16_t)a;
    DQ__OP2 = (uint16_t)b;
    lo = DQ__RESLO;
    hi = DQ__RESHI;
    DQ__IRQ_RESTORE();
    return dq__join(hi, lo);
}

DQ_FORCE_INLINE uint32_t dq_mul_u16(uint16_t a, uint16_t b)
{
    uint16_t lo, hi;
    DQ__IRQ_SAVE();
    DQ__MPY = a;
    DQ__OP2 = b;
    lo = DQ__RESLO;
    hi = DQ__RESHI;
    DQ__IRQ_RESTORE();
    return ((uint32_t)hi << 16) | lo;
}

DQ_FORCE_INLINE int32_t dq_mul_s16_u16(int16_t a, uint16_t b)
{
    /* unsigned product of the bit patterns, minus b * 2^16 when a < 0 */
    uint16_t lo, hi;
    DQ__IRQ_SAVE();
    DQ__MPY = (uint16_t)a;
    DQ__OP2 = b;
    lo = DQ__RESLO;
    hi = DQ__RESHI;
    DQ__IRQ_RESTORE();
    if (a < 0) {
        hi = (uint16_t)(hi - b);
    }
    return dq__join(hi, lo);
}

/* The rounding/shift tails are a few lines of assembly: the carry chain (ADD/ADC) and
 * the multi-word left shift (RLA/RLC) are one instruction per word there, while C
 * needs compares and 15-step shifts for the same thing. */

DQ_FORCE_INLINE int16_t dq_mul_s16_q15(int16_t a, int16_t b)
{
    uint16_t lo, hi;
    DQ__IRQ_SAVE();
    DQ__MPYS = (uint16_t)a;
    DQ__OP2 = (uint16_t)b;
    lo = DQ__RESLO;
    hi = DQ__RESHI;
    DQ__IRQ_RESTORE();
    /* Y = p + 2^14 (fits int32 since |p| <= 2^30); result = bits 15..30 of Y */
    __asm__("add #0x4000, %0\n\tadc %1" : "+r"(lo), "+r"(hi));
    if ((int16_t)hi >= 0x4000) {
        return INT16_MAX;                   /* only (-1) * (-1) = +1 gets here */
    }
    __asm__("rla %0\n\trlc %1" : "+r"(lo), "+r"(hi));
    return (int16_t)hi;
}

static inline int32_t dq_mul_s32_s16_q15(int32_t a, int16_t b)
{
    /* a = ah * 2^16 + al (ah signed, al unsigned), ub = b's bit pattern.
     * a*b = al*b + ah*b * 2^16, al*b = al*ub - (b < 0 ? al * 2^16 : 0), so
     * a*b = H * 2^16 + L with L = low word of al*ub and
     *   H = high word of al*ub + ah*b - (b < 0 ? al : 0)        (fits int32).
     * One MACS computes high(al*ub) + ah*b after preloading RES with high(al*ub). */
    uint16_t al = (uint16_t)a;
    uint16_t ah = (uint16_t)((uint32_t)a >> 16);
    uint16_t l, hlo, hhi;
    uint16_t corr = (b < 0) ? al : 0u;
    DQ__IRQ_SAVE();
    DQ__MPY = al;
    DQ__OP2 = (uint16_t)b;
    l = DQ__RESLO;
    DQ__RESLO = DQ__RESHI;
    DQ__RESHI = 0;
    DQ__MACS = ah;
    DQ__OP2 = (uint16_t)b;
    hlo = DQ__RESLO;
    hhi = DQ__RESHI;
    DQ__IRQ_RESTORE();
    /* H -= corr; Y = H * 2^16 + L + 2^14 */
    __asm__("sub %3, %1\n\tsubc #0, %2\n\tadd #0x4000, %0\n\tadc %1\n\tadc %2"
            : "+r"(l), "+r"(hlo), "+r"(hhi) : "r"(corr));
    /* result = bits 15..46 of Y; fits int32 iff H in [-2^30, 2^30) */
    if ((int16_t)hhi >= 0x4000) {
        return INT32_MAX;
    }
    if ((int16_t)hhi < -0x4000) {
        return INT32_MIN;
    }
    __asm__("rla %0\n\trlc %1\n\trlc %2" : "+r"(l), "+r"(hlo), "+r"(hhi));
    return dq__join(hhi, hlo);
}

/* The signed 64-bit product a*b from four 16x16 products on the MPY, bits 16..63 as w3:w2:w1;
 * KEEP_W0 is a statement run right after the first product, e.g. `(w0) = DQ__RESLO` to keep
 * bits 0..15 too, or `(void)0` to drop them (their carry is kept either way). The unsigned
 * 32x32 product, then the two's-complement correction -(a<0 ? b : 0) - (b<0 ? a : 0) on bits
 * 32..63. */
#define DQ__MUL_S32_S32_COLS(a, b, KEEP_W0, w1, w2, w3)                                    \
    do {                                                                               \
        uint16_t al_ = (uint16_t)(a), ah_ = (uint16_t)((uint32_t)(a) >> 16);          \
        uint16_t bl_ = (uint16_t)(b), bh_ = (uint16_t)((uint32_t)(b) >> 16);          \
        uint16_t cl_ = 0u, ch_ = 0u;                                                   \
        DQ__IRQ_SAVE();                                                                \
        DQ__MPY = al_;          /* column 0: al*bl, only its high word is kept */     \
        DQ__OP2 = bl_;                                                                 \
        KEEP_W0;                /* bits 0..15, or nothing */                          \
        DQ__RESLO = DQ__RESHI;                                                         \
        DQ__RESHI = 0;                                                                 \
        DQ__MAC = al_;          /* column 1: + al*bh (cannot carry out of 32 bits) */ \
        DQ__OP2 = bh_;                                                                 \
        DQ__MAC = ah_;          /* + ah*bl (may carry: SUMEXT = 1) */                 \
        DQ__OP2 = bl_;                                                                 \
        (w1) = DQ__RESLO;                                                              \
        DQ__RESLO = DQ__RESHI;  /* column 2: carry word + SUMEXT * 2^16 + ah*bh */    \
        DQ__RESHI = DQ__SUMEXT;                                                        \
        DQ__MAC = ah_;                                                                 \
        DQ__OP2 = bh_;                                                                 \
        (w2) = DQ__RESLO;                                                              \
        (w3) = DQ__RESHI;                                                              \
        DQ__IRQ_RESTORE();                                                             \
        if ((int16_t)ah_ < 0) {                                                        \
            cl_ = bl_;                                                                 \
            ch_ = bh_;                                                                 \
        }                                                                              \
        __asm__("sub %2, %0\n\tsubc %3, %1" : "+r"(w2), "+r"(w3) : "r"(cl_), "r"(ch_)); \
        cl_ = 0u;                                                                      \
        ch_ = 0u;                                                                      \
        if ((int16_t)bh_ < 0) {                                                        \
            cl_ = al_;                                                                 \
            ch_ = ah_;                                                                 \
        }                                                                              \
        __asm__("sub %2, %0\n\tsubc %3, %1" : "+r"(w2), "+r"(w3) : "r"(cl_), "r"(ch_)); \
    } while (0)

/* Bits 16..63 of a*b (w3:w2:w1); the exact product w3:w2:w1:w0. */
#define DQ__MUL_S32_S32_TOP48(a, b, w1, w2, w3) DQ__MUL_S32_S32_COLS(a, b, (void)0, w1, w2, w3)
#define DQ__MUL_S32_S32_ALL64(a, b, w0, w1, w2, w3) DQ__MUL_S32_S32_COLS(a, b, (w0) = DQ__RESLO, w1, w2, w3)

/* ---- engineer E (wip/asm): assembly kernels ------------------------------------
 * On the F1611 (MPY16 at 0x0130, clang, DIPAHRS_MUL_IRQ_SAFE == 0) the Q30 product and the
 * Q30 sum of products are hand-written assembly (firmware/core/src/msp430/qmath_msp430.S,
 * linked through libdqrt.a): the same exact results as the C below (and the portable C),
 * about half the cycles. -DDIPAHRS_MUL_NO_ASM keeps the C. The MPY32 build keeps the C.
 * DIPAHRS_MUL_ASM (0/1) tells the C which (qmath.c's quat_sums uses it too). */
#if DIPAHRS_MUL_IMPL == DIPAHRS_MUL_MSP430_MPY16 && DIPAHRS_MUL_MPY_BASE == DQ_MPY16_BASE && \
    DIPAHRS_MUL_IRQ_SAFE == 0 && defined(__clang__) && !defined(DIPAHRS_MUL_NO_ASM)
#define DIPAHRS_MUL_ASM 1
#else
#define DIPAHRS_MUL_ASM 0
#endif
#if DIPAHRS_MUL_ASM
/* floor((a*b + 2^29) / 2^30) saturated (= dq_mul_s32_s32_q30) */
int32_t dq__msp430_mul_q30(int32_t a, int32_t b);
/* the sum of dq_sum_q30 with ctl = neg | (1 << n), 1 <= n <= 14 */
int32_t dq__msp430_sum_q30(const int32_t *a, const int32_t *b, unsigned ctl);
/* out[k] = dq_sum_q30(a, (b[0^k], b[1^k], b[2^k], b[3^k]), 4, neg[k]), k = 0..3; out may
 * alias a or b (qmath.c's quaternion products) */
void dq__msp430_quat_sums(const int32_t *a, const int32_t *b, const uint8_t *neg, int32_t *out);
#endif

#if DIPAHRS_MUL_ASM
DQ_FORCE_INLINE int32_t dq_mul_s32_s32_q30(int32_t a, int32_t b)
{
    return dq__msp430_mul_q30(a, b);
}
#else
static inline int32_t dq_mul_s32_s32_q30(int32_t a, int32_t b)
{
    uint16_t w1, w2, w3;
    DQ__MUL_S32_S32_TOP48(a, b, w1, w2, w3);
    /* Y = p + 2^29; result = bits 30..61 of Y; fits iff bits 61..63 agree */
    __asm__("add #0x2000, %0\n\tadc %1\n\tadc %2" : "+r"(w1), "+r"(w2), "+r"(w3));
    if ((int16_t)w3 >= 0x2000) {
        return INT32_MAX;
    }
    if ((int16_t)w3 < -0x2000) {
        return INT32_MIN;
    }
    __asm__("rla %0\n\trlc %1\n\trlc %2\n\trla %0\n\trlc %1\n\trlc %2"
            : "+r"(w1), "+r"(w2), "+r"(w3));
    return dq__join(w3, w2);
}
#endif /* DIPAHRS_MUL_ASM */

static inline int32_t dq_mul_s32_s32_q31(int32_t a, int32_t b)
{
    uint16_t w1, w2, w3;
    DQ__MUL_S32_S32_TOP48(a, b, w1, w2, w3);
    /* Y = p + 2^30; result = bits 31..62 of Y; fits iff bits 62, 63 agree, which fails
     * only for INT32_MIN * INT32_MIN (the product's lower bound -2^62 + 2^31 fits) */
    __asm__("add #0x4000, %0\n\tadc %1\n\tadc %2" : "+r"(w1), "+r"(w2), "+r"(w3));
    if ((int16_t)w3 >= 0x4000) {
        return INT32_MAX;
    }
    __asm__("rla %0\n\trlc %1\n\trlc %2" : "+r"(w1), "+r"(w2), "+r"(w3));
    return dq__join(w3, w2);
}

/* The exact product: four 16x16 products (MPY/MAC), assembled into an int64 (moves). */
static inline int64_t dq_mul_s32_s32_s64(int32_t a, int32_t b)
{
    uint16_t w0, w1, w2, w3;
    DQ__MUL_S32_S32_ALL64(a, b, w0, w1, w2, w3);
    return (int64_t)(((uint64_t)(((uint32_t)w3 << 16) | w2) << 32) | (((uint32_t)w1 << 16) | w0));
}

/* General shift, 1 <= n <= 62, no 64-bit arithmetic.
 * n >= 17: Y = floor(p / 2^16) = hi·2^16 + lo from the 48-bit top (hi signed, |hi| <= 2^30
 * since |p| <= 2^62), m = n − 16 in [1, 46]; adding 2^(n−1) to p adds 2^(m−1) to Y (a
 * multiple of 2^16), and floor(Y' / 2^m) is
 *   m <= 16: hi'·2^(16−m) + (lo' >> m)   (saturated: fits iff −2^(15+m) <= hi' < 2^(15+m))
 *   m >  16: floor(hi' / 2^(m−16)), hi' = hi + 2^(m−17) <= 2^30 + 2^29   (always fits)
 * n <= 16: the exact product w3:w2:w1:w0 + 2^(n−1) (carry chain), result bits n..n+31;
 * it fits iff H = w3:w2 (signed) is in [−2^(n−1), 2^(n−1)). */
static inline int32_t dq_mul_s32_s32_rshr(int32_t a, int32_t b, unsigned n)
{
    uint16_t w0, w1, w2, w3;
    uint32_t hi;
    unsigned m;
    if (n <= 16u) {
        uint16_t add = (uint16_t)(1u << (n - 1u));
        int32_t h;
        DQ__MUL_S32_S32_ALL64(a, b, w0, w1, w2, w3);
        __asm__("add %4, %0\n\tadc %1\n\tadc %2\n\tadc %3"
                : "+r"(w0), "+r"(w1), "+r"(w2), "+r"(w3) : "r"(add));
        h = (int32_t)(((uint32_t)w3 << 16) | w2);
        if (h >= ((int32_t)1 << (n - 1u))) return INT32_MAX;
        if (h < -((int32_t)1 << (n - 1u))) return INT32_MIN;
        if (n == 16u) return (int32_t)(((uint32_t)w2 << 16) | w1);
        return (int32_t)(((((uint32_t)w2 << 16) | w1) << (16u - n)) | (uint32_t)(w0 >> n));
    }
    DQ__MUL_S32_S32_TOP48(a, b, w1, w2, w3);
    hi = ((uint32_t)w3 << 16) | w2;
    m = n - 16u;
    if (m <= 16u) {
        /* Y' = Y + 2^(m−1) as w3:w2:w1 (carry chain); hi' = w3:w2 fits iff
         * −2^(m−1) <= w3 < 2^(m−1) (w2 is unsigned), one 16-bit shift gives both the
         * addend and the bound; the result, bits m..m+31 of Y', is w3:w2 after 16 − m
         * one-bit left shifts of the 48-bit word (RLA/RLC/RLC: no 32-bit variable shift
         * helper calls) */
        uint16_t add = (uint16_t)(1u << (m - 1u));
        unsigned k;
        __asm__("add %3, %0\n\tadc %1\n\tadc %2" : "+r"(w1), "+r"(w2), "+r"(w3) : "r"(add));
        if (m == 16u) return dq__join(w3, w2);
        if ((int16_t)w3 >= (int16_t)add) return INT32_MAX;
        if ((int16_t)w3 < -(int16_t)add) return INT32_MIN;
        for (k = 16u - m; k != 0u; k--) {
            __asm__("rla %0\n\trlc %1\n\trlc %2" : "+r"(w1), "+r"(w2), "+r"(w3));
        }
        return dq__join(w3, w2);
    }
    hi += (uint32_t)1 << (m - 17u);
    return (int32_t)hi >> (m - 16u);              /* arithmetic on this target: floor */
}

/* Sum of products, one rounding: Y = 2^13 + Σ ±(bits 16..63 of a_i·b_i) in a 4-word
 * accumulator (ADD/ADDC or SUB/SUBC chains), result = bits 14..45 of Y; it fits iff bits
 * 45..63 agree. */
DQ_FORCE_INLINE int32_t dq_sum_q30(const int32_t *a, const int32_t *b, unsigned n, unsigned neg)
{
#if DIPAHRS_MUL_ASM
    if (n >= 1u && n <= 14u) {     /* n is a constant at every call: the test folds away */
        return dq__msp430_sum_q30(a, b, (neg & ((1u << n) - 1u)) | (1u << n));
    }
#endif
    {
    uint16_t y0 = 0x2000u, y1 = 0u, y2 = 0u, y3 = 0u;
    unsigned i;
    for (i = 0; i < n; i++) {
        uint16_t w1, w2, w3, w4;
        DQ__MUL_S32_S32_TOP48(a[i], b[i], w1, w2, w3);
        /* w4 = sign extension of w3: carry = bit 15, w4 = C − 1, inverted */
        __asm__("mov %1, %0\n\trla %0\n\tsubc %0, %0\n\tinv %0" : "=&r"(w4) : "r"(w3));
        if ((neg & 1u) != 0u) {
            __asm__("sub %4, %0\n\tsubc %5, %1\n\tsubc %6, %2\n\tsubc %7, %3"
                    : "+r"(y0), "+r"(y1), "+r"(y2), "+r"(y3) : "r"(w1), "r"(w2), "r"(w3), "r"(w4));
        } else {
            __asm__("add %4, %0\n\taddc %5, %1\n\taddc %6, %2\n\taddc %7, %3"
                    : "+r"(y0), "+r"(y1), "+r"(y2), "+r"(y3) : "r"(w1), "r"(w2), "r"(w3), "r"(w4));
        }
        neg >>= 1;
    }
    if (y3 == 0u) {
        if (y2 >= 0x2000u) return INT32_MAX;
    } else if (y3 == 0xFFFFu) {
        if (y2 < 0xE000u) return INT32_MIN;
    } else {
        return ((y3 & 0x8000u) != 0u) ? INT32_MIN : INT32_MAX;
    }
    __asm__("rla %0\n\trlc %1\n\trlc %2\n\trla %0\n\trlc %1\n\trlc %2"
            : "+r"(y0), "+r"(y1), "+r"(y2));
    return dq__join(y2, y1);
    }
}

#undef DQ__MUL_S32_S32_TOP48
#undef DQ__MUL_S32_S32_ALL64
#undef DQ__MUL_S32_S32_COLS
/* DQ__IRQ_SAVE / DQ__IRQ_RESTORE stay defined: pf.c's multiplier-register sums use the same
 * interrupt bracket (DIPAHRS_MUL_IRQ_SAFE). */

#endif /* implementation */

/* ---- engineer C (round 7): one three-product dot for pf.c and measure.c -----------------
 * dq_dot3_s16(a0, b0, a1, b1, a2, b2) = a0·b0 + a1·b1 + a2·b2 of int16 operands (each product
 * exact, Q(m)·Q(n) -> Q(m+n)), the exact int32 sum: no rounding, no saturation -- the caller
 * keeps every partial sum inside int32 (pf.c: |Σ| < 2^31 by its block exponent; measure.c:
 * < 2^30.6). On the MSP430 multiplier (MPY16, or the MPY32's 16-bit-compatible registers) one
 * MPYS/MACS chain accumulating in RESHI:RESLO inside the interrupt bracket above; portable C
 * (dq_mul_s16) elsewhere. (It replaces pf.c's dot3_s16 and measure.c's mdot3, the same code.) */
#if DIPAHRS_MUL_IMPL == DIPAHRS_MUL_PORTABLE
static inline int32_t dq_dot3_s16(int16_t a0, int16_t b0, int16_t a1, int16_t b1, int16_t a2, int16_t b2)
{
    return dq_mul_s16(a0, b0) + dq_mul_s16(a1, b1) + dq_mul_s16(a2, b2);
}
#else
DQ_FORCE_INLINE int32_t dq_dot3_s16(int16_t a0, int16_t b0, int16_t a1, int16_t b1, int16_t a2, int16_t b2)
{
    uint16_t lo, hi;
    DQ__IRQ_SAVE();
    DQ__MPYS = (uint16_t)a0; DQ__OP2 = (uint16_t)b0;
    DQ__MACS = (uint16_t)a1; DQ__OP2 = (uint16_t)b1;
    DQ__MACS = (uint16_t)a2; DQ__OP2 = (uint16_t)b2;
    lo = DQ__RESLO; hi = DQ__RESHI;
    DQ__IRQ_RESTORE();
    return dq__join(hi, lo);
}
#endif
/* ---- end engineer C (round 7) ---- */

#endif /* DIPAHRS_MUL_H */
