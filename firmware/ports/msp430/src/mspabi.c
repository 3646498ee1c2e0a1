/*
 * mspabi.c -- the integer run-time helpers clang 14 calls on MSP430 (no multiplier).
 *
 * clang 14 ships no compiler run-time for MSP430, so every operation the CPU cannot do
 * in a few instructions becomes a call to a helper named by the MSP430 EABI (SLAA534,
 * section 6) or by libgcc. These are the software versions; mspabi_hw.c has the
 * multiplier versions (_hw, _f5hw) and mspabi_ll.S the entry points that use the
 * EABI's special register convention for two 64-bit arguments.
 *
 * This file must be compiled with -mhwmult=none and must not contain a single
 * operation that clang would itself turn into a helper call: no `*`, `/` or `%`, no
 * shift of a 32- or 64-bit value by a variable count. Everything below is built from
 * additions, comparisons, bitwise operations and shifts by constants.
 * (tests/test_msp430_mspabi.py checks every helper bit for bit in the simulator.)
 *
 * Semantics where C leaves the result undefined (documented, and tested):
 *   - x / 0: unsigned quotient = all ones; signed quotient = -1 for x >= 0, +1 for
 *     x < 0; the remainder is x.
 *   - INT_MIN / -1 = INT_MIN (two's-complement wrap), remainder 0.
 *   - shift counts are taken modulo the width (n & 31, n & 63).
 *
 * Calling convention (clang 14, checked against its output):
 *   16-bit:  a in R12, b in R13 -> R12.
 *   32-bit:  a in R12:R13, b in R14:R15 -> R12:R13; shift count in R14.
 *   64-bit shifts (__ashldi3 ...): a in R12..R15, count (int) on the stack -> R12..R15.
 *   Ordinary C functions with these prototypes have exactly these conventions.
 */
#include <stdint.h>

/* ---- prototypes (they are called by the compiler, never by name) ---------------- */
int16_t __mspabi_mpyi(int16_t a, int16_t b);
int16_t __mspabi_divi(int16_t a, int16_t b);
int16_t __mspabi_remi(int16_t a, int16_t b);
uint16_t __mspabi_divu(uint16_t a, uint16_t b);
uint16_t __mspabi_remu(uint16_t a, uint16_t b);
int32_t __mspabi_mpyl(int32_t a, int32_t b);
int32_t __mspabi_divli(int32_t a, int32_t b);
int32_t __mspabi_remli(int32_t a, int32_t b);
uint32_t __mspabi_divul(uint32_t a, uint32_t b);
uint32_t __mspabi_remul(uint32_t a, uint32_t b);
/* __mspabi_slll, __mspabi_sral, __mspabi_srll: mspabi_shift.S */
int64_t __ashldi3(int64_t a, int16_t n);
int64_t __ashrdi3(int64_t a, int16_t n);
uint64_t __lshrdi3(uint64_t a, int16_t n);
/* normal-convention bodies behind the special-convention entries in mspabi_ll.S */
uint64_t __dq_rt_mul64(uint64_t a, uint64_t b);
int64_t __dq_rt_divlli(int64_t divisor, int64_t dividend);
int64_t __dq_rt_remlli(int64_t divisor, int64_t dividend);
uint64_t __dq_rt_divull(uint64_t divisor, uint64_t dividend);
uint64_t __dq_rt_remull(uint64_t divisor, uint64_t dividend);

/* ---- multiply: shift and add -------------------------------------------------- */
int16_t __mspabi_mpyi(int16_t a, int16_t b)
{
    uint16_t x = (uint16_t)a, y = (uint16_t)b, r = 0;
    while (y != 0u) {
        if (y & 1u) {
            r = (uint16_t)(r + x);
        }
        x = (uint16_t)(x << 1);
        y >>= 1;
    }
    return (int16_t)r;
}

int32_t __mspabi_mpyl(int32_t a, int32_t b)
{
    uint32_t x = (uint32_t)a, y = (uint32_t)b, r = 0;
    while (y != 0u) {
        if (y & 1u) {
            r += x;
        }
        x <<= 1;
        y >>= 1;
    }
    return (int32_t)r;
}

uint64_t __dq_rt_mul64(uint64_t a, uint64_t b)
{
    uint64_t r = 0;
    while (b != 0u) {
        if (b & 1u) {
            r += a;
        }
        a <<= 1;
        b >>= 1;
    }
    return r;
}

/* ---- divide: restoring shift-subtract, one quotient bit per step ---------------- */
static uint16_t udivmod16(uint16_t n, uint16_t d, uint16_t *rem)
{
    uint16_t q = 0, r = 0;
    uint16_t bit = 0x8000u;
    while (bit != 0u) {
        r = (uint16_t)((r << 1) | ((n & bit) ? 1u : 0u));
        q = (uint16_t)(q << 1);
        if (r >= d) {                 /* d == 0: always true -> q = all ones, r = n */
            r = (uint16_t)(r - d);
            q |= 1u;
        }
        bit >>= 1;
    }
    *rem = r;
    return q;
}

/* udivmod32 / udivmod64: the same restoring division as udivmod16 on W-bit words (the
 * n < d shortcut first); d == 0 gives q = all ones, r = n. */
