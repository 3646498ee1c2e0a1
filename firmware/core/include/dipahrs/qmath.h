/* dipahrs/qmath.h — Q-format primitives of the fixed-point core (see docs/FIXED_POINT.md).
 *
 * Formats used throughout (int32 unless said otherwise):
 *   Q30  quaternions, unit vectors, rotation matrices, fractions (1.0 = 2^30)
 *   BA   binary angle: int32, 2^31 = π rad (wraps modulo 2π for free in uint32 arithmetic)
 *   Q15  int16 mantissas in the particle loop
 * Each routine states its input/output formats, rounding and saturation. Right shifts of
 * negative numbers never use >> on a signed value (implementation-defined in C99): dq_asr32
 * gives the documented floor semantics.
 */
#ifndef DIPAHRS_QMATH_H
#define DIPAHRS_QMATH_H

#include <stdint.h>
#include <stdbool.h>
#include "dipahrs/mul.h"

#define DQ_ONE_Q30 ((int32_t)1 << 30)

/* DQ_SHARED: the larger helpers below are static inline on the host; on the MSP430 (the core
 * is built with -fno-inline there) they are ordinary functions defined once, in qmath.c
 * (DQ_QMATH_IMPL), instead of one copy per file: the same code, less flash. */
#if defined(__MSP430__)
#define DQ_SHARED
#if defined(DQ_QMATH_IMPL)
#define DQ_SHARED_DEFINE 1
#else
#define DQ_SHARED_DEFINE 0
#endif
#else
#define DQ_SHARED static inline
#define DQ_SHARED_DEFINE 1
#endif

/* ---- shifts and conversions (exact semantics, no UB) ------------------------------------ */

/* int64 → int32, saturated. */
#if DQ_SHARED_DEFINE
DQ_SHARED int32_t dq_sat32(int64_t x)
{
    /* fits iff bits 31..63 agree: both upper 16-bit words equal 0 − bit 31, tested word by
     * word (clang 14 turned the two 64-bit compares into about 60 MSP430 instructions) */
    uint64_t u = (uint64_t)x;
    uint32_t lo = (uint32_t)u;
    uint16_t w2 = (uint16_t)(u >> 32), w3 = (uint16_t)(u >> 48);
    uint16_t sx = (((uint16_t)(lo >> 16) & 0x8000u) != 0u) ? 0xFFFFu : 0u;
    if ((uint16_t)(w2 ^ sx) == 0u && (uint16_t)(w3 ^ sx) == 0u) {
        return (lo <= (uint32_t)INT32_MAX) ? (int32_t)lo : -(int32_t)(~lo) - 1;
    }
    return ((w3 & 0x8000u) != 0u) ? INT32_MIN : INT32_MAX;
}
#else
int32_t dq_sat32(int64_t x);
#endif

/* floor(x / 2^n) of an int64, 0 <= n <= 62 (never right-shifts a negative value). */
#if DQ_SHARED_DEFINE
DQ_SHARED int64_t dq_floor_shr64(int64_t x, unsigned n)
{
#if defined(__MSP430__)
    /* round 6 (engineer B, wip/fset): on the two 32-bit words, the high one shifted
     * arithmetically (m = its sign mask, (hi ^ m) >> k ^ m), the low one taking the high word's
     * bits: the same values with 32-bit shifts only (no __lshrdi3 in the image) */
    uint64_t u = (uint64_t)x;
    uint32_t lo = (uint32_t)u, hi = (uint32_t)(u >> 32);
    uint32_t m = 0u - (hi >> 31);
    if (n >= 32u) {
        lo = ((hi ^ m) >> (n - 32u)) ^ m;
        hi = m;
    } else if (n != 0u) {
        lo = (lo >> n) | (hi << (32u - n));
        hi = ((hi ^ m) >> n) ^ m;
    }
    u = ((uint64_t)hi << 32) | lo;
    return (m != 0u) ? -(int64_t)(~u) - 1 : (int64_t)u;      /* two's complement, no UB */
#else
    return (x >= 0) ? (x >> n) : -(int64_t)((((uint64_t)(-(x + 1))) >> n) + 1u);
#endif
}
#else
int64_t dq_floor_shr64(int64_t x, unsigned n);
#endif

/* uint32 → int32 two's-complement reinterpretation (well defined, unlike a plain cast). */
DQ_FORCE_INLINE int32_t dq_u2s32(uint32_t x)
{
    return (x <= (uint32_t)INT32_MAX) ? (int32_t)x : -(int32_t)(~x) - 1;
}

/* floor(x / 2^n), 1 <= n <= 31, of an int64 x >= 0 whose result is < 2^32: the two 32-bit
 * halves shifted separately (no 64-bit shift; constant n gives constant 32-bit shifts). */
DQ_FORCE_INLINE uint32_t dq_u64_shr_to_u32(uint64_t x, unsigned n)
{
    return ((uint32_t)(x >> 32) << (32u - n)) | ((uint32_t)x >> n);
}

/* floor(x / 2^n), 0 <= n <= 31 (an arithmetic right shift): for x < 0, ~x = −x − 1 >= 0 is
 * shifted as unsigned and complemented back; branch-free. */
DQ_FORCE_INLINE int32_t dq_asr32(int32_t x, unsigned n)
{
    uint32_t m = 0u - ((uint32_t)x >> 31);
    return dq_u2s32(((((uint32_t)x) ^ m) >> n) ^ m);
}

#if defined(__MSP430__)
#ifndef DQ_RSHR_K_MIN
#define DQ_RSHR_K_MIN 12u
#endif
/* dq_rshr32 for a compile-time n in [DQ_RSHR_K_MIN, 16] on the MSP430 (same values):
 * Y = x + 2^(n−1) as a sign-extended 48-bit word ext:hi:lo (carry chain), the result is
 * bits n..n+31 of Y = ext:hi after 16 − n one-bit left shifts (RLA/RLC/RLC) — about a dozen
 * instructions where clang 14's constant 32-bit shift took 30 or more. */
