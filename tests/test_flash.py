"""``dipahrs flash`` against a BSL peer on a pty (dipahrs.bsl_peer: TI's F1xx ROM BSL
protocol with NOR-flash semantics): the memory written must equal the image's loadable
segments; images for another MCU are refused; a missing port, no answer and a wrong password
give clear errors."""
from __future__ import annotations

import os
import random
import shutil
import subprocess
import time
import tty
from pathlib import Path

import pytest

from dipahrs import bsl_peer, cli, flash

from _ci import UNDER_CI

HAVE_CLANG = shutil.which("clang") is not None and shutil.which("ld.lld") is not None
needs_clang = pytest.mark.skipif(not HAVE_CLANG and not UNDER_CI,
                                 reason="clang/ld.lld not installed")

F1611_LD = """
MEMORY { RAM (rwx) : ORIGIN = 0x1100, LENGTH = 0x2800
         INFO (r)  : ORIGIN = 0x1000, LENGTH = 0x100
         ROM (rx)  : ORIGIN = 0x4000, LENGTH = 0xBFE0
         VECT (rx) : ORIGIN = 0xFFE0, LENGTH = 0x20 }
SECTIONS {
  .text : { *(.text*) *(.rodata*) } > ROM
  .data : { *(.data*) } > RAM AT > ROM
  .bss (NOLOAD) : { *(.bss*) *(COMMON) } > RAM
  .infoa : { KEEP(*(.infoa)) } > INFO
  .vectors 0xFFFE : { KEEP(*(.resetvec)) } > VECT
}
"""

APP_C = """
volatile unsigned int counter = 0x1234;
const unsigned char table[%(n)d] = {%(table)s};
__attribute__((section(".infoa"), used)) static const unsigned char calib[3] = {7, 8, 9};
void _start(void) __attribute__((noreturn));
void _start(void) { unsigned i = 0; for (;;) { counter += table[i++]; if (i >= %(n)du) i = 0; } }
__attribute__((section(".resetvec"), used)) static void (* const reset_vector)(void) = _start;
%(marker)s
"""


def build_elf(tmp: Path, name: str, marker: str | None = "msp430f1611", n: int = 1500, seed: int = 0) -> Path:
    r = random.Random(seed)
    src = tmp / f"{name}.c"
    mk = "" if marker is None else \
        f'__asm__(".section .dipahrs_mcu,\\"\\",@progbits\\n.asciz \\"{marker}\\"\\n.text\\n");'
    src.write_text(APP_C % {"n": n, "table": ",".join(str(r.randrange(256)) for _ in range(n)), "marker": mk})
    ld = tmp / "f1611.ld"
    ld.write_text(F1611_LD)
    obj, elf = tmp / f"{name}.o", tmp / f"{name}.elf"
    subprocess.run(["clang", "--target=msp430", "-mmcu=msp430f1611", "-ffreestanding", "-Os",
                    "-c", str(src), "-o", str(obj)], check=True)
    subprocess.run(["ld.lld", "-T", str(ld), str(obj), "-o", str(elf)], check=True)
    return elf


def ihex(segments) -> str:
    """Intel-HEX text of {address: bytes} (16-bit addresses, 16-byte records)."""
    lines = []
    for a, d in segments:
        for i in range(0, len(d), 16):
            chunk = d[i:i + 16]
            addr = a + i
            rec = bytes([len(chunk), addr >> 8, addr & 0xFF, 0]) + chunk
            lines.append(":" + (rec + bytes([(-sum(rec)) & 0xFF])).hex().upper())
    lines.append(":00000001FF")
    return "\n".join(lines) + "\n"


def expected_memory(segments, base=None) -> bytearray:
    """The F1611's 64 KB after flashing ``segments`` onto ``base`` (default: erased)."""
    mem = bytearray(base) if base is not None else bsl_peer.F1611Memory().mem[:]
    for a, d in segments:
        mem[a:a + len(d)] = d
    return mem


FLASH_RANGES = ((0x1000, 0x1100), (0x4000, 0x10000))


def flash_of(mem) -> bytes:
    return b"".join(bytes(mem[lo:hi]) for lo, hi in FLASH_RANGES)


