#!/usr/bin/env python3
"""Node image figures: sizes and cycles per sample in the simulator -> docs/NODE.md ("Measured").

Runs ``dipahrs sim`` on a BROAD trial (default 02, 400 samples, 0.5 s rest calibration so that
the filter runs for most of them) and reads the images' sizes; writes the section between
``<!-- begin: node-bench -->`` and ``<!-- end: node-bench -->`` of docs/NODE.md and prints it.
Cycle counts are mspdebug 0.22's (an upper bound, docs/MSP430.md).

Usage: python scripts/bench_node.py [BROAD_DIR] [--samples N] [--trial STEM] [--no-write]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "host"))
sys.path.insert(0, str(ROOT / "scripts"))

from docsection import replace_section  # noqa: E402
from dipahrs import mspsim, sim, traces  # noqa: E402
from dipahrs.evaluate import resolve_settings  # noqa: E402

OUT = ROOT / "build" / "mcu" / "msp430f1611"


def _object_sizes() -> dict:
    out = {}
    for part in ("core", "link", "app", "board"):
        objs = sorted((OUT / "node" / part).glob("*.o"))
        if part == "board":
            objs = [o for o in objs if o.stem != "board_sim"]
        total = 0
        for o in objs:
            txt = subprocess.run(["llvm-size", str(o)], capture_output=True, text=True, check=True).stdout
            text, data = txt.splitlines()[1].split()[:2]
            total += int(text) + int(data)
        out[part] = total
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("broad", nargs="?", default=str(ROOT.parent / "shared" / "data" / "broad"))
    ap.add_argument("--trial", default="02_undisturbed_slow_rotation_B")
    ap.add_argument("--samples", type=int, default=400)
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    path = next((p for p in traces.broad_trials(args.broad) if p.stem == args.trial), None)
    if path is None:
        print(f"bench_node: trial {args.trial} not found in {args.broad}", file=sys.stderr)
        return 2
    tr = traces.load(path)
    s = resolve_settings(tr, "default", {"calib_s": 0.5})
    res = sim.simulate(tr, args.samples, settings=s)
    sim_size = mspsim.image_size(OUT / "node_sim.elf")
    node_elf = OUT / "node.elf"
    log = OUT / "node" / "node_link.log"
    if node_elf.is_file():
        fb = mspsim.image_size(node_elf).flash_bytes
        node_line = (f"flash {fb:,} B (with the 32 B vector table): {0xBFE0 - (fb - 32):,} B of the "
                     f"F1611's 49,120 B left; static RAM {mspsim.image_size(node_elf).ram_bytes:,} B")
    else:
        import re
        over = re.findall(r"overflowed by (\d+) bytes", log.read_text()) if log.is_file() else []
        node_line = (f"**does not fit**: {int(over[-1]):,} B over the F1611's 49,120 B of flash"
                     if over else "not built")
    parts = _object_sizes()
    body = "\n".join([
        f"`python scripts/bench_node.py` (`make bench-node`): BROAD {args.trial}, first {res['samples_in']} "
        f"samples, `calib_s=0.5`, the default settings otherwise ({s.particles} particles); "
        "clang 14, the core `-Os -fno-inline` (as the filter bench image), the rest `-Oz`; mspdebug 0.22 cycle counts (over-counted: upper bounds).",
        "",
        "| | |",
        "|---|---|",
        f"| `dipahrs sim` | bit-exact: {res['bit_exact']}, max {res['max_deg_vs_host']}° vs the host build, "
        f"{res['frames_ok']} frames, {res['crc_errors']} CRC errors, {res['seq_gaps']} gaps, "
        f"{res['filter_samples']} samples after the rest calibration |",
        f"| cycles per sample, whole node (receive REPLAY + update + send ORIENTATION), per input chunk | "
        f"{res['cycles_per_frame_min']:,.0f} (rest calibration) … {res['cycles_per_frame_max']:,.0f} (filter) |",
        f"| at 8 MHz | the filter at {8e6 / res['cycles_per_frame_max']:.1f} Hz at most |",
        f"| `node_sim.elf` | flash {sim_size.flash_bytes:,} B, static RAM {sim_size.ram_bytes:,} B "
        f"(6,154 B of it the sim buffers), stack high-water {res['stack_bytes']:,} B |",
        f"| `node.elf` | {node_line} |",
        f"| code by part (objects) | core {parts['core']:,} B, link {parts['link']:,} B, application "
        f"{parts['app']:,} B, F1611 board + Shimmer2r sensors + mem {parts['board']:,} B |",
        f"| simulator time | {res['sim_seconds']:.1f} s for {res['samples_in']} samples |",
    ])
    print(body)
    if not args.no_write:
        replace_section(ROOT / "docs" / "NODE.md", "node-bench", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