DQ_FORCE_INLINE int32_t dq__rshr32_k(int32_t x, unsigned n)
{
    uint16_t lo = (uint16_t)(uint32_t)x, hi = (uint16_t)((uint32_t)x >> 16), ext;
    uint16_t add = (uint16_t)(1u << (n - 1u));
    unsigned k;
    __asm__("mov %1, %0\n\trla %0\n\tsubc %0, %0\n\tinv %0" : "=&r"(ext) : "r"(hi));
    __asm__("add %3, %0\n\tadc %1\n\tadc %2" : "+r"(lo), "+r"(hi), "+r"(ext) : "r"(add));
    for (k = 16u - n; k != 0u; k--) {
        __asm__("rla %0\n\trlc %1\n\trlc %2" : "+r"(lo), "+r"(hi), "+r"(ext));
    }
    return (int32_t)(((uint32_t)ext << 16) | hi);     /* two's complement on this target */
}

/* The same for a compile-time n in [8, 11]: Y = x + 2^(n−1) (48-bit), Y / 2^8 by byte swaps
 * (fits 32 bits), then n − 8 one-bit arithmetic right shifts (RRA/RRC). */
DQ_FORCE_INLINE int32_t dq__rshr32_b(int32_t x, unsigned n)
{
    uint16_t lo = (uint16_t)(uint32_t)x, hi = (uint16_t)((uint32_t)x >> 16), ext, t;
    uint16_t add = (uint16_t)(1u << (n - 1u));
    unsigned k;
    __asm__("mov %1, %0\n\trla %0\n\tsubc %0, %0\n\tinv %0" : "=&r"(ext) : "r"(hi));
    __asm__("add %3, %0\n\tadc %1\n\tadc %2" : "+r"(lo), "+r"(hi), "+r"(ext) : "r"(add));
    __asm__("swpb %0\n\tmov.b %0, %0\n\tswpb %1\n\tmov %1, %3\n\tand #0xff00, %3\n\tbis %3, %0\n\t"
            "mov.b %1, %1\n\tswpb %2\n\tand #0xff00, %2\n\tbis %2, %1"
            : "+r"(lo), "+r"(hi), "+r"(ext), "=&r"(t));
    for (k = n - 8u; k != 0u; k--) {
        __asm__("rra %1\n\trrc %0" : "+r"(lo), "+r"(hi));
    }
    return (int32_t)(((uint32_t)hi << 16) | lo);      /* two's complement on this target */
}
#endif

/* floor((x + 2^(n−1)) / 2^n), 1 <= n <= 31: round half up, without overflow. */
DQ_FORCE_INLINE int32_t dq_rshr32(int32_t x, unsigned n)
{
#if defined(__MSP430__)
    if (__builtin_constant_p(n) && n >= DQ_RSHR_K_MIN && n <= 16u) return dq__rshr32_k(x, n);
    if (__builtin_constant_p(n) && n >= 8u && n < DQ_RSHR_K_MIN) return dq__rshr32_b(x, n);
#endif
    /* y = floor(x / 2^(n−1)); floor((y + 1) / 2) = floor((x + 2^(n−1)) / 2^n), no overflow */
    int32_t y = dq_asr32(x, n - 1u);
    return dq_asr32(y, 1u) + (int32_t)((uint32_t)y & 1u);
}

/* x · 2^n saturated to int32, 0 <= n <= 31. */
#if DQ_SHARED_DEFINE
DQ_SHARED int32_t dq_asl32_sat(int32_t x, unsigned n)
{
#if defined(__MSP430__)
    /* round 6 (engineer B, wip/fset): n doublings, each checked (2x fits iff −2^30 <= x < 2^30):
     * x·2^n fits iff every partial x·2^k does, so the same values (n >= 31: the sign's limit, 0
     * for 0) in ~60 B instead of 222 (the variable 32-bit shifts and their compares); ~14
     * cycles a step, off the F1611's per-sample path */
    for (; n != 0u && x != 0; n--) {
        if (x >= ((int32_t)1 << 30)) return INT32_MAX;
        if (x < -((int32_t)1 << 30)) return INT32_MIN;
        x = dq_u2s32((uint32_t)x << 1);
    }
    return x;
#else
    int32_t lim;
    if (n == 0u) return x;
    if (n >= 31u) return (x > 0) ? INT32_MAX : ((x < 0) ? INT32_MIN : 0);
    lim = (int32_t)(INT32_MAX >> n);
    if (x > lim) return INT32_MAX;
    if (x < -lim - 1) return INT32_MIN;
    return dq_u2s32((uint32_t)x << n);
#endif
}
#else
int32_t dq_asl32_sat(int32_t x, unsigned n);
#endif

/* Signed shift: s >= 0 multiplies by 2^s (saturated), s < 0 divides by 2^-s rounding half up
 * (s >= -62). */
#if DQ_SHARED_DEFINE
DQ_SHARED int32_t dq_shift32(int32_t x, int s)
{
    if (s >= 0) return dq_asl32_sat(x, (unsigned)s);
    if (s < -31) return 0;
    return dq_rshr32(x, (unsigned)(-s));
}
#else
int32_t dq_shift32(int32_t x, int s);
#endif

/* |x| as uint32 (|INT32_MIN| = 2^31 is representable). */
DQ_FORCE_INLINE uint32_t dq_abs32(int32_t x)
{
    return (x < 0) ? (0u - (uint32_t)x) : (uint32_t)x;
}

/* Q30 value → Q15 int16, rounded half up, saturated to [−32768, 32767]. */
static inline int16_t dq_q30_to_q15(int32_t x)
{
    int32_t r = dq_rshr32(x, 15);
    return (int16_t)((r > INT16_MAX) ? INT16_MAX : ((r < INT16_MIN) ? INT16_MIN : r));
}

/* floor((a·b + 2^(n−1)) / 2^n) for 1 <= n <= 62, saturated to int32 (general-shift product;
 * used outside the particle loop). */
