"""filter.c's per-sample code made smaller (engineer E, round 7, wip/fhot): the rewritten shapes
against their definitions.

* add_sat32 (compensate_q30's and cross_q30's saturated a ± b) as one add with carry and a sign
  test: against the int64 sum saturated, on the edges and seeded random operands, in a host
  harness that includes filter.c (its static functions) under UBSan.
* The calibration's end test t_cal·2 + dt >= calib·2 in 32-bit words (calib_step): the number of
  calibrating outputs against the test in Python integers, at the boundary (2·(calib − t) = dt
  exactly and ±1 µs around it, odd dt) and on seeded random dt sequences.
"""
import subprocess

import numpy as np
import pytest

from dipahrs.reference import Settings

fw = pytest.importorskip("dipahrs.firmware")

HARNESS = r"""
#include "filter.c"
#include <stdio.h>

static int32_t ref(int32_t a, int32_t b, bool sub)
{
    int64_t v = sub ? (int64_t)a - b : (int64_t)a + b;
    return (v > INT32_MAX) ? INT32_MAX : ((v < INT32_MIN) ? INT32_MIN : (int32_t)v);
}

int main(void)
{
    static const int32_t edge[] = {0, 1, -1, 2, -2, INT32_MAX, INT32_MIN, INT32_MAX - 1, INT32_MIN + 1,
                                   1 << 30, -(1 << 30), (1 << 29) - 1, -(1 << 29), 65535, -65536};
    const unsigned ne = (unsigned)(sizeof edge / sizeof edge[0]);
    uint64_t x = UINT64_C(0x9E3779B97F4A7C15);      /* xorshift64, fixed seed */
    unsigned long n = 0, bad = 0;
    unsigned i, j, s;
    long k;
    for (i = 0; i < ne; i++)
        for (j = 0; j < ne; j++)
            for (s = 0; s < 2u; s++) {
                n++;
                if (add_sat32(edge[i], edge[j], s != 0u) != ref(edge[i], edge[j], s != 0u)) bad++;
            }
    for (k = 0; k < 2000000L; k++) {
        int32_t a, b;
        bool sub;
        x ^= x << 13; x ^= x >> 7; x ^= x << 17;
        a = (int32_t)(uint32_t)x;
        b = (int32_t)(uint32_t)(x >> 32);
        sub = ((x >> 20) & 1u) != 0u;
        if ((k & 3) == 1) a = dq_asr32(a, (unsigned)((x >> 40) & 31u));   /* small and large mixed */
        if ((k & 3) == 2) b = dq_asr32(b, (unsigned)((x >> 45) & 31u));
        n++;
        if (add_sat32(a, b, sub) != ref(a, b, sub)) bad++;
    }
    printf("%lu %lu\n", n, bad);
    return 0;
}
"""


def test_add_sat32_is_the_saturated_int64_sum(tmp_path):
    cc = fw._compiler()
    src = tmp_path / "h.c"
    src.write_text(HARNESS)
    exe = tmp_path / "h"
    others = [p for p in fw._sources() if p.name != "filter.c"]
    v = fw.VARIANTS["ubsan"]
    cmd = [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-Wno-unused-function", *fw.CAPACITY, *v["cflags"],
           f"-I{fw.INCLUDE}", f"-I{fw.SRC}", str(src), *map(str, others), "-o", str(exe), *v["ldflags"]]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    n, bad = map(int, r.stdout.split())
    assert n > 2000000 and bad == 0, r.stdout


def _calibrating_count(calib_ms, dt_us):
    """The C outputs' count of calibrating samples for a rest trace with these dt (µs)."""
    core = fw.Core(Settings(particles=8))
    fields = core.c_fields(Settings(particles=8))
    fields["calib_ms"] = calib_ms
    core.set_settings_raw(fields)
    n = len(dt_us)
    gyr = np.zeros((n, 3), np.int16)
    acc = np.tile(np.array([100, -50, 16000], np.int16), (n, 1))
    mag = np.tile(np.array([3000, 1000, -9000], np.int16), (n, 1))
    out = core.run_counts(gyr, acc, mag, np.asarray(dt_us, np.uint32))
    cal = np.asarray(out.calibrating, bool)
    k = int(cal.sum())
    assert cal[:k].all() and not cal[k:].any()      # one block from the start
    return k


def _model_count(calib_ms, dt_us):
    """The end test in Python integers: the first sample with 2·t_cal + dt >= 2·calib_us, t_cal
    the sum of the dt so far, this one included (saturated at 2^32 − 1, as calib_accumulate)."""
    c, t = calib_ms * 1000, 0
    for i, d in enumerate(dt_us):
        t = min(t + int(d), 2 ** 32 - 1)
        if 2 * t + int(d) >= 2 * c:
            return i + 1
    return len(dt_us)


@pytest.mark.parametrize("calib_ms,dt", [
    (500, 200000), (500, 199999), (500, 200001),            # 2·(c − t) = dt after two samples, ±1
    (1000, 400000), (1000, 399999), (1000, 400001),          # after two: c − t = 200000 = dt/2
    (500, 333333), (500, 333334), (501, 334000), (999, 1000000), (500, 1000000),
    (600000, 1000000), (500, 77), (500, 999), (500, 1001),
])
def test_calibration_ends_where_t_cal_reaches_calib_minus_half_dt(calib_ms, dt):
    n = _model_count(calib_ms, [dt] * 20000) + 3
    assert n <= 20000
    dts = [dt] * n
    assert _calibrating_count(calib_ms, dts) == _model_count(calib_ms, dts)


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 6])
def test_calibration_end_on_random_dt_sequences(seed):
    rng = np.random.default_rng(seed)
    calib_ms = int(rng.choice([500, 501, 777, 1000]))
    dts = [int(v) for v in rng.integers(1, 60000 if seed % 2 else 1000001, 2500)]
    expect = _model_count(calib_ms, dts)
    assert expect < len(dts)
    assert _calibrating_count(calib_ms, dts) == expect