class PtyPeer:
    def __init__(self, **kw):
        self.master, self.slave = os.openpty()
        tty.setraw(self.master)
        tty.setraw(self.slave)
        self.port = os.ttyname(self.slave)
        self.peer = bsl_peer.BslPeer(self.master, **kw).start()

    def close(self):
        self.peer.stop()
        os.close(self.slave)
        os.close(self.master)


@pytest.fixture
def make_peer():
    peers = []

    def make(**kw):
        p = PtyPeer(**kw)
        peers.append(p)
        return p
    yield make
    for p in peers:
        p.close()


def run_cli(*args):
    return cli.main(["flash", *map(str, args)])


@needs_clang
def test_flash_elf_writes_exactly_the_loadable_segments(tmp_path, make_peer, capsys):
    elf = build_elf(tmp_path, "app")
    img = flash.load_image(elf)
    assert img.marker == "msp430f1611"
    # .text (+.rodata), .data at its load address in flash, .infoa, the reset vector
    starts = [a for a, _ in img.segments]
    assert 0x1000 in starts and 0x4000 in starts and 0xFFFE in starts
    p = make_peer()
    assert run_cli("--port", p.port, "--no-reset-pattern", elf) == 0
    assert "flashed" in capsys.readouterr().out
    mem = p.peer.memory.mem
    assert flash_of(mem) == flash_of(expected_memory(img.segments))
    assert p.peer.log[0][0] == "mass_erase" and p.peer.errors == []
    assert p.peer.started_at == flash.reset_vector(img) and 0x4000 <= p.peer.started_at < 0xFFE0
    writes = [e for e in p.peer.log if e[0] == "write"]
    assert len(writes) > 6 and max(n for _, _, n in writes) <= 250     # many BSL blocks


def test_flash_intel_hex_and_ti_txt(tmp_path, make_peer):
    r = random.Random(3)
    segs = [(0x4000, bytes(r.randrange(256) for _ in range(1001))),       # odd length
            (0x5001, bytes(r.randrange(256) for _ in range(77))),         # odd start
            (0x1080, bytes(range(1, 40))),                                # info memory
            (0xFFFE, b"\x00\x40")]
    hexf = tmp_path / "app.hex"
    hexf.write_text(ihex(segs))
    p = make_peer()
    assert run_cli("--port", p.port, "--no-reset-pattern", hexf) == 0
    assert flash_of(p.peer.memory.mem) == flash_of(expected_memory(segs))
    txt = tmp_path / "app.txt"
    txt.write_text("".join(f"@{a:04x}\n" + "\n".join(" ".join(f"{b:02X}" for b in d[i:i + 16])
                                                       for i in range(0, len(d), 16)) + "\n"
                           for a, d in segs) + "q\n")
    p2 = make_peer()
    assert run_cli("--port", p2.port, "--no-reset-pattern", "--no-run", txt) == 0
    assert flash_of(p2.peer.memory.mem) == flash_of(expected_memory(segs))
    assert p2.peer.started_at is None


def _old_firmware(seed=9):
    r = random.Random(seed)
    vectors = bytes(r.randrange(256) for _ in range(30)) + b"\x00\x44"
    old = bsl_peer.F1611Memory()
    old.mem[0x4000:0x4800] = bytes(r.randrange(256) for _ in range(0x800))
    old.mem[0xFFE0:0x10000] = vectors
    return old, vectors


def test_password_unlocks_and_erases_only_the_touched_segments(tmp_path, make_peer):
    old, vectors = _old_firmware()
    before = bytes(old.mem)
    pw = tmp_path / "old.hex"
    pw.write_text(ihex([(0xFFE0, vectors)]))
    new = [(0x4200, bytes(range(256)) * 2), (0xFFFE, b"\x00\x42")]
    img = tmp_path / "new.hex"
    img.write_text(ihex(new))
    p = make_peer(memory=old)
    assert run_cli("--port", p.port, "--no-reset-pattern", "--password", pw, img) == 0
    assert "mass_erase" not in [e[0] for e in p.peer.log]
    want = bytearray(before)
    for seg in (0x4200, 0xFE00):                     # the two 512-byte segments written
        want[seg:seg + 512] = b"\xff" * 512
    want = expected_memory(new, want)
    assert flash_of(p.peer.memory.mem) == flash_of(want)
    assert p.peer.memory.mem[0x4000:0x4200] == before[0x4000:0x4200]   # untouched code kept