#if DQ_SHARED_DEFINE
DQ_SHARED int32_t dq_mul_s32_s32_shr(int32_t a, int32_t b, unsigned n)
{
#if defined(__MSP430__) && DIPAHRS_MUL_IMPL != DIPAHRS_MUL_PORTABLE
    /* round 6 (engineer B, wip/fset): off the per-sample path (set-up, calibration finish, rare
     * branches), so in sign-magnitude form for flash (~200 B instead of mul.h's 544-byte
     * dq_mul_s32_s32_rshr): P = |a|·|b| exact as four 16-bit words w3:w2:w1:w0 (MPY, MAC
     * columns); the negative sign rounds −P half up: floor((−P + 2^(n−1)) / 2^n) = −R with
     * R = floor((P − 1 + 2^(n−1)) / 2^n) (P > 0), so P' = P − [−]; then R =
     * floor((floor(P' / 2^(n−1)) + 1) / 2) (word moves for 16 bits, one-bit RRC steps, the +1 and
     * the last halving as an ADD/ADC and RRC chain); R saturated to INT32_MAX (+) or 2^31 (−).
     * The same values. */
    /* round 7 (engineer F): the magnitudes by INV/INC/ADC under a sign test, the sign from the
     * high words' XOR, the results' tests and negation on the words */
#define DQ_ABS32W_ "tst %1\n\tjge 1f\n\tinv %0\n\tinv %1\n\tinc %0\n\tadc %1\n1:"
    uint16_t al = (uint16_t)(uint32_t)a, ah = (uint16_t)((uint32_t)a >> 16);
    uint16_t bl = (uint16_t)(uint32_t)b, bh = (uint16_t)((uint32_t)b >> 16);
    const bool ng = ((ah ^ bh) & 0x8000u) != 0u;
    uint16_t w0, w1, w2, w3;
    unsigned k = n - 1u;
    __asm__(DQ_ABS32W_ : "+r"(al), "+r"(ah));
    __asm__(DQ_ABS32W_ : "+r"(bl), "+r"(bh));
#undef DQ_ABS32W_
    DQ__IRQ_SAVE();
    DQ__MPY = al;
    DQ__OP2 = bl;
    w0 = DQ__RESLO;
    DQ__RESLO = DQ__RESHI;
    DQ__RESHI = 0;
    DQ__MAC = al;
    DQ__OP2 = bh;
    DQ__MAC = ah;
    DQ__OP2 = bl;
    w1 = DQ__RESLO;
    DQ__RESLO = DQ__RESHI;
    DQ__RESHI = DQ__SUMEXT;
    DQ__MAC = ah;
    DQ__OP2 = bh;
    w2 = DQ__RESLO;
    w3 = DQ__RESHI;
    DQ__IRQ_RESTORE();
    if (ng) {
        if ((w0 | w1 | w2 | w3) == 0u) return 0;
        __asm__("sub #1, %0\n\tsubc #0, %1\n\tsubc #0, %2\n\tsubc #0, %3"
                : "+r"(w0), "+r"(w1), "+r"(w2), "+r"(w3));
    }
    for (; k >= 16u; k -= 16u) { w0 = w1; w1 = w2; w2 = w3; w3 = 0u; }
    for (; k != 0u; k--) {
        __asm__("clrc\n\trrc %3\n\trrc %2\n\trrc %1\n\trrc %0" : "+r"(w0), "+r"(w1), "+r"(w2), "+r"(w3));
    }
    __asm__("add #1, %0\n\tadc %1\n\tadc %2\n\tadc %3\n\tclrc\n\trrc %3\n\trrc %2\n\trrc %1\n\trrc %0"
            : "+r"(w0), "+r"(w1), "+r"(w2), "+r"(w3));
    if ((w2 | w3) != 0u || w1 >= 0x8000u) return ng ? INT32_MIN : INT32_MAX;   /* R >= 2^31 */
    if (ng) __asm__("inv %0\n\tinv %1\n\tinc %0\n\tadc %1" : "+r"(w0), "+r"(w1));
    return dq_u2s32(((uint32_t)w1 << 16) | w0);
#else
    return dq_mul_s32_s32_rshr(a, b, n);     /* mul.h: portable int64 (or the MPY's 48-bit top) */
#endif
}
#else
int32_t dq_mul_s32_s32_shr(int32_t a, int32_t b, unsigned n);
#endif

/* Saturating int32 add. */
#if DQ_SHARED_DEFINE
DQ_SHARED int32_t dq_add_sat32(int32_t a, int32_t b)
{
    return dq_sat32((int64_t)a + b);
}
#else
int32_t dq_add_sat32(int32_t a, int32_t b);
#endif

/* Number of significant bits of x (0 for 0, 32 for x >= 2^31). */
#if DQ_SHARED_DEFINE
DQ_SHARED unsigned dq_bitlen32(uint32_t x)
{
#if defined(__MSP430__)
    /* round 6 (engineer B, wip/fset): the nonzero high or low word shifted out one bit at a
     * time (RRC loop, as qmath.c's bitlen_w): the same values, 282 -> ~30 B of flash, at most
     * 16 iterations of 5 cycles (set-up, calibration and rare paths only) */
    uint16_t w = (uint16_t)(x >> 16);
    unsigned n = 16u;
    if (w == 0u) { w = (uint16_t)x; n = 0u; }
    if (w == 0u) return 0u;
    __asm__("1:\n\tinc %0\n\tclrc\n\trrc %1\n\tjnz 1b" : "+r"(n), "+r"(w));
    return n;
#else
    unsigned n = 0;
    if (x >= 0x10000u) { x >>= 16; n = 16u; }
    if (x >= 0x100u) { x >>= 8; n += 8u; }
    if (x >= 0x10u) { x >>= 4; n += 4u; }
    if (x >= 0x4u) { x >>= 2; n += 2u; }
    if (x >= 0x2u) { x >>= 1; n += 1u; }
    return n + (unsigned)x;
#endif
}
#else
unsigned dq_bitlen32(uint32_t x);
#endif

