"""The filter core on the simulated MSP430F1611 is bit-identical to the host (cffi) build.

A BROAD trial, quantised with its sensor profile exactly as the equivalence bench does
(``dipahrs.firmware.quantise``), runs with the default settings + BROAD's magnetometer lag
through the bench image ``build/mcu/msp430f1611/filter_bench.elf`` in mspdebug (MPY16
multiply, the rest calibration included, the input streamed through the image's flash slot;
half of the updates from the trial's first distorted stretch)
and through the host build; every output of every sample must be equal.
"""
import struct
import sys

import numpy as np
import pytest

from dipahrs import firmware, mspsim
from msp430_support import ROOT, mcu_build  # noqa: F401  (fixture)

sys.path.insert(0, str(ROOT / "scripts"))
import mcu_bench  # noqa: E402

ELF = ROOT / "build" / "mcu" / "msp430f1611" / "filter_bench.elf"
N_AFTER = 520     # filter updates compared after the 5 s rest calibration (1,429 samples)


@pytest.fixture(scope="module")
def trial36(broad_dir):
    return mcu_bench.load_trial(broad_dir, "36_disturbed_attached_magnet_5cm")


@pytest.mark.broad
def test_filter_bit_identical_to_host(mcu_build, trial36):  # noqa: F811
    qz, s, fields, cals, sel = mcu_bench.prepare(trial36, N_AFTER)
    assert s.mag_lag_samples == 4.5 and s.particles == 16 and fields["calib_ms"] == 5000
    outs, cycles, res = mcu_bench.run_mcu(ELF, qz, fields, cals, sel)
    host = mcu_bench.host_tuples(mcu_bench.host_outputs(qz, fields, cals, sel))
    assert len(outs) == len(host) == len(sel)
    distorted = np.array([o[9] & 1 != 0 for o in outs])
    assert 20 <= distorted.sum() <= N_AFTER - 20          # both paths of the detection ran
    calibrating = np.array([o[9] & 4 != 0 for o in outs])
    assert calibrating[:1000].all() and (~calibrating).sum() >= 500      # ≥ 500 filter updates
    first_bad = next((i for i, (a, b) in enumerate(zip(outs, host)) if a != b), None)
    assert first_bad is None, (first_bad, outs[first_bad], host[first_bad])
    # the run really filtered: the quaternion moved and stayed unit, cycles were counted
    q = np.array([o[1:5] for o in outs[-N_AFTER:]], float) / 2 ** 30
    assert np.allclose(np.linalg.norm(q, axis=1), 1, atol=1e-7)
    assert np.ptp(q, axis=0).max() > 1e-3
    assert min(cycles[-N_AFTER:]) > 1000 and res.stack_bytes and res.stack_bytes < 4096


@pytest.mark.broad
def test_filter_needs_the_multiplier(mcu_build, trial36):  # noqa: F811
    """Without the simulated multiplier the MPY16 build's calibration already differs."""
    qz, s, fields, cals, _ = mcu_bench.prepare(trial36, 0)
    recs = mspsim.filter_setup_records(fields, cals) + mspsim.filter_sample_records(
        qz.gyr[:40], qz.acc[:40], qz.mag[:40], qz.dt_us[:40])
    blocks = mspsim.filter_blocks(recs, mspsim.bench_slot_bytes(ELF))
    res = mspsim.run_bench_blocks(ELF, blocks, hwmult=False)
    outs = [mspsim.parse_filter_output(r) for r in res.records[mspsim.FILTER_SETUP_RECORDS:]]
    host = mcu_bench.host_tuples(mcu_bench.host_outputs(qz, fields, cals, np.arange(40)))
    assert outs != host


def test_filter_setup_rejects_non_default_settings():
    from dipahrs.reference import Settings
    from dipahrs.scenarios import random_trace
    qz = firmware.quantise(random_trace(seed=3, duration_s=2.0, rest_s=1.0))
    fields, cals = firmware.mcu_setup(qz, Settings().with_(particles=8))
    assert fields["particles"] == 8 and len(cals) == 3
    with pytest.raises(firmware.CoreSettingsError, match="differ from the core's defaults"):
        firmware.mcu_setup(qz, Settings().with_(n_sigma=4.0))


def test_filter_blocks_split_and_slot_errors():
    recs = [[i] * mspsim.FILTER_RECORD_WORDS for i in range(10)]
    blocks = mspsim.filter_blocks(recs, 8 + 22 * 4)
    assert [struct.unpack("<4H", b[:8])[2] for b in blocks] == [4, 4, 2]
    assert all(len(b) <= 8 + 22 * 4 for b in blocks)
    with pytest.raises(mspsim.MspSimError, match="holds no filter record"):
        mspsim.filter_blocks(recs, 20)