def test_wrong_password_is_a_clear_error_and_changes_nothing(tmp_path, make_peer, capsys):
    old, vectors = _old_firmware()
    before = bytes(old.mem)
    pw = tmp_path / "other.hex"
    pw.write_text(ihex([(0xFFE0, bytes(32))]))
    img = tmp_path / "new.hex"
    img.write_text(ihex([(0x4200, b"\x01\x02"), (0xFFFE, b"\x00\x42")]))
    p = make_peer(memory=old)
    assert run_cli("--port", p.port, "--no-reset-pattern", "--password", pw, img) == 2
    err = capsys.readouterr().err
    assert "rejected the password" in err and "without --password" in err and "Traceback" not in err
    assert bytes(p.peer.memory.mem) == before


def test_no_answer_missing_port_and_bad_options(tmp_path, make_peer, capsys):
    img = tmp_path / "app.hex"
    img.write_text(ihex([(0x4000, b"\x01\x02"), (0xFFFE, b"\x00\x40")]))
    p = make_peer(answer=False)
    assert run_cli("--port", p.port, "--no-reset-pattern", "--timeout", "0.1", img) == 2
    err = capsys.readouterr().err
    assert "no answer from a bootstrap loader" in err and p.port in err
    assert run_cli("--port", "/dev/ttyDIPAHRS-missing", "--no-reset-pattern", img) == 2
    assert "not found" in capsys.readouterr().err
    assert run_cli("--port", p.port, tmp_path / "nope.elf") == 2
    assert "image" in capsys.readouterr().err
    # a pty has no modem lines: the entry pattern cannot be sent, and the error says so
    p2 = make_peer()
    assert run_cli("--port", p2.port, "--timeout", "0.2", img) == 2
    err = capsys.readouterr().err
    assert "cannot drive RST/TEST" in err and "--no-reset-pattern" in err


@needs_clang
def test_images_for_another_mcu_are_refused(tmp_path, make_peer, capsys):
    p = make_peer()
    other = build_elf(tmp_path, "f5", marker="msp430f5437a")
    assert run_cli("--port", p.port, "--no-reset-pattern", other) == 2
    assert "built for msp430f5437a, not msp430f1611" in capsys.readouterr().err
    mine = build_elf(tmp_path, "f1", marker="msp430f1611")
    assert run_cli("--port", p.port, "--no-reset-pattern", "--mcu", "msp430f5437a", mine) == 2
    assert "built for msp430f1611, not msp430f5437a" in capsys.readouterr().err
    unmarked = build_elf(tmp_path, "um", marker=None)
    assert run_cli("--port", p.port, "--no-reset-pattern", unmarked) == 2
    assert "--allow-unmarked" in capsys.readouterr().err
    assert p.peer.log == []                                   # nothing was sent for any of them
    assert run_cli("--port", p.port, "--no-reset-pattern", "--allow-unmarked", unmarked) == 0


def test_address_ranges_and_reset_vector_are_checked(tmp_path, capsys):
    cases = {
        "ram.hex": ([(0x2000, b"\x01\x02"), (0xFFFE, b"\x00\x40")], "outside the msp430f1611's flash"),
        "f5.hex": ([(0x10000 - 0x10, b"\x00" * 0x10)], None),       # fits; no vector check below
        "novec.hex": ([(0x4000, b"\x01\x02")], "no reset vector"),
        "badvec.hex": ([(0x4000, b"\x01\x02"), (0xFFFE, b"\x00\x20")], "not in the msp430f1611's main flash"),
    }
    for name, (segs, msg) in cases.items():
        if msg is None:
            continue
        f = tmp_path / name
        f.write_text(ihex(segs))
        assert run_cli("--port", "/dev/null", "--no-reset-pattern", f) == 2
        assert msg in capsys.readouterr().err, name
    # code below 0x5C00 is RAM on the F5437A: an F1611 image is refused there
    f = tmp_path / "low.hex"
    f.write_text(ihex([(0x4000, b"\x01\x02"), (0xFFFE, b"\x00\x40")]))
    assert run_cli("--port", "/dev/null", "--mcu", "msp430f5437a", f) == 2
    assert "outside the msp430f5437a's flash" in capsys.readouterr().err
    # not an MSP430 ELF at all
    exe = shutil.which("true")
    if exe:
        assert run_cli("--port", "/dev/null", exe) == 2
        assert "not MSP430" in capsys.readouterr().err