/* Number of significant bits of the uint64 hi·2^32 + lo (0 for 0), from its two words (no 64-bit
 * shift). */
DQ_FORCE_INLINE unsigned dq_bitlen64(uint32_t hi, uint32_t lo)
{
    return (hi != 0u) ? 32u + dq_bitlen32(hi) : dq_bitlen32(lo);
}

/* ---- division, square roots (set-up time and rare paths) -------------------------------- */

/* floor(n / d) for d > 0 by shift-and-subtract (no library division helper); d == 0 → UINT32_MAX.
 * 32 steps of shifts by one (dq__shsub32 in qmath.c, shared with dq_udiv64_32). */
uint32_t dq_udiv32(uint32_t n, uint32_t d);
/* floor(n / d) of a 64-bit unsigned by a 32-bit divisor, d > 0 (d == 0 → UINT64_MAX): two
 * 32-bit long-division digits (no 64-bit shifts). Set-up only. */
uint64_t dq_udiv64_32(uint64_t n, uint32_t d);
/* Signed 64 / unsigned 32, rounded to nearest (half away from zero). */
int64_t dq_sdiv64_32_round(int64_t n, uint32_t d);
/* floor(sqrt(x)) of a uint64, exact: bit by bit on the 32-bit root, each trial square from three
 * 16x16 products compared in 32-bit words. Set-up only. */
uint32_t dq_isqrt64(uint64_t x);

/* Inverse square root, Q30: x in [2^28, 2^30) (value in [0.25, 1)); returns z = 1/(2·√x) in
 * Q30, in (2^29, 2^30]. Seed from a 192-entry table (midpoints, Q15), then two Newton steps
 * z ← z·(1.5 − 2·x·z²), every product dq_mul_s32_s32_q30. Max error vs exact: 4 LSB (tested). */
int32_t dq_invsqrt_q30(int32_t x);

extern const uint16_t dq_invsqrt_seed[192];

/* Inverse square root, 16-bit: m in [2^14, 2^16) (value m/2^16 in [0.25, 1)); returns
 * z = 1/(2·√(m/2^16)) in Q15, in (2^14, 2^15]. Same table, one Newton step on 16×16
 * products: zz = z0² (Q15, rounded), xzz = x·zz (Q15, rounded), z1 = z0·(1.5 − 2·xzz)
 * (rounded, clamped to 2^15); relative error < 8e-5 (tested). */
/* floor((p + 2^(k−1)) / 2^k) for k = 15 (p + 2^14 < 2^31) and k = 16 (p + 2^15 < 2^32), the
 * quotient < 2^16 (round 7, engineer F: on the MSP430 an ADD/ADC pair and, for k = 15, an RLA/RLC
 * pair taking the high word; clang 14 made a compare for the carry and seven RRA steps) */
DQ_FORCE_INLINE uint16_t dq__rnd_shr15(uint32_t p)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)p, hi = (uint16_t)(p >> 16);
    __asm__("add #16384, %0\n\tadc %1\n\trla %0\n\trlc %1" : "+r"(lo), "+r"(hi));
    return hi;
#else
    return (uint16_t)((p + 16384u) >> 15);
#endif
}

DQ_FORCE_INLINE uint16_t dq__rnd_shr16(uint32_t p)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)p, hi = (uint16_t)(p >> 16);
    __asm__("add #32768, %0\n\tadc %1" : "+r"(lo), "+r"(hi));
    return hi;
#else
    return (uint16_t)((p + 32768u) >> 16);
#endif
}

static inline uint16_t dq_invsqrt_u16(uint16_t m)
{
    /* round 7 (engineer F): the same values in 16-bit words: z0 < 2^15, so zz = z0²'s rounding
     * < 2^15 and xzz = m·zz's < 2^15; 2·xzz < 2^16, h = max(0, 3·2^14 − 2·xzz) <= 3·2^14; z1 =
     * z0·h's rounding < 2^16 (z0·h < 2^31) */
    unsigned i = (unsigned)(m >> 8);
    uint16_t z0, zz, x2, h, z1;
    i = (i < 64u) ? 0u : i - 64u;
    z0 = dq_invsqrt_seed[i];
    zz = dq__rnd_shr15(dq_mul_u16(z0, z0));
    x2 = (uint16_t)(dq__rnd_shr16(dq_mul_u16(m, zz)) << 1);
    h = (x2 >= (uint16_t)(3u * 16384u)) ? 0u : (uint16_t)(3u * 16384u - x2);
    z1 = dq__rnd_shr15(dq_mul_u16(z0, h));
    return (z1 > 32768u) ? (uint16_t)32768u : z1;
}

/* ---- vectors ---------------------------------------------------------------------------- */

/* Unit vector of v (any scale, |v_i| <= 2^31 − 1): u in Q30; returns |v| in v's units
 * (rounded, saturated). Zero vector → u = 0, returns 0. Method: block-normalise v so
 * max|v_i| ∈ [2^28, 2^29), n² by Q30 products, dq_invsqrt_q30. Direction error ≤ ~4e-9. */
int32_t dq_vec3_unit(const int32_t v[3], int32_t u[3]);
/* The same for a 2-vector (used by atan2). */
int32_t dq_vec2_unit(int32_t x, int32_t y, int32_t *ux, int32_t *uy);
/* Dot product of two Q30 unit-ish vectors → Q30 (three Q30 products, sum saturated). */
int32_t dq_dot3_q30(const int32_t a[3], const int32_t b[3]);
/* Dot product a (Q30) · v (any Q) → v's Q. */
int32_t dq_dot3_mixed(const int32_t a_q30[3], const int32_t v[3]);

/* ---- quaternions (Q30, [w x y z], Hamilton) --------------------------------------------- */