def _call_graph(elf):
    """Direct calls per function of an image (the core calls no function pointers)."""
    import re
    import subprocess
    dis = subprocess.run(["llvm-objdump", "-d", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    cur, calls, names = None, {}, {}
    for line in dis.splitlines():
        m = re.match(r"^([0-9a-f]+) <([^>]+)>:", line)
        if m:
            cur = m.group(2)
            names[int(m.group(1), 16)] = cur
            calls.setdefault(cur, set())
            continue
        m = re.search(r"\tcall\t#(\d+)", line)
        if m and cur:
            calls[cur].add(int(m.group(1)))
    return {f: {names.get(a, hex(a)) for a in cs} for f, cs in calls.items()}


def _reachable(graph, root, stop=()):
    seen, todo = set(), [root]
    while todo:
        f = todo.pop()
        if f not in seen and f not in stop:
            seen.add(f)
            todo += list(graph.get(f, ()))
    return seen


def test_no_64bit_division_in_the_update(mcu_build):  # noqa: F811
    """dipahrs_update reaches no 64-bit division except through calib_finish (once, at the end
    of the rest calibration), and no division helper of the run-time library at all."""
    g = _call_graph(ELF)
    every = _reachable(g, "dipahrs_update")
    # (dq_mul_s32_s32_shr: the general-shift product, since wip/fset its own code on the MSP430,
    # a leaf two calls deep: the graph sees through the calls)
    assert "calib_finish" in every and "pf_update" in every and "dq_mul_s32_s32_shr" in every
    assert not {f for f in every if f.startswith("__mspabi_div") or f.startswith("__mspabi_rem")}
    per_sample = _reachable(g, "dipahrs_update", stop=("calib_finish",))
    divs = {f for f in per_sample if "div" in f}
    # 32-bit shift-and-subtract, when a test fires (detect.c's ratio_quotient, seven 32-bit
    # restoring steps for quotients < 128, delegates the rest to it)
    assert divs == {"dq_udiv32"}, divs
    assert "dq_udiv64_32" in every and "dq_sdiv64_32_round" in every    # the graph sees them


def test_saturating_calibration_sums_bit_identical_to_host(mcu_build):  # noqa: F811
    """A 5 s rest calibration whose field norm alternates ±~2^27 (Q16) around its first
    sample's: the norm's Σd² passes 2^64 and must saturate at INT64_MAX (calib.c's MSP430
    ADD/ADDC path of add64; a wrapped sum gives another σ and other outputs from the end of
    the calibration on — checked by removing the saturation). The F1611 image (in
    dipahrs.msp430iss) gives the host build's outputs sample for sample."""
    from dipahrs import msp430iss
    from dipahrs.reference import Settings
    from dipahrs.scenarios import random_trace
    qz = firmware.quantise(random_trace(seed=11, duration_s=6.0, rest_s=5.5))
    fields, cals = firmware.mcu_setup(qz, Settings().with_(particles=16))
    fields["calib_ms"] = 5000
    n = len(qz.dt_us)
    qz.mag[1::2] = 32767
    qz.mag[0::2] = 200
    qz.mag[0] = 16384
    sel = np.arange(n)
    recs = mspsim.filter_setup_records(fields, cals) + mspsim.filter_sample_records(
        qz.gyr[sel], qz.acc[sel], qz.mag[sel], qz.dt_us[sel])
    res = msp430iss.run_bench_blocks(ELF, mspsim.filter_blocks(recs, mspsim.bench_slot_bytes(ELF)))
    outs = [mspsim.parse_filter_output(r) for r in res.records[mspsim.FILTER_SETUP_RECORDS:]]
    host = mcu_bench.host_tuples(mcu_bench.host_outputs(qz, fields, cals, sel))
    assert len(outs) == len(host) == n
    first_bad = next((i for i, (a, b) in enumerate(zip(outs, host)) if a != b), None)
    assert first_bad is None, (first_bad, outs[first_bad], host[first_bad])
    n_cal = sum((o[9] & 4) != 0 for o in outs)
    assert 900 <= n_cal < n - 100                         # calibrated, then filtered
    # the norm's Σd² really passed 2^64 (float estimate of the core's Q16 norms, with margin)
    cm = cals[list(firmware.fx.SENSORS).index("mag")]
    v = np.clip(cm.to_float(qz.mag[:n_cal]) * 2 ** 16, -2 ** 29, 2 ** 29)
    nn = np.linalg.norm(v, axis=1)
    assert np.sum((nn - nn[0]) ** 2) > 1.05 * 2 ** 64