def test_device_id_of_another_mcu_is_refused(tmp_path, make_peer, capsys):
    img = tmp_path / "app.hex"
    img.write_text(ihex([(0x4000, b"\x01\x02"), (0xFFFE, b"\x00\x40")]))
    p = make_peer(memory=bsl_peer.F1611Memory(device_id=0xF149))
    assert run_cli("--port", p.port, "--no-reset-pattern", img) == 2
    assert "not a msp430f1611 (device id 0xf149" in capsys.readouterr().err
    assert not [e for e in p.peer.log if e[0] == "write"]


def test_verify_catches_a_flash_that_did_not_take(tmp_path, make_peer, capsys):
    """A device whose segment erase does nothing: programming over old data cannot set bits."""
    old, vectors = _old_firmware()
    pw = tmp_path / "old.hex"
    pw.write_text(ihex([(0xFFE0, vectors)]))
    img = tmp_path / "new.hex"
    img.write_text(ihex([(0x4000, b"\xff" * 64), (0xFFFE, b"\x00\x44")]))
    p = make_peer(memory=old)
    p.peer.memory.segment = lambda a: (a, a)                 # erase is a no-op
    assert run_cli("--port", p.port, "--no-reset-pattern", "--password", pw, img) == 2
    assert "verify failed at 0x4000" in capsys.readouterr().err


def test_the_peer_speaks_the_protocol_python_msp430_tools_implements():
    """Cross-check of the peer with the package's own (unmodified) F1xx BSL client."""
    from msp430.bsl.target import SerialBSL
    import serial

    pp = PtyPeer()
    try:
        dev = SerialBSL()
        dev.serial = serial.serial_for_url(pp.port, baudrate=9600, timeout=1)
        dev.ignore_answer = False
        dev.BSL_MERAS()
        dev.BSL_TXPWORD(b"\xff" * 32)
        data = bytes(range(200)) + bytes(range(100))
        dev.memory_write(0x4000, data)
        assert dev.memory_read(0x4000, len(data)) == data
        assert dev.BSL_RXBLK(0x0FF0, 2) == b"\xf1\x6c"
        dev.BSL_ERASE(0x4000)
        assert dev.memory_read(0x4000, 4) == b"\xff" * 4
        dev.serial.close()
        assert pp.peer.errors == []
    finally:
        pp.close()


def test_makefile_has_a_flash_target():
    mk = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    assert "\nflash:" in mk and "dipahrs flash" in mk and "$(PORT)" in mk and "$(IMAGE)" in mk


# --- F5xx (MSP430F5437A, Shimmer3) ---------------------------------------------------------------
def ihex32(segments) -> str:
    """Intel-HEX with extended linear address records (type 04) for 20-bit addresses."""
    lines, upper = [], None
    for a, d in segments:
        for i in range(0, len(d), 16):
            addr = a + i
            if addr >> 16 != upper:
                upper = addr >> 16
                rec = bytes([2, 0, 0, 4, upper >> 8, upper & 0xFF])
                lines.append(":" + (rec + bytes([(-sum(rec)) & 0xFF])).hex().upper())
            chunk = d[i:i + 16]
            lo = addr & 0xFFFF
            rec = bytes([len(chunk), lo >> 8, lo & 0xFF, 0]) + chunk
            lines.append(":" + (rec + bytes([(-sum(rec)) & 0xFF])).hex().upper())
    return "\n".join(lines + [":00000001FF"]) + "\n"


class PtyPeer5(PtyPeer):
    def __init__(self, **kw):
        self.master, self.slave = os.openpty()
        tty.setraw(self.master)
        tty.setraw(self.slave)
        self.port = os.ttyname(self.slave)
        self.peer = bsl_peer.Bsl5Peer(self.master, **kw).start()