/* out = a ⊗ b; inputs of norm <= ~1.9 (e.g. unit Q30); 16 Q30 products, 4-term sums. */
void dq_quat_mul(const int32_t a[4], const int32_t b[4], int32_t out[4]);
/* out = a ⊗ b*. */
void dq_quat_mul_conj(const int32_t a[4], const int32_t b[4], int32_t out[4]);
/* Normalise any-scale quaternion to unit Q30 (all zero → identity). Same method as
 * dq_vec3_unit; |out| = 1 ± 4e-9. */
void dq_quat_normalize(const int32_t in[4], int32_t out[4]);

/* Rotation matrix R(q) (sensor → earth), Q30, row-major, from a unit Q30 quaternion. */
void dq_rotmat(const int32_t q[4], int32_t r[9]);
/* out = R·v (v any Q, |v| < 2^31 after rotation); Q30 products. */
void dq_rotate(const int32_t r[9], const int32_t v[3], int32_t out[3]);
/* out = Rᵀ·v. */
void dq_rotate_t(const int32_t r[9], const int32_t v[3], int32_t out[3]);

/* ---- angles (BA: 2^31 = π) -------------------------------------------------------------- */

/* atan2(y, x) as a binary angle in [−2^31, 2^31) (π is returned as −2^31 ≡ −π); (0, 0) → 0.
 * Normalise (x, y), fold into [0, π/4], rotate by π/16 or 3π/16, asin series to s^9.
 * Max error 3e-8 rad (tested). */
int32_t dq_atan2_ba(int32_t y, int32_t x);
/* asin(s) for s in Q30 (clamped to [−1, 1]) as a binary angle: atan2(s, √(1 − s²)) by the fast
 * atan2 with a 16-bit root (engineer G, qmath.c's end block): max error 8e-5 rad (tested). */
int32_t dq_asin_ba(int32_t s_q30);
/* cos and sin of a binary angle, Q30. a = n·π/8 + r, |r| <= π/16: Taylor of r to r^8/r^7,
 * then a table rotation by n·π/8. Max error 4e-9 (tested). */
void dq_sincos_ba(int32_t a, int32_t *c_q30, int32_t *s_q30);

/* Tables (generated by scripts/gen_core.py, src/tables.c). */
extern const int32_t dq_cos_pi8[16];
extern const int32_t dq_sin_pi8[16];
extern const uint32_t dq_recip_q30[65];   /* round(2^30 / n), n = 1..64 (index 0 unused) */


/* ---- measurement: fast trigonometry (engineer C) ----------------------------------------- */

/* Fast atan2(y, x) as a binary angle in [−2^31, 2^31) (π is returned as −2^31 ≡ −π);
 * (0, 0) → 0. Fold into 0 <= num <= den (|y|, |x| swapped when |y| > |x|), halve both (floor)
 * while den >= 2^28 (the ratio needs no upscaling: the division is exact), if 5·num > 2·den rotate by
 * π/4: (num, den) ← (den − num, den + num). t = floor(num·2^24 / den) (restoring division,
 * t/2^24 in [0, 3/7)); θ = t + t·u·P(u), u = t², P a degree-3 fit of (atan(t)/t − 1)/u
 * (Horner in 32×16 products, u as Q17 from t's Q17 square; t·(u·P) one Q30 product), θ in
 * Q30 rad → BA by one Q31 product with 2/π. Max error 2e-6 rad (tested). No normalisation. */
int32_t dq_atan2_fast_ba(int32_t y, int32_t x);
/* ---- measurement, round 2 (engineer G) ---------------------------------------------------- */

/* Direction-only unit vector of v (any scale): dq_vec3_norm16's u without the norm (round 3,
 * engineer C; was block-normalised 32-bit components with a 16-bit inverse norm). Zero vector
 * → u = 0, returns 0; else 1. For the tilt's 'up' (measure_tilt's small-tilt path takes u_x,
 * u_y at Q20: the 16-bit mantissas lose nothing it uses; the length error moves the tilt by
 * < 2e-4 of itself). */
int dq_vec3_dir(const int32_t v[3], int32_t u[3]);

/* ---- input side, round 3 (engineer D) ------------------------------------------------------- */

/* DQ_IN_ASM (0/1): calib.c's calib_apply, filter.c's low-pass and small-angle product in MSP430
 * assembly (firmware/core/src/msp430/in_msp430.S, the same values as their portable C) on the
 * 16x16 multiplier registers: the F1611's MPY16 at 0x0130 or the F5437A's MPY32, whose
 * 16-bit-compatible registers sit at the same offsets from 0x04C0 (msp430.mk assembles the file
 * for each base). clang only, DIPAHRS_MUL_IRQ_SAFE == 0 (no interrupt bracket: ISRs must not
 * multiply, mul.h's rule), not with -DDIPAHRS_MUL_NO_ASM. */
#if defined(__MSP430__) && defined(__clang__) && !defined(DIPAHRS_MUL_NO_ASM) && DIPAHRS_MUL_IRQ_SAFE == 0 && \
    DIPAHRS_MUL_AT_STD_BASE
#define DQ_IN_ASM 1
#else
#define DQ_IN_ASM 0
#endif

/* ---- rotations, round 3: Q15 matrices and 16-bit rotations (engineer B, wip/rot3) --------- */

/* R(q) as a Q14 int16 matrix (row-major, sensor → earth) from q's Q15 rounding: q15_i =
 * sat16(floor((q_i + 2^14) / 2^15)) (q Q30, near unit, |q_i| < 2^31 − 2^14); the products
 * q15_a·q15_b are exact (Q30); half entries h = xy − wz, …, 2^29 − (yy + zz), … in int32
 * (modulo 2^32: for |q15|² < 1.9 they fit); entry = floor((h + 2^14) / 2^15) (round half up of
 * 2h in Q14; no saturation: |entry| <= 2^14 + 2). Entry error vs R(q) <= 1.5·2^-14 (tested).
 * MSP430 (DQ_ROT_ASM below): the assembly dq__msp430_rotmat14 (msp430/rot_msp430.S), the same values. */
