"""Call-site profile of a core function on the simulated MSP430F1611 (mspdebug 0.22 cycle
counts: upper bounds, the simulator charges constant-generator operands as memory reads).

Breaks at every call instruction of FUNCTION and the instruction after it (and at its entry
and returns), runs the filter bench image on a BROAD trial (rest calibration, then N updates,
the second half from just before the first distorted sample), and prints the median cycles
between consecutive breakpoints: "call f -> after f" is the cost of one call of f, the other
rows the code between calls. A summary sums the medians per callee.

    python scripts/mcu_profile.py build/mcu/msp430f1611/filter_bench.elf update_one
    make mcu-profile FUNC=propagate

Promoted from an ad-hoc tool (engineer B): argument parsing, clear errors, the trial and the
sample count as options, the per-callee summary, segments below --min-cycles hidden.
"""
from __future__ import annotations

import argparse
import collections
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "host"))
sys.path.insert(0, str(ROOT / "scripts"))

import numpy as np                     # noqa: E402

from dipahrs import mspsim            # noqa: E402
from dipahrs.errors import DipahrsError   # noqa: E402
import mcu_bench as mb                 # noqa: E402

BATCH = 26          # breakpoints per simulator run (mspdebug keeps a small table)


def call_sites(elf: Path, func: str):
    """(sorted breakpoint addresses, address → label) of FUNCTION's body."""
    try:
        dis = subprocess.run(["llvm-objdump", "-d", "--no-show-raw-insn", str(elf)],
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        raise DipahrsError(f"llvm-objdump failed on {elf}: {e}") from None
    m = re.search(rf"<{re.escape(func)}>:\n(.*?)\n\n", dis, re.S)
    if m is None:
        raise DipahrsError(f"{elf}: no function {func!r} (static functions may be inlined; "
                           "see llvm-nm)")
    syms = {s.address: s.name for s in mspsim.read_symbols(elf).values() if s.kind in "Tt"}
    lines = [(int(ln.split(":")[0], 16), ln.split(":", 1)[1].strip())
             for ln in m.group(1).splitlines() if ":" in ln]
    label = {lines[0][0]: "entry"}
    for i, (a, ins) in enumerate(lines):
        c = re.match(r"call\s+#(\d+)", ins)
        if c:
            tgt = int(c.group(1))
            name = syms.get(tgt, hex(tgt))
            label[a] = "call " + name
            if i + 1 < len(lines):
                label[lines[i + 1][0]] = "after " + name
        if ins.startswith("ret"):
            label[a] = "ret"
    return sorted(label), label


def input_blocks(elf: Path, broad: Path, trial: str, n_after: int):
    tr = mb.load_trial(broad, trial)
    qz, _s, fields, cals, sel = mb.prepare(tr, n_after, distorted=True)
    n_cal = int(np.ceil(fields["calib_ms"] * 1000 / int(qz.dt_us[0]))) + 2
    c_sel, r_sel = sel[:n_cal], sel[n_cal:]
    slot = mspsim.bench_slot_bytes(elf)
    cblocks = mspsim.filter_blocks(mspsim.filter_setup_records(fields, cals)
                                   + mspsim.filter_sample_records(qz.gyr[c_sel], qz.acc[c_sel],
                                                                  qz.mag[c_sel], qz.dt_us[c_sel]), slot)
    rblocks = mspsim.filter_blocks(mspsim.filter_sample_records(qz.gyr[r_sel], qz.acc[r_sel],
                                                                qz.mag[r_sel], qz.dt_us[r_sel]), slot)
    if len(rblocks) != 1:
        raise DipahrsError(f"--n-after {n_after}: the updates must fit one input block "
                           f"({len(rblocks)} needed); use fewer")
    return cblocks + rblocks


def _put(data: bytes, addr: int):
    return [f"mw 0x{addr + i:x} " + " ".join(f"0x{b:02x}" for b in data[i:i + 128])
            for i in range(0, len(data), 128)]


def profile(elf: Path, func: str, broad: Path, trial: str, n_after: int, stops_per_bp: int = 90):
    addrs, label = call_sites(elf, func)
    blocks = input_blocks(elf, broad, trial, n_after)
    seg = collections.defaultdict(list)
    sim = mspsim.Simulator(elf, timeout_s=600)
    slota, cont = sim.address(mspsim.BENCH_INPUT), sim.address(mspsim.BENCH_CONTINUE)
    for k in range(0, len(addrs), BATCH):
        part = addrs[k:k + BATCH + 1]
        script = [f"setbreak 0x{sim.address(mspsim.BENCH_REFILL):x}"]
        for b in blocks[1:]:
            script += ["run"] + _put(b, slota) + _put(b"\1\0", cont)
        script += ["delbreak 2"] + [f"setbreak 0x{a:x}" for a in part]
        script += ["run", "simio info tr"] * (len(part) * stops_per_bp)
        res = sim.run(writes=[(mspsim.BENCH_INPUT, blocks[0])], script=script, stack=False)
        prev = None
        for st in res.stops:
            if prev is not None and st.pc in label and prev.pc in label and st.cycles is not None:
                seg[(prev.pc, st.pc)].append(st.cycles - prev.cycles)
            prev = st
    return seg, label


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("elf", type=Path, nargs="?",
                    default=ROOT / "build/mcu/msp430f1611/filter_bench.elf")
    ap.add_argument("function", nargs="?", default="update_one")
    ap.add_argument("--broad", type=Path, default=ROOT.parent / "shared/data/broad")
    ap.add_argument("--trial", default="36_disturbed_attached_magnet_5cm")
    ap.add_argument("--n-after", type=int, default=60, help="filter updates after the rest calibration")
    ap.add_argument("--min-cycles", type=float, default=0.0, help="hide segments with a smaller median")
    a = ap.parse_args(argv)
    try:
        if not a.elf.is_file():
            raise DipahrsError(f"{a.elf}: no such image (run `make firmware`)")
        if not a.broad.is_dir():
            raise DipahrsError(f"{a.broad}: BROAD trials not found (--broad)")
        seg, label = profile(a.elf, a.function, a.broad, a.trial, a.n_after)
    except DipahrsError as e:
        print(f"mcu_profile: {e}", file=sys.stderr)
        return 2
    callee = collections.Counter()
    print(f"{a.function} on {a.trial} (mspdebug 0.22 cycles, upper bounds; median per visit)")
    for (x, y), v in sorted(seg.items()):
        if y <= x:
            continue
        m = float(np.median(v))
        if label[x].startswith("call ") and label[y] == "after " + label[x][5:]:
            callee[label[x][5:]] += m
        if m >= a.min_cycles:
            print(f"{x:5x}->{y:5x} {label[x]:>30s} -> {label[y]:<30s} n={len(v):4d} median={m:8.0f}")
    print("\nper callee (sum of the medians of its call sites):")
    for name, c in callee.most_common():
        print(f"  {name:34s} {c:9.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
