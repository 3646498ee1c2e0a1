#!/usr/bin/env python3
"""Prove that a source change leaves the generated code unchanged (a refactor of headers,
assembly macros or comments that must be byte-identical in its output).

    scripts/check_same_code.py snapshot DIR   # before the change, after `make firmware mcu-test-images ...`
    scripts/check_same_code.py compare DIR    # after the change and the same rebuild

snapshot copies every MSP430 object and image under build/mcu (both MCUs' rt/, core/, bench/
objects, the test objects, the ELF images) and the node images, and compiles the core
(firmware/core/src/*.c) for the host with gcc twice -- the strict release flags and the UBSan
flags of host/dipahrs/firmware.py -- into DIR/host/{release,ubsan}/*.o.

compare rebuilds the host objects the same way and, for every snapshot file, compares
  * the whole file (cmp),
  * for ELF files: the contents of every section (llvm-objdump -s), the disassembly with
    relocations (llvm-objdump -d -r --no-show-raw-insn) and the symbol table (llvm-nm -S),
    with the file-name header lines removed.
It prints one line per differing file and a summary; exit status 1 if any file's code, data,
relocations or symbols differ, or a snapshot file has no counterpart. Files that differ only
outside those (e.g. an archive's timestamps) are reported as "same code" and do not fail.
"""
from __future__ import annotations

import argparse
import filecmp
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "host"))

GLOBS = ["build/mcu/**/*.o", "build/mcu/**/*.elf", "build/mcu/**/*.a", "build/node/**/*.elf"]
OBJDUMP = shutil.which("llvm-objdump") or "llvm-objdump"
NM = shutil.which("llvm-nm") or "llvm-nm"


def _host_objects(out: Path) -> list[Path]:
    from dipahrs import firmware as fw  # the flags the binding builds with

    cc = fw._compiler()
    done = []
    for variant in ("release", "ubsan"):
        d = out / "host" / variant
        d.mkdir(parents=True, exist_ok=True)
        v = fw.VARIANTS[variant]
        for src in fw._sources():
            obj = d / (src.stem + ".o")
            cmd = [cc, *fw.STRICT, *fw.CAPACITY, *v["cflags"], f"-I{fw.INCLUDE}", "-c", str(src), "-o", str(obj)]
            subprocess.run(cmd, check=True, cwd=ROOT)
            done.append(obj)
    return done


def _files() -> list[Path]:
    seen = set()
    for g in GLOBS:
        for p in ROOT.glob(g):
            if p.is_file():
                seen.add(p.relative_to(ROOT))
    return sorted(seen)


def _dump(path: Path) -> str:
    """Section contents, disassembly with relocations and symbols; no file names."""
    parts = []
    for cmd in ([OBJDUMP, "-s", str(path)], [OBJDUMP, "-d", "-r", "--no-show-raw-insn", str(path)],
                [NM, "-S", "-n", str(path)]):
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            return f"<{cmd[0]} failed: {r.stderr.strip()}>"
        parts.append("\n".join(line for line in r.stdout.splitlines()
                               if str(path) not in line and "file format" not in line))
    return "\n".join(parts)


def snapshot(out: Path) -> int:
    if out.exists():
        shutil.rmtree(out)
    files = _files()
    for rel in files:
        dst = out / "tree" / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, dst)
    host = _host_objects(out)
    print(f"snapshot {out}: {len(files)} MSP430 files, {len(host)} host objects")
    return 0


def compare(out: Path) -> int:
    new_host = out / "host_now"
    if new_host.exists():
        shutil.rmtree(new_host)
    _host_objects(new_host)
    pairs = []
    for old in sorted((out / "tree").rglob("*")):
        if old.is_file():
            pairs.append((old, ROOT / old.relative_to(out / "tree")))
    for old in sorted((out / "host").rglob("*.o")):
        pairs.append((old, new_host / "host" / old.relative_to(out / "host")))
    identical = same_code = 0
    bad = []
    for old, new in pairs:
        label = str(old.relative_to(out))
        if not new.is_file():
            bad.append(f"MISSING  {label}")
            continue
        if filecmp.cmp(old, new, shallow=False):
            identical += 1
            continue
        if _dump(old) == _dump(new):
            same_code += 1
            print(f"same code, other bytes differ: {label}")
            continue
        bad.append(f"DIFFERS  {label}")
    for b in bad:
        print(b)
    print(f"{len(pairs)} files: {identical} byte-identical, {same_code} same code (other bytes differ), "
          f"{len(bad)} differ or missing")
    return 1 if bad else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("mode", choices=["snapshot", "compare"])
    ap.add_argument("dir", type=Path)
    a = ap.parse_args(argv)
    return snapshot(a.dir) if a.mode == "snapshot" else compare(a.dir)


if __name__ == "__main__":
    sys.exit(main())