void dq_rotmat14(const int32_t q[4], int16_t r[9]);
/* out = [v +] M·v·2^-q for an int16 matrix M and v in any Q with |v_i| < 2^30, out in v's Q;
 * ctl = q (bits 0..7, 14 <= q <= 30) | DQ_ROT16_ADD (bit 8: add v). q = 14: R·v for a Q14
 * rotation matrix (dq_rotmat14); q = K − 1 with dq_lpc16's E. Exact 32×16 products: h = 1 if
 * some v_i is outside [−2^29, 2^29) (then v' = floor(v / 2), else v' = v), v'_j = vh_j·2^14 + vl_j
 * (vh = bits 14..29, vl = bits 0..13 >= 0), A_i = Σ_j M_ij·vl_j, B_i = Σ_j M_ij·vh_j (modulo
 * 2^32), G_i = B_i + floor((A_i + 2^(q−1)) / 2^14) (modulo 2^32), d_i = floor(G_i / 2^(q−14))·2^h:
 * the round half up floor((Σ_j M_ij·v'_j + 2^(q−1)) / 2^q)·2^h when nothing wraps (|M| <= 2^14 + 2
 * rows of a rotation, or dq_lpc16's E); out_i = d_i, or v_i + d_i (modulo 2^32) with
 * DQ_ROT16_ADD. A dq_rotmat14 rotation is within 2^-12·max|v_i| + 1 of R(q)·v (tested). out may
 * alias v. MSP430 (DQ_ROT_ASM): dq__msp430_rot16 (MPYS/MACS sums), the same values. */
#define DQ_ROT16_ADD 0x100u
void dq_rot16(const int16_t m[9], unsigned ctl, const int32_t v[3], int32_t out[3]);
/* lp_follow's correction c = q⁺ ⊗ q⁻* as E = R(c) − I (int16, units 2^-(K−1)) from 16-bit
 * products, for dq_rot16(e, ctl, v, v): v ← v + E·v. d = q⁺ − q⁻ (int32, modulo 2^32);
 * max|d_i| >= 2^22 → returns 0xFFFF (the caller takes the exact path); d = 0 → 0 (c = identity);
 * e is unspecified for these two (the MSP430 code keeps d in it). Else: sd = the least sd >= 0
 * with max|d_i| < 2^(14+sd), md_i =
 * floor((d_i + 2^(sd−1)) / 2^sd) (|md_i| <= 2^14), p = q⁻'s Q15 rounding (as dq_rotmat14's), the
 * vector part of d ⊗ q⁻* (= c_v: q⁻ ⊗ q⁻* has none) C_x = p_w·md_x + p_y·md_z − md_w·p_x − md_y·p_z
 * (cyclic; exact int32, |C_i| <= 2^30), mc_i = floor((C_i + 2^15) / 2^16): c_v ≈ mc·2^-K with
 * K = 29 − sd (20..29). mc = 0 → returns 0. E (c_w taken as 1; the error is O(|c|³) <= 2^-21):
 * E = 2[c]× + 2(c cᵀ − |c|²I): E_ij (i ≠ j) = ±mc_k + floor((mc_i·mc_j + 2^(K−1)) / 2^K)
 * (E01 = −mc_z, E10 = +mc_z, E02 = +mc_y, E20 = −mc_y, E12 = −mc_x, E21 = +mc_x),
 * E_ii = −floor((mc_j² + mc_k² + 2^(K−1)) / 2^K). Returns (K − 1) | DQ_ROT16_ADD. The rotation's
 * error is ~2^-15·|d|·|v| (the mantissas) per call (tested against R(c)).
 * MSP430 (DQ_ROT_ASM): dq__msp430_lpc16, the same values. */
unsigned dq_lpc16(const int32_t qp[4], const int32_t qm[4], int16_t e[9]);
/* The assembly (msp430/rot_msp430.S) on the F1611's MPY16 at 0x0130 and on the F5437A's MPY32
 * (its 16-bit-compatible registers at 0x04C0): clang, no IRQ-safe build, no DIPAHRS_MUL_NO_ASM. */
#if defined(__MSP430__) && defined(__clang__) && DIPAHRS_MUL_IRQ_SAFE == 0 && !defined(DIPAHRS_MUL_NO_ASM) && \
    DIPAHRS_MUL_AT_STD_BASE
#define DQ_ROT_ASM 1
void dq__msp430_rotmat14(const int32_t q[4], int16_t r[9]);
void dq__msp430_rot16(const int16_t m[9], const int32_t v[3], int32_t out[3], unsigned ctl);
unsigned dq__msp430_lpc16(const int32_t qp[4], const int32_t qm[4], int16_t e[9]);
/* called directly (no C wrapper between: the MSP430 core is built -fno-inline) */
#define dq_rotmat14(q, r) dq__msp430_rotmat14((q), (r))
#define dq_rot16(m, ctl, v, out) dq__msp430_rot16((m), (v), (out), (ctl))
#define dq_lpc16(qp, qm, e) dq__msp430_lpc16((qp), (qm), (e))
#else
#define DQ_ROT_ASM 0
#endif

/* ---- measurement chain, round 3 (engineer C, wip/meas3) ----------------------------------- */

/* |v| and the unit vector from 16-bit mantissas (v any scale, |v_i| <= 2^31): bl = bit length of
 * m = max|v_i|; bl >= 16: h_i = round(v_i / 2^(bl−15)) (half up, as floor((floor(v/2^(bl−16)) + 1)/2),
 * clamped to ±(2^15 − 1)); bl < 16: h_i = v_i·2^(15−bl) (exact); max|h_i| in [2^14, 2^15].
 * n2 = Σ h_i² (exact), ×4 when below 2^30 (e = 1) so n2 in [2^30, 2^32); m16 = floor(n2/2^16),
 * z = dq_invsqrt_u16(m16) (Q15, ≈ 2^22/√m16). u (optional, NULL skips it): u_i = h_i·z·2^e in
 * Q30 (exact product; |u| = 1 within 1e-4, direction to the mantissas' rounding, 3e-5 rad).
 * Norm: s0 = min(2^16 − 1, floor(m16·z / 2^14)) ≈ √n2, one Newton step in Q2:
 * s1 = 4·s0 + floor((ê·z + 2^22) / 2^23), ê = clamp(floor((n2 − s0²) / 2^6), ±(2^15 − 1));
 * |v| = s1·2^k, k = bl − 17 − e: k < 0 rounded half up, k > 0 saturated at 2^31 − 1.
 * Relative error of |v| <= 5e-5 (the mantissas' rounding; tested). Zero vector: u = 0,
 * returns 0. Replaces dq_vec3_unit (64-bit squares, Q30 inverse root) at run time: the
 * acceleration norm (quasistatic and rest tests) and the field's strength and dip. */