def test_flash_f5437a_including_memory_above_64k(tmp_path, capsys):
    r = random.Random(12)
    segs = [(0x1800, bytes(range(1, 65))),                                # info memory
            (0x5C00, bytes(r.randrange(256) for _ in range(700))),
            (0x10000 - 0x80, bytes(r.randrange(256) for _ in range(0x7E)) + b"\x00\x5c"),
            (0x20000, bytes(r.randrange(256) for _ in range(333)))]       # above 64 KB
    img = tmp_path / "s3.hex"
    img.write_text(ihex32(segs))
    pre = bsl_peer.F5437AMemory()
    pre.mem[0x1800:0x1840] = b"\x00" * 0x40                              # old info data
    pp = PtyPeer5(memory=pre)
    try:
        assert run_cli("--port", pp.port, "--mcu", "msp430f5437a", "--no-reset-pattern", img) == 0, \
            capsys.readouterr().err
        want = bsl_peer.F5437AMemory()
        for a, d in segs:
            want.mem[a:a + len(d)] = d
        assert pp.peer.memory.mem == want.mem
        t_end = time.monotonic() + 3                   # LOAD PC has no answer: let it arrive
        while pp.peer.started_at is None and time.monotonic() < t_end:
            time.sleep(0.01)
        assert pp.peer.started_at == 0x5C00 and pp.peer.errors == []
    finally:
        pp.close()


def test_f5437a_wrong_password_and_no_answer(tmp_path, capsys):
    img = tmp_path / "s3.hex"
    img.write_text(ihex32([(0x5C00, b"\x01\x02"), (0xFFFE, b"\x00\x5c")]))
    pw = tmp_path / "old.hex"
    pw.write_text(ihex32([(0xFFE0, bytes(32))]))
    vectors = bytes(range(32))
    pp = PtyPeer5(vectors=vectors)
    try:
        assert run_cli("--port", pp.port, "--mcu", "msp430f5437a", "--no-reset-pattern",
                       "--password", pw, img) == 2
        err = capsys.readouterr().err
        assert "rejected the password" in err and "mass-erases" in err
        assert ("mass_erase", 0, 0) in pp.peer.log                     # as the F5xx BSL does
    finally:
        pp.close()
    dead = PtyPeer5(answer=False)
    try:
        assert run_cli("--port", dead.port, "--mcu", "msp430f5437a", "--no-reset-pattern",
                       "--timeout", "0.1", img) == 2
        assert "no answer from a bootstrap loader" in capsys.readouterr().err
    finally:
        dead.close()


def test_corrupted_intel_hex_is_refused(tmp_path, capsys):
    good = ihex([(0x4000, b"\x01\x02\x03\x04"), (0xFFFE, b"\x00\x40")])
    bad = good.replace("01020304", "01020305", 1)
    f = tmp_path / "bad.hex"
    f.write_text(bad)
    assert run_cli("--port", "/dev/null", f) == 2
    assert "checksum error" in capsys.readouterr().err


def test_write_and_verify_reports_the_first_differing_byte():
    """flash.write_and_verify (both BSL paths): every block written in order with progress,
    then read back; the first byte that differs (or is missing) is named with its address."""
    from dipahrs import flash
    from dipahrs.errors import DipahrsError
    mem, said = {}, []

    def write(a, d):
        mem[a] = bytes(d)

    def say(msg, progress=False):
        said.append(msg)
    blocks = [(0x4000, b"\x01\x02\x03\x04"), (0x10000, b"\xaa\xbb")]
    assert flash.write_and_verify(blocks, write, lambda a, n: mem[a][:n], say, 5) == 6
    assert mem == dict(blocks) and said[:2] == ["written 4/6 bytes", "written 6/6 bytes"]
    assert said[-1].startswith("verified 6 bytes")
    with pytest.raises(DipahrsError, match=r"verify failed at 0x10001: wrote 0xbb, read 0xbf"):
        flash.write_and_verify(blocks, write, lambda a, n: mem[a][:1] + b"\xbf" if a == 0x10000 else mem[a], say, 5)
    with pytest.raises(DipahrsError, match=r"verify failed at 0x4003: wrote 0x04, read nothing"):
        flash.write_and_verify(blocks, write, lambda a, n: mem[a][:3], say, 4)