#define DQ_DEFINE_UDIVMOD(NAME, T, W)                     \
    static T NAME(T n, T d, T *rem)                       \
    {                                                     \
        T q = 0, r = 0;                                   \
        uint16_t i;                                       \
        if (d != 0u && n < d) {                           \
            *rem = n;                                     \
            return 0;                                     \
        }                                                 \
        for (i = 0; i < (W); i++) {                       \
            r = (r << 1) | (n >> ((W) - 1u));             \
            n <<= 1;                                      \
            q <<= 1;                                      \
            if (r >= d) {                                 \
                r -= d;                                   \
                q |= 1u;                                  \
            }                                             \
        }                                                 \
        *rem = r;                                         \
        return q;                                         \
    }
DQ_DEFINE_UDIVMOD(udivmod32, uint32_t, 32u)
DQ_DEFINE_UDIVMOD(udivmod64, uint64_t, 64u)

/* magnitude of a two's-complement value, as unsigned (INT_MIN -> 2^(w-1)) */
#define DQ_ABS_U(T, x) ((x) < 0 ? (T)(0u - (T)(x)) : (T)(x))

/* The four division helpers of one width: signed quotient (truncating, C99), signed remainder
 * (the dividend's sign), unsigned quotient and remainder, all from UDIVMOD. SARGS / UARGS name
 * the parameters a (dividend) and b (divisor) in the ABI's order: (a, b) for the 16- and
 * 32-bit helpers, (b, a) for the 64-bit ones that mspabi_ll.S's shims call. */
#define DQ_DEFINE_DIVISION(S, U, UDIVMOD, DIVS, REMS, DIVU, REMU, SARGS, UARGS) \
    S DIVS SARGS                                                             \
    {                                                                        \
        U r, q = UDIVMOD(DQ_ABS_U(U, a), DQ_ABS_U(U, b), &r);               \
        return (S)(((a < 0) != (b < 0)) ? (U)(0u - q) : q);                 \
    }                                                                        \
    S REMS SARGS                                                             \
    {                                                                        \
        U r;                                                                 \
        (void)UDIVMOD(DQ_ABS_U(U, a), DQ_ABS_U(U, b), &r);                  \
        return (S)((a < 0) ? (U)(0u - r) : r);                               \
    }                                                                        \
    U DIVU UARGS                                                             \
    {                                                                        \
        U r;                                                                 \
        return UDIVMOD(a, b, &r);                                            \
    }                                                                        \
    U REMU UARGS                                                             \
    {                                                                        \
        U r;                                                                 \
        (void)UDIVMOD(a, b, &r);                                             \
        return r;                                                            \
    }
DQ_DEFINE_DIVISION(int16_t, uint16_t, udivmod16, __mspabi_divi, __mspabi_remi, __mspabi_divu,
                   __mspabi_remu, (int16_t a, int16_t b), (uint16_t a, uint16_t b))
DQ_DEFINE_DIVISION(int32_t, uint32_t, udivmod32, __mspabi_divli, __mspabi_remli, __mspabi_divul,
                   __mspabi_remul, (int32_t a, int32_t b), (uint32_t a, uint32_t b))
DQ_DEFINE_DIVISION(int64_t, uint64_t, udivmod64, __dq_rt_divlli, __dq_rt_remlli, __dq_rt_divull,
                   __dq_rt_remull, (int64_t b, int64_t a), (uint64_t b, uint64_t a))

/* ---- shifts: whole words first, then single bits -------------------------------- */
typedef union {
    uint32_t u;
    uint16_t w[2]; /* little endian: w[0] = low word */
} dq_u32w;

typedef union {
    uint64_t u;
    uint16_t w[4];
} dq_u64w;




int64_t __ashldi3(int64_t a, int16_t n)
{
    dq_u64w v;
    uint16_t k = (uint16_t)n & 63u;
    v.u = (uint64_t)a;
    while (k >= 16u) {
        v.w[3] = v.w[2];
        v.w[2] = v.w[1];
        v.w[1] = v.w[0];
        v.w[0] = 0;
        k -= 16u;
    }
    while (k-- != 0u) {
        v.u <<= 1;
    }
    return (int64_t)v.u;
}

uint64_t __lshrdi3(uint64_t a, int16_t n)
{
    dq_u64w v;
    uint16_t k = (uint16_t)n & 63u;
    v.u = a;
    while (k >= 16u) {
        v.w[0] = v.w[1];
        v.w[1] = v.w[2];
        v.w[2] = v.w[3];
        v.w[3] = 0;
        k -= 16u;
    }
    while (k-- != 0u) {
        v.u >>= 1;
    }
    return v.u;
}

int64_t __ashrdi3(int64_t a, int16_t n)
{
    dq_u64w v;
    uint16_t k = (uint16_t)n & 63u;
    uint16_t fill = (a < 0) ? 0xFFFFu : 0u;
    v.u = (uint64_t)a;
    while (k >= 16u) {
        v.w[0] = v.w[1];
        v.w[1] = v.w[2];
        v.w[2] = v.w[3];
        v.w[3] = fill;
        k -= 16u;
    }
    while (k-- != 0u) {
        v.u = (v.u >> 1) | ((uint64_t)fill << 63);
    }
    return (int64_t)v.u;
}