int32_t dq_vec3_norm16(const int32_t v[3], int32_t u[3]);

/* ---- heading arithmetic, round 4 (engineer C2, wip/meas4) -------------------------------- */

/* DQ_MEAS_ASM: on the F1611 build (mul.h's DIPAHRS_MUL_ASM: MPY16 at 0x0130, clang, not
 * IRQ-safe) dq_atan2_fast_ba is the assembly of msp430/meas_msp430.S (the same values as
 * qmath.c's portable C, which the host and the F5437A build), so is measure.c's
 * quat_rot_z_mul (internal.h), and measure.c's tilt_mul16 is dq__msp430_tilt_mul16 (the
 * same values as the C). */
#if DIPAHRS_MUL_ASM
#define DQ_MEAS_ASM 1
/* measure.c's tilt_mul16 (T ⊗ q from the 16-bit T and Q15 mantissas of q; formats there) */
void dq__msp430_tilt_mul16(const int16_t th[3], const int32_t q[4], int32_t out[4]);
/* round 5 (engineer F): measure.c's measure_tilt is msp430/meas_msp430.S's (the small-tilt
 * test, tilt_th16 and tilt_mul16's body, the same values); the exact normalisation of the
 * rest of the range stays in measure.c, reached by a tail jump */
bool dq__measure_tilt_exact(const int32_t q_prior[4], const int32_t up_e[3], int32_t q_tilt[4], int16_t th[3]);
#else
#define DQ_MEAS_ASM 0
#endif

/* ---- field vector, round 4 (engineer B2, wip/det4) ---------------------------------------- */

/* dq_vec3_unit's |v| (returned) and u_z alone (*uz, Q30): the same values as dq_vec3_unit's
 * return and u[2] (unit_n with the x, y products skipped). detect_distortion's strength and dip. */
int32_t dq_vec3_unit_z(const int32_t v[3], int32_t *uz);
/* DQ_DET_ASM (0/1): unit_n's block-normalising shift w_i = v_i·2^s (0 <= s <= 28), the exact sum of
 * squares S = Σ w_i² (|w_i| <= 2^29) and its rounding shift in MSP430 assembly
 * (msp430/det_msp430.S, dq__msp430_unit_w: a word move + unrolled RLA/RLC steps, three unsigned
 * 16×16 MPY products per term, a 64-bit register sum): w stored (w may be v); returns
 * floor((S + 2^29)/2^30) | 2^31 when S >= 2^58, else floor((S + 2^27)/2^28) — the values of the
 * portable C (shl_w, int64 squares). Same build condition as DQ_ROT_ASM. */
#if defined(__MSP430__) && defined(__clang__) && DIPAHRS_MUL_IRQ_SAFE == 0 && !defined(DIPAHRS_MUL_NO_ASM) && \
    DIPAHRS_MUL_AT_STD_BASE
#define DQ_DET_ASM 1
uint32_t dq__msp430_unit_w(const int32_t *v, int32_t *w, unsigned n, unsigned s);
/* track_bias's rest statistic (filter.c): 0xFFFFFFFF when some |g_i − b_i| >= rg, else
 * Σ floor(((128·d_i)² + 2^29) / 2^30) from 16×16 products (needs rg <= 2^23) */
uint32_t dq__msp430_rest_d2(const int32_t g[3], const int32_t b[3], uint32_t rg);
#else
#define DQ_DET_ASM 0
#endif

/* ---- vec16, round 5 (engineer E, wip/vec5) ------------------------------------------------ */

/* DQ_VEC_ASM (0/1): on the F1611 build (DIPAHRS_MUL_ASM, as DQ_MEAS_ASM) qmath.c's vec16
 * (dq_vec3_norm16 / dq_vec3_dir, with mant16, bitlen_w, rshr_w and dq_invsqrt_u16 inline) is
 * msp430/vec_msp430.S's dq__msp430_vec16: the same values as the portable C, which the host and
 * the F5437A build. u may be NULL; returns 0 for v = 0, else |v| (want_norm != 0) or 1. */
#if DIPAHRS_MUL_ASM
#define DQ_VEC_ASM 1
int32_t dq__msp430_vec16(const int32_t *v, int32_t *u, unsigned want_norm);
#else
#define DQ_VEC_ASM 0
#endif

/* ---- set-up flash, round 6 (engineer B, wip/fset) ----------------------------------------- */

/* DQ_MUL_SHARED: mul.h's larger static inline products that several objects call out of line
 * (the MSP430 core is built -fno-inline: one copy per object) are, on the MSP430, one copy in
 * qmath.o: qmath.c defines dq__shared_* as aliases of its own copy of mul.h's function (the same
 * code, the same values), the core's other files call them through these macros. Not on the host
 * (static inline there). */
#if defined(__MSP430__) && !defined(DIPAHRS_NO_MUL_SHARED)
#define DQ_MUL_SHARED 1
int32_t dq__shared_mul_s32_s32_q31(int32_t a, int32_t b);
int32_t dq__shared_mul_s32_s16_q15(int32_t a, int16_t b);
/* (only in the core's files, which include src/internal.h and are linked with qmath.o; a test
 * kernel that includes mul.h / qmath.h alone keeps mul.h's own copies) */
