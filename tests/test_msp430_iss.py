"""dipahrs.msp430iss, the cycle-counting instruction-set simulator, against mspdebug and the
manual.

* A hand-counted sequence (firmware/ports/msp430/tests/timing_seq.S: one instruction of every
  timing class) takes 90 cycles by SLAU049's tables; the simulator says 90, and with
  mspdebug's rules it says exactly what mspdebug measures (101: the constant-generator
  operands over-charged).
* The test images (multiply primitives, the run-time helpers at every width, the toy bench,
  the start-up code) and the filter bench image on a BROAD trial give the same records as in
  mspdebug and, with mspdebug's rules, the same cycles record for record; the filter's
  outputs are also bit-identical to the host build. So the SLAU049 count differs from
  mspdebug's only by the documented timing rules, not by what ran.
"""
import sys

import numpy as np
import pytest

from dipahrs import msp430iss, mspsim
from msp430_support import ROOT, image, mcu_build  # noqa: F401  (fixture)

sys.path.insert(0, str(ROOT / "scripts"))
import mcu_bench  # noqa: E402

FILTER_ELF = ROOT / "build" / "mcu" / "msp430f1611" / "filter_bench.elf"


def test_timing_sequence_hand_count(mcu_build):  # noqa: F811
    elf = image("timing")
    res = mspsim.Simulator(elf).run(brackets=("dq_timing_begin", "dq_timing_end"), n_brackets=1)
    assert len(res.brackets) == 1
    iss = msp430iss.Iss(elf)
    assert iss.run_until(["dq_timing_begin"]) == 0
    c0 = iss.counters
    assert iss.run_until(["dq_timing_end"]) == 0
    c1 = iss.counters
    assert c1.cycles - c0.cycles == 90                          # SLAU049, by hand
    assert c1.cycles_mspdebug - c0.cycles_mspdebug == res.brackets[0] == 101
    assert c1.instructions - c0.instructions == 34
    # and the program finishes normally
    out = msp430iss.run_bench(elf)
    assert "timing ok" in out.info and out.exit_code == 0


@pytest.mark.parametrize("name", ["mul_mpy16", "mul_mpy32_at130", "mspabi_none", "mspabi_16bit",
                                  "toy_bench", "crt0_stack12"])
def test_images_match_mspdebug(mcu_build, name):  # noqa: F811
    elf = image(name)
    ref = mspsim.run_bench(elf)
    got = msp430iss.run_bench(elf)
    assert got.records == ref.records and len(got.records) > 0
    assert got.cycles_mspdebug == ref.cycles
    assert all(t <= d for t, d in zip(got.cycles, got.cycles_mspdebug))


@pytest.mark.broad
def test_filter_bench_matches_mspdebug_and_host(mcu_build, broad_dir):  # noqa: F811
    tr = mcu_bench.load_trial(broad_dir, "36_disturbed_attached_magnet_5cm")
    n_after = 40
    qz, s, fields, cals, sel = mcu_bench.prepare(tr, n_after)
    outs, cycles, res = mcu_bench.run_mcu(FILTER_ELF, qz, fields, cals, sel)
    recs = mspsim.filter_setup_records(fields, cals) + mspsim.filter_sample_records(
        qz.gyr[sel], qz.acc[sel], qz.mag[sel], qz.dt_us[sel])
    blocks = mspsim.filter_blocks(recs, mspsim.bench_slot_bytes(FILTER_ELF))
    k = mspsim.FILTER_SETUP_RECORDS
    got = msp430iss.run_bench_blocks(FILTER_ELF, blocks, profile_from_record=k + len(sel) - n_after)
    assert got.records == res.records
    assert got.cycles_mspdebug[k:] == cycles
    host = mcu_bench.host_tuples(mcu_bench.host_outputs(qz, fields, cals, sel))
    assert [mspsim.parse_filter_output(r) for r in got.records[k:]] == host
    true, dbg = np.array(got.cycles[-n_after:]), np.array(cycles[-n_after:])
    assert (true < dbg).all() and (true > 0.7 * dbg).all()
    # the flat profile accounts for the updates: the particle filter is its largest item
    names = [n for n, _ in got.profile]
    # (wip/pf3: on the MPY16 build the particle loop is pf_msp430.S's dq__pf_particles_m<N>)
    assert any(n == "pf_update" or n.startswith("dq__pf_particles") for n in names[:3])
    assert sum(c for _, c in got.profile) >= true.sum()


def test_iss_rejects_bad_input(tmp_path):
    bad = tmp_path / "x.elf"
    bad.write_bytes(b"not an elf")
    with pytest.raises(msp430iss.IssError, match="ELF"):
        msp430iss.Iss(bad)
    with pytest.raises(msp430iss.IssError, match="no such"):
        msp430iss.Iss(tmp_path / "missing.elf")


F5_ELF = ROOT / "build" / "mcu" / "msp430f5437a" / "filter_bench.elf"


@pytest.mark.broad
def test_f5437a_filter_bench_bit_identical_to_host(mcu_build, broad_dir):  # noqa: F811
    """The Shimmer3 image (MPY32 path at 0x4C0, -Oz, no forced inlining) has no mspdebug
    model; the ISS runs its base-ISA code (the F5437A's CPUX executes it the same; only the
    timing differs, so no cycles are reported for it) with the multiplier at 0x4C0."""
    tr = mcu_bench.load_trial(broad_dir, "36_disturbed_attached_magnet_5cm")
    n_after = 40
    qz, s, fields, cals, sel = mcu_bench.prepare(tr, n_after)
    recs = mspsim.filter_setup_records(fields, cals) + mspsim.filter_sample_records(
        qz.gyr[sel], qz.acc[sel], qz.mag[sel], qz.dt_us[sel])
    blocks = mspsim.filter_blocks(recs, mspsim.bench_slot_bytes(F5_ELF))
    got = msp430iss.run_bench_blocks(F5_ELF, blocks, mpy_base=msp430iss.MPY32_BASE)
    k = mspsim.FILTER_SETUP_RECORDS
    setup = got.records[k - 1]
    assert not any(int.from_bytes(setup[2 * i:2 * i + 2], "little") for i in range(5))
    host = mcu_bench.host_tuples(mcu_bench.host_outputs(qz, fields, cals, sel))
    outs = [mspsim.parse_filter_output(r) for r in got.records[k:]]
    assert len(outs) == len(host) == len(sel)
    assert outs == host
    # with the multiplier at the F1xx address instead, the MPY32 build computes garbage
    bad = msp430iss.run_bench_blocks(F5_ELF, blocks[:2], mpy_base=msp430iss.MPY_BASE)
    assert [mspsim.parse_filter_output(r) for r in bad.records[k:]] != host[:len(bad.records) - k]