#if !defined(DQ_QMATH_IMPL) && defined(DIPAHRS_INTERNAL_H)
#define dq_mul_s32_s32_q31(a, b) dq__shared_mul_s32_s32_q31((a), (b))
#define dq_mul_s32_s16_q15(a, b) dq__shared_mul_s32_s16_q15((a), (b))
#endif
#else
#define DQ_MUL_SHARED 0
#endif

/* ---- measurement/detection flash, round 7 (engineer F, wip/fmeas) ------------------------- */

/* dq__geu32(a, b): 1 if a >= b (uint32), else 0. On the MSP430 a CMP/SUBC pair and the carry
 * (clang 14 compares the two words separately: ~12 instructions and a branch per 32-bit
 * compare); the same value everywhere. */
DQ_FORCE_INLINE unsigned dq__geu32(uint32_t a, uint32_t b)
{
#if defined(__MSP430__)
    uint16_t ah = (uint16_t)(a >> 16);
    unsigned r;
    __asm__("cmp %3, %2\n\tsubc %4, %1\n\tclr %0\n\tadc %0"
            : "=&r"(r), "+r"(ah) : "r"((uint16_t)a), "r"((uint16_t)b), "r"((uint16_t)(b >> 16)) : "cc");
    return r;
#else
    return (a >= b) ? 1u : 0u;
#endif
}

/* dq__abs32w(x): |x| as uint32 (dq_abs32's value; 2^31 for INT32_MIN). On the MSP430 the
 * two's complement negation of both words under a sign test (clang 14's is ~16 instructions). */
DQ_FORCE_INLINE uint32_t dq__abs32w(int32_t x)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)(uint32_t)x, hi = (uint16_t)((uint32_t)x >> 16);
    __asm__("tst %1\n\tjge 1f\n\tinv %0\n\tinv %1\n\tinc %0\n\tadc %1\n1:" : "+r"(lo), "+r"(hi) : : "cc");
    return ((uint32_t)hi << 16) | lo;
#else
    return dq_abs32(x);
#endif
}

/* dq__gtz32(x): nonzero if x > 0 (int32), else 0 (on the MSP430 the high word's sign, then
 * lo | hi; clang 14's signed 32-bit compare with 0 is ~10 instructions). */
DQ_FORCE_INLINE unsigned dq__gtz32(int32_t x)
{
#if defined(__MSP430__)
    unsigned r;
    __asm__("clr %0\n\ttst %2\n\tjl 1f\n\tmov %1, %0\n\tbis %2, %0\n1:"
            : "=&r"(r) : "r"((uint16_t)(uint32_t)x), "r"((uint16_t)((uint32_t)x >> 16)) : "cc");
    return r;
#else
    return (x > 0) ? 1u : 0u;
#endif
}

/* dq__add32w(a, b): a + b modulo 2^32 (ADD/ADDC on the MSP430; clang 14 makes the carry by a
 * compare). dq__neg32w(x): 0 − x modulo 2^32 (INV/INV/INC/ADC). */
DQ_FORCE_INLINE uint32_t dq__add32w(uint32_t a, uint32_t b)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)a, hi = (uint16_t)(a >> 16);
    __asm__("add %2, %0\n\taddc %3, %1" : "+r"(lo), "+r"(hi) : "r"((uint16_t)b), "r"((uint16_t)(b >> 16)) : "cc");
    return ((uint32_t)hi << 16) | lo;
#else
    return a + b;
#endif
}

/* dq__sub32w(a, b): a − b modulo 2^32 (SUB/SUBC on the MSP430). */
DQ_FORCE_INLINE uint32_t dq__sub32w(uint32_t a, uint32_t b)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)a, hi = (uint16_t)(a >> 16);
    __asm__("sub %2, %0\n\tsubc %3, %1" : "+r"(lo), "+r"(hi) : "r"((uint16_t)b), "r"((uint16_t)(b >> 16)) : "cc");
    return ((uint32_t)hi << 16) | lo;
#else
    return a - b;
#endif
}

/* dq__ltu32(a, b): a < b (uint32) as CMP/SUBC on the words and the borrow (SUBC r, r: 0 or
 * all ones) on the MSP430; dq__lts32(a, b): a < b (int32), the unsigned order of the values
 * offset by 2^31. dq__add32s / dq__sub32s: dq__add32w / dq__sub32w on int32 (wrapping). */
DQ_FORCE_INLINE bool dq__ltu32(uint32_t a, uint32_t b)
{
#if defined(__MSP430__)
    uint16_t h = (uint16_t)(a >> 16), r;
    __asm__("cmp %3, %2\n\tsubc %4, %1\n\tsubc %0, %0" : "=r"(r), "+r"(h)
            : "r"((uint16_t)a), "r"((uint16_t)b), "r"((uint16_t)(b >> 16)) : "cc");
    return r != 0u;
#else
    return a < b;
#endif
}

DQ_FORCE_INLINE bool dq__lts32(int32_t a, int32_t b)
{
    return dq__ltu32((uint32_t)a ^ 0x80000000u, (uint32_t)b ^ 0x80000000u);
}

DQ_FORCE_INLINE int32_t dq__add32s(int32_t a, int32_t b)
{
    return dq_u2s32(dq__add32w((uint32_t)a, (uint32_t)b));
}

DQ_FORCE_INLINE int32_t dq__sub32s(int32_t a, int32_t b)
{
    return dq_u2s32(dq__sub32w((uint32_t)a, (uint32_t)b));
}

DQ_FORCE_INLINE uint32_t dq__neg32w(uint32_t x)
{
#if defined(__MSP430__)
    uint16_t lo = (uint16_t)x, hi = (uint16_t)(x >> 16);
    __asm__("inv %0\n\tinv %1\n\tinc %0\n\tadc %1" : "+r"(lo), "+r"(hi) : : "cc");
    return ((uint32_t)hi << 16) | lo;
#else
    return 0u - x;
#endif
}

#endif /* DIPAHRS_QMATH_H */
