"""``dipahrs flash``: write a firmware image to a node through the MSP430 bootstrap loader.

The F1xx ROM BSL (MSP430F1611, Shimmer2r) is driven through python-msp430-tools'
``msp430.bsl.target.SerialBSL`` (its command set, checksums, block splitting, sync and the
RST/TEST entry sequence on DTR/RTS) with the low-level ``bsl()`` exchange replaced: the
package's own compares the bytes it reads with ``''`` and so, on Python 3, reports a timeout
as "unexpected answer b''". Its F5xx UART BSL (``msp430.bsl5.uart``) does not run on Python 3
(``ord()`` of ints, str/bytes comparisons throughout), so the F5xx protocol (MSP430F5437A,
Shimmer3) is implemented here from TI's SLAU319. Images are read with ``msp430.memory``
(ELF, Intel-HEX, TI-TXT).

How an image declares its MCU (``docs/PROTOCOL.md`` "Flashing" and the command's help):

1. An ELF carries a non-allocated section ``.dipahrs_mcu`` holding the MCU name as ASCII,
   NUL-terminated (e.g. ``msp430f1611``). A different name is refused; an ELF without the
   section is refused unless ``--allow-unmarked``. ``e_machine`` must be MSP430 (105).
2. Every image (ELF, Intel-HEX, TI-TXT) must lie entirely inside the MCU's main and
   information flash, and must set the reset vector (0xFFFE) to an address in main flash.
3. On the device, the F1xx BSL's device id (0x0FF0) must be the MCU's (0xF16C for F161x).
"""
from __future__ import annotations

import binascii
import struct
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional, Tuple

from .errors import DipahrsError, SettingsError

EM_MSP430 = 105
MARKER_SECTION = b".dipahrs_mcu"


@dataclass(frozen=True)
class McuSpec:
    name: str
    family: str                              # "f1xx" or "f5xx"
    main: Tuple[int, int]                    # main flash, inclusive
    info: Tuple[int, int]                    # information flash, inclusive
    main_segment: int                        # erase granularity of main flash, bytes
    info_segment: int
    device_id: Optional[int]                 # F1xx: big-endian word at 0x0FF0


MCUS = {
    "msp430f1611": McuSpec("msp430f1611", "f1xx", (0x4000, 0xFFFF), (0x1000, 0x10FF), 512, 128, 0xF16C),
    "msp430f5437a": McuSpec("msp430f5437a", "f5xx", (0x5C00, 0x45BFF), (0x1800, 0x19FF), 512, 128, None),
}


# --- images ---------------------------------------------------------------------------------------
@dataclass
class Image:
    path: Path
    fmt: str
    segments: List[Tuple[int, bytes]]        # (address, data), sorted, non-overlapping
    marker: Optional[str]                    # .dipahrs_mcu contents (ELF), None if absent

    @property
    def size(self) -> int:
        return sum(len(d) for _, d in self.segments)

    def byte_at(self, a: int) -> Optional[int]:
        for start, d in self.segments:
            if start <= a < start + len(d):
                return d[a - start]
        return None


def _elf_sections(data: bytes):
    """(name, flags, type, bytes) of every section of a little-endian ELF32, and e_machine."""
    if data[:4] != b"\x7fELF":
        raise ValueError("not an ELF file")
    if data[4] != 1 or data[5] != 1:
        raise ValueError("not a little-endian 32-bit ELF")
    (e_type, e_machine, _v, _entry, _phoff, shoff, _flags, _ehsize, _phentsize, _phnum,
     shentsize, shnum, shstrndx) = struct.unpack_from("<HHIIIIIHHHHHH", data, 16)
    secs = []
    for i in range(shnum):
        secs.append(struct.unpack_from("<IIIIIIIIII", data, shoff + i * shentsize))
    names = secs[shstrndx] if shnum else None
    out = []
    for name_off, sh_type, sh_flags, _addr, off, size, *_ in secs:
        name = b""
        if names is not None:
            s = data[names[4] + name_off:]
            name = s[:s.index(b"\0")]
        body = data[off:off + size] if sh_type != 8 else b""        # 8 = SHT_NOBITS
        out.append((name, sh_flags, sh_type, body))
    return e_machine, out


def load_image(path: Path) -> Image:
    """Read an ELF, Intel-HEX or TI-TXT image; raise DipahrsError naming the file."""
    import msp430.memory

    if not path.is_file():
        raise DipahrsError(f"image {path} not found")
    raw = path.read_bytes()
    marker = None
    if raw[:4] == b"\x7fELF":
        fmt = "elf"
        if raw[4:6] != b"\x01\x01":
            kind = "64-bit" if raw[4] == 2 else "big-endian" if raw[5] == 2 else "malformed"
            raise DipahrsError(f"image {path} is a {kind} ELF, not MSP430 (32-bit little-endian)")
        try:
            machine, sections = _elf_sections(raw)
        except (ValueError, struct.error) as e:
            raise DipahrsError(f"image {path}: broken ELF ({e})") from None
        if machine != EM_MSP430:
            raise DipahrsError(f"image {path} is an ELF for machine {machine}, not MSP430 ({EM_MSP430})")
        for name, flags, _t, body in sections:
            if name == MARKER_SECTION:
                if flags & 0x2:                                          # SHF_ALLOC
                    raise DipahrsError(f"image {path}: section .dipahrs_mcu must not be allocated "
                                       "(it would be written to the device)")
                marker = body.split(b"\0")[0].decode("ascii", "replace").strip().lower()
    else:
        head = raw.lstrip()[:1]
        fmt = "ihex" if head == b":" else "titext" if head == b"@" else None
        if fmt is None:
            raise DipahrsError(f"image {path}: not ELF, Intel-HEX or TI-TXT")
    if fmt == "ihex":
        _check_ihex(path, raw)           # msp430.memory does not check record checksums
    try:
        mem = msp430.memory.load(str(path), format=fmt)
    except Exception as e:                       # the package raises plain Exceptions
        raise DipahrsError(f"image {path}: cannot read it as {fmt} ({e})") from None
    segs = sorted((s.startaddress, bytes(s.data)) for s in mem.segments if len(s.data))
    if not segs:
        raise DipahrsError(f"image {path} contains no data to write")
    merged: List[Tuple[int, bytes]] = []
    for a, d in segs:
        if merged and a < merged[-1][0] + len(merged[-1][1]):
            raise DipahrsError(f"image {path}: overlapping data at 0x{a:04x}")
        if merged and a == merged[-1][0] + len(merged[-1][1]):
            merged[-1] = (merged[-1][0], merged[-1][1] + d)
        else:
            merged.append((a, d))
    return Image(path, fmt, merged, marker)


def _check_ihex(path: Path, raw: bytes) -> None:
    for n, line in enumerate(raw.splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        try:
            rec = bytes.fromhex(line[1:].decode("ascii"))
        except ValueError:
            raise DipahrsError(f"image {path} line {n}: not an Intel-HEX record") from None
        if not line.startswith(b":") or len(rec) < 5 or len(rec) != rec[0] + 5:
            raise DipahrsError(f"image {path} line {n}: malformed Intel-HEX record")
        if sum(rec) & 0xFF:
            raise DipahrsError(f"image {path} line {n}: Intel-HEX checksum error (corrupted file?)")


def check_image(img: Image, mcu: McuSpec, allow_unmarked: bool = False) -> None:
    """Refuse an image built for another MCU (see the module doc for the rule)."""
    if img.fmt == "elf":
        if img.marker is None and not allow_unmarked:
            raise DipahrsError(
                f"image {img.path} does not say which MCU it is for (no .dipahrs_mcu section); "
                f"pass --allow-unmarked to flash it to a {mcu.name} on its addresses alone")
        if img.marker is not None and img.marker != mcu.name:
            raise DipahrsError(f"image {img.path} was built for {img.marker}, not {mcu.name}: refusing")
    for a, d in img.segments:
        end = a + len(d) - 1
        if not any(lo <= a and end <= hi for lo, hi in (mcu.main, mcu.info)):
            raise DipahrsError(
                f"image {img.path} has data at 0x{a:04x}..0x{end:04x}, outside the {mcu.name}'s flash "
                f"(main 0x{mcu.main[0]:04x}..0x{mcu.main[1]:04x}, info 0x{mcu.info[0]:04x}..0x{mcu.info[1]:04x}): "
                "built for another MCU?")
    lo, hi = img.byte_at(0xFFFE), img.byte_at(0xFFFF)
    if lo is None or hi is None:
        raise DipahrsError(f"image {img.path} sets no reset vector (0xFFFE): the node would not boot")
    reset = lo | (hi << 8)
    if not mcu.main[0] <= reset <= min(mcu.main[1], 0xFFFF):
        raise DipahrsError(f"image {img.path}: reset vector 0x{reset:04x} is not in the {mcu.name}'s main flash")


def write_and_verify(blocks: List[Tuple[int, bytes]], write, read, say, digits: int) -> int:
    """Writes every (address, data) block with ``write(a, d)`` (progress through ``say``),
    then reads each back with ``read(a, n)`` and compares: the first differing byte raises
    DipahrsError with its address (``digits`` hex digits) and both values. Returns the bytes
    written."""
    total = sum(len(d) for _, d in blocks)
    done = 0
    t0 = time.monotonic()
    for a, d in blocks:
        write(a, d)
        done += len(d)
        say(f"written {done}/{total} bytes", progress=True)
    for a, d in blocks:
        back = read(a, len(d))
        if back != d:
            bad = next((i for i in range(len(d)) if i >= len(back) or back[i] != d[i]))
            got = f"0x{back[bad]:02x}" if bad < len(back) else "nothing"
            raise DipahrsError(f"verify failed at 0x{a + bad:0{digits}x}: wrote 0x{d[bad]:02x}, read {got}")
    say(f"verified {total} bytes in {time.monotonic() - t0:.1f} s")
    return total


def even_blocks(img: Image) -> List[Tuple[int, bytes]]:
    """Segments padded with 0xFF to even start and length (the BSL writes words)."""
    out = []
    for a, d in img.segments:
        if a & 1:
            a, d = a - 1, b"\xff" + d
        if len(d) & 1:
            d = d + b"\xff"
        out.append((a, d))
    return out


def reset_vector(img: Image) -> int:
    return img.byte_at(0xFFFE) | (img.byte_at(0xFFFF) << 8)


# --- F1xx ROM BSL through python-msp430-tools -------------------------------------------------------
def _f1xx_class():
    from msp430.bsl import bsl as B
    from msp430.bsl.target import SerialBSL

    class F1xxBSL(SerialBSL):
        """SerialBSL with a bytes-correct exchange (see the module doc)."""

        answered = False                   # any valid answer yet (vs. nobody there)

        def sync(self):
            super().sync()
            self.answered = True

        def bsl(self, cmd, message=b"", expect=None):
            self.sync()
            tx = struct.pack("<cBBB", B.DATA_FRAME, cmd, len(message), len(message)) + message
            tx += struct.pack("<H", self.checksum(tx) ^ 0xFFFF)
            self.serial.write(tx)
            ans = b""
            for _ in range(self.extra_timeout or 1):
                ans = self.serial.read(1)
                if ans:
                    break
            if not ans:
                raise B.BSLTimeout("timeout while waiting for the answer")
            if ans == B.DATA_NAK:
                raise B.BSLError("command refused (DATA_NAK)")
            if ans == B.CMD_FAILED:
                raise B.BSLError("command failed (CMD_FAILED)")
            if ans == B.DATA_ACK:
                if expect:
                    raise B.BSLError("expected data, got a plain ACK")
                return b""
            if ans == B.DATA_FRAME:
                head = self.serial.read(3)
                if len(head) != 3:
                    raise B.BSLTimeout("timeout in the answer's header")
                _dummy, l1, l2 = head
                if l1 != l2:
                    raise B.BSLError("broken answer (L1 != L2)")
                data = self.serial.read(l1)
                ck = self.serial.read(2)
                if len(data) != l1 or len(ck) != 2:
                    raise B.BSLTimeout("timeout in the answer's data")
                if self.checksum(ans + head + data) ^ 0xFFFF != struct.unpack("<H", ck)[0]:
                    raise B.BSLError("checksum error in the answer")
                if expect is not None and len(data) != expect:
                    raise B.BSLError(f"expected {expect} bytes, got {len(data)}")
                return data
            raise B.BSLError(f"unexpected answer 0x{ans[0]:02x}")

    return F1xxBSL, B


def flash_f1xx(port: str, mcu: McuSpec, img: Image, *, password: Optional[Path], start_pattern: bool,
               invert_reset: bool, invert_test: bool, run: bool, timeout: float, say) -> dict:
    F1xxBSL, B = _f1xx_class()
    import serial

    dev = F1xxBSL()
    dev.invertRST = invert_reset
    dev.invertTEST = invert_test
    dev.ignore_answer = False
    dev.serial = open_bsl_port(port, timeout, serial.STOPBITS_TWO, say)
    try:
        if start_pattern:
            try:
                dev.start_bsl()
            except (OSError, serial.SerialException) as e:
                raise DipahrsError(f"cannot drive RST/TEST through DTR/RTS on {port} ({e}); if the node "
                                   "is already in its bootstrap loader, pass --no-reset-pattern") from None
        try:
            # Every command starts with its own SYNC (a bare SYNC would leave the BSL waiting
            # for a frame), so the first command's SYNC tells whether a BSL is there at all.
            if password is not None:
                vec = _password_from(password)
                say("unlocking with the interrupt vectors of " + str(password))
                try:
                    dev.BSL_TXPWORD(vec)
                except B.BSLError:
                    raise DipahrsError(
                        f"the BSL on {port} rejected the password from {password} (the node holds "
                        "different interrupt vectors): rerun without --password to mass-erase the "
                        "device (all flash, information memory included)") from None
            else:
                say("mass erase (main and information memory)")
                dev.extra_timeout = 6
                dev.BSL_MERAS()
                dev.extra_timeout = None
                try:
                    dev.BSL_TXPWORD(b"\xff" * 32)
                except B.BSLError:
                    raise DipahrsError(f"the BSL on {port} refused the erased-device password after a "
                                       "mass erase: the erase failed?") from None
            ident = dev.BSL_RXBLK(0x0FF0, 16)
            device_id = int.from_bytes(ident[0:2], "big")
            bsl_version = int.from_bytes(ident[10:12], "big")
            if mcu.device_id is not None and device_id != mcu.device_id:
                raise DipahrsError(f"the device on {port} is not a {mcu.name} (device id 0x{device_id:04x}, "
                                   f"expected 0x{mcu.device_id:04x}); nothing written"
                                   + ("" if password else " (it has been mass-erased)"))
            say(f"device id 0x{device_id:04x}, BSL {bsl_version >> 8}.{bsl_version & 0xFF:02x}")
            blocks = even_blocks(img)
            if password is not None:                 # erase only what the image touches
                for seg in sorted({_segment_of(mcu, a + i) for a, d in blocks for i in range(0, len(d), 2)}):
                    dev.BSL_ERASE(seg)
            total = write_and_verify(blocks, dev.memory_write, dev.memory_read, say, 4)
            pc = reset_vector(img)
            if run:
                dev.BSL_LOADPC(pc)
                say(f"started at 0x{pc:04x}")
            return {"bytes": total, "blocks": len(blocks), "device_id": device_id,
                    "bsl_version": bsl_version, "started_at": pc if run else None}
        except B.BSLTimeout as e:
            if not dev.answered:
                raise DipahrsError(f"no answer from a bootstrap loader on {port} ({e}): is the node "
                                   "in BSL mode, on this port, and powered?") from None
            raise DipahrsError(f"the bootstrap loader on {port} stopped answering ({e})") from None
        except B.BSLError as e:
            raise DipahrsError(f"the bootstrap loader on {port} refused a command: {e}") from None
        except (OSError, serial.SerialException) as e:
            raise DipahrsError(f"serial port {port} failed during flashing: {e}") from None
    finally:
        if start_pattern:
            try:                                 # release RST, TEST back to GND (run mode)
                dev.set_RST(True)
                dev.set_TEST(True)
            except Exception:
                pass
        dev.close()


def _is_pty(port: str) -> bool:
    import os
    try:
        st = os.stat(port)
    except OSError:
        return False
    return 136 <= os.major(st.st_rdev) <= 143          # Unix98 pty slaves (/dev/pts/N)


def open_bsl_port(port: str, timeout: float, stopbits, say):
    """The BSL's UART: 9600 baud, 8 data bits, even parity. A pseudo-terminal (the tests' BSL
    peer) refuses parity settings on Linux; there, and only there, 8N1 is used instead."""
    import serial
    import termios
    from .console import describe_port_error

    for parity in (serial.PARITY_EVEN, serial.PARITY_NONE):
        try:
            return serial.serial_for_url(port, baudrate=9600, parity=parity, stopbits=stopbits,
                                         timeout=timeout, exclusive=True)
        except (termios.error, serial.SerialException, OSError, ValueError) as e:
            if parity == serial.PARITY_EVEN and _is_pty(port) and "Invalid argument" in str(e):
                say(f"{port} is a pseudo-terminal without parity: using 8N1")
                continue
            raise DipahrsError(describe_port_error(port, e)) from None
    raise AssertionError("unreachable")


def _segment_of(mcu: McuSpec, a: int) -> int:
    size = mcu.main_segment if mcu.main[0] <= a <= mcu.main[1] else mcu.info_segment
    return a - (a % size)


def _password_from(path: Path) -> bytes:
    """The BSL password: the 32 bytes of interrupt vectors 0xFFE0..0xFFFF of ``path``."""
    img = load_image(path)
    return bytes(img.byte_at(a) for a in range(0xFFE0, 0x10000))


# --- F5xx UART BSL (own implementation, SLAU319 "BSL UART protocol") ------------------------------------
F5_RX_DATA_BLOCK = 0x10
F5_RX_PASSWORD = 0x11
F5_ERASE_SEGMENT = 0x12
F5_MASS_ERASE = 0x15
F5_LOAD_PC = 0x17
F5_TX_DATA_BLOCK = 0x18
F5_TX_VERSION = 0x19
F5_UART_ERRORS = {0x51: "header incorrect", 0x52: "checksum incorrect", 0x53: "packet size zero",
                  0x54: "packet size exceeds buffer", 0x55: "unknown error", 0x56: "unknown baud rate"}
F5_MESSAGES = {0x00: "success", 0x01: "flash write check failed", 0x02: "flash fail bit set",
               0x03: "voltage change during program", 0x04: "BSL locked", 0x05: "BSL password error",
               0x06: "byte write forbidden", 0x07: "unknown command", 0x08: "packet length exceeds buffer"}


class F5xxError(Exception):
    pass


class F5xxTimeout(F5xxError):
    pass


class F5xxBSL:
    """The F5xx UART BSL: ``0x80 NL NH core... CKL CKH``, CRC-16/CCITT-FALSE over the core
    (the link protocol's CRC, little-endian here); the BSL answers one byte (0x00 = ACK, or a
    UART error) and then ``0x80 NL NH 0x3B status`` (message) or ``0x80 NL NH 0x3A data``."""

    def __init__(self, ser):
        self.ser = ser

    def _cmd(self, core: bytes, answer: bool = True) -> bytes:
        crc = binascii.crc_hqx(core, 0xFFFF)
        self.ser.write(bytes([0x80]) + struct.pack("<H", len(core)) + core + struct.pack("<H", crc))
        if not answer:
            return b""
        ack = self.ser.read(1)
        if not ack:
            raise F5xxTimeout("no answer")
        if ack != b"\x00":
            raise F5xxError(F5_UART_ERRORS.get(ack[0], f"UART error 0x{ack[0]:02x}"))
        head = self.ser.read(3)
        if len(head) != 3 or head[0] != 0x80:
            raise F5xxTimeout("incomplete answer")
        n = head[1] | (head[2] << 8)
        body = self.ser.read(n)
        ck = self.ser.read(2)
        if len(body) != n or len(ck) != 2:
            raise F5xxTimeout("incomplete answer")
        if binascii.crc_hqx(body, 0xFFFF) != struct.unpack("<H", ck)[0]:
            raise F5xxError("checksum error in the answer")
        if body[:1] == b"\x3b":
            if len(body) < 2 or body[1] != 0:
                code = body[1] if len(body) > 1 else 0xFF
                raise F5xxError(F5_MESSAGES.get(code, f"status 0x{code:02x}"))
            return b""
        if body[:1] == b"\x3a":
            return body[1:]
        raise F5xxError(f"unexpected answer 0x{body[0]:02x}")

    @staticmethod
    def _addr(a: int) -> bytes:
        return bytes([a & 0xFF, (a >> 8) & 0xFF, (a >> 16) & 0xFF])

    def password(self, pw: bytes) -> None:
        self._cmd(bytes([F5_RX_PASSWORD]) + pw)

    def mass_erase(self) -> None:
        self._cmd(bytes([F5_MASS_ERASE]))

    def erase_segment(self, a: int) -> None:
        self._cmd(bytes([F5_ERASE_SEGMENT]) + self._addr(a))

    def write(self, a: int, data: bytes, block: int = 240) -> None:
        for i in range(0, len(data), block):
            self._cmd(bytes([F5_RX_DATA_BLOCK]) + self._addr(a + i) + data[i:i + block])

    def read(self, a: int, n: int, block: int = 240) -> bytes:
        out = bytearray()
        for i in range(0, n, block):
            k = min(block, n - i)
            out += self._cmd(bytes([F5_TX_DATA_BLOCK]) + self._addr(a + i) + struct.pack("<H", k))
        return bytes(out)

    def version(self) -> bytes:
        return self._cmd(bytes([F5_TX_VERSION]))

    def load_pc(self, a: int) -> None:
        self._cmd(bytes([F5_LOAD_PC]) + self._addr(a), answer=False)
        self.ser.flush()                       # no answer comes: make sure it left


def flash_f5xx(port: str, mcu: McuSpec, img: Image, *, password: Optional[Path], start_pattern: bool,
               invert_reset: bool, invert_test: bool, run: bool, timeout: float, say) -> dict:
    import serial

    ser = open_bsl_port(port, timeout, serial.STOPBITS_ONE, say)
    dev = F5xxBSL(ser)
    try:
        if start_pattern:
            try:
                _f5xx_entry(ser, invert_reset, invert_test)
            except (OSError, serial.SerialException) as e:
                raise DipahrsError(f"cannot drive RST/TEST through DTR/RTS on {port} ({e}); if the node "
                                   "is already in its bootstrap loader, pass --no-reset-pattern") from None
        try:
            if password is not None:
                say("unlocking with the interrupt vectors of " + str(password))
                try:
                    dev.password(_password_from(password))
                except F5xxTimeout:
                    raise
                except F5xxError as e:
                    raise DipahrsError(
                        f"the BSL on {port} rejected the password from {password} ({e}); an F5xx BSL "
                        "mass-erases the flash after a wrong password: rerun without --password") from None
            else:
                say("mass erase (main memory)")
                dev.mass_erase()                   # not protected
                dev.password(b"\xff" * 32)        # the erased vectors
            blocks = even_blocks(img)
            # the F5xx mass erase leaves information memory alone; with --password nothing
            # was erased: erase every segment the image touches
            touched = {_segment_of(mcu, a + i) for a, d in blocks for i in range(0, len(d), 2)}
            for seg in sorted(touched):
                if password is not None or mcu.info[0] <= seg <= mcu.info[1]:
                    dev.erase_segment(seg)
            total = write_and_verify(blocks, dev.write, dev.read, say, 5)
            pc = reset_vector(img)
            if run:
                dev.load_pc(pc)
                say(f"started at 0x{pc:04x}")
            return {"bytes": total, "blocks": len(blocks), "started_at": pc if run else None}
        except F5xxTimeout:
            raise DipahrsError(f"no answer from a bootstrap loader on {port}: is the node in BSL mode, "
                               "on this port, and powered?") from None
        except F5xxError as e:
            raise DipahrsError(f"the bootstrap loader on {port} refused a command: {e}") from None
        except (OSError, serial.SerialException) as e:
            raise DipahrsError(f"serial port {port} failed during flashing: {e}") from None
    finally:
        ser.close()


def _f5xx_entry(ser, invert_reset: bool, invert_test: bool) -> None:
    """BSL entry on F5xx: TEST pulses twice while RST is low, RST goes high with TEST high."""
    def rst(level):
        ser.dtr = (not level) if invert_reset else level
        time.sleep(0.01)

    def test(level):
        ser.rts = (not level) if invert_test else level
        time.sleep(0.01)

    rst(False)
    test(False)
    test(True)
    test(False)
    test(True)
    rst(True)
    test(False)
    time.sleep(0.25)
    ser.reset_input_buffer()


# --- CLI ------------------------------------------------------------------------------------------------
def register(subparsers) -> None:
    p = subparsers.add_parser(
        "flash", help="write a firmware image to a node through its bootstrap loader",
        description="Write IMAGE (ELF, Intel-HEX or TI-TXT) to the node on PORT through the MSP430 "
                    "bootstrap loader (BSL), verify it, and start it. By default the device is "
                    "mass-erased first (all flash, information memory included); --password unlocks "
                    "with the interrupt vectors of the image now on the device and erases only the "
                    "segments IMAGE uses. The image must be for --mcu: an ELF names its MCU in a "
                    ".dipahrs_mcu section, and every image must lie in that MCU's flash.")
    p.add_argument("image", type=Path, metavar="IMAGE")
    p.add_argument("--port", required=True, help="serial port of the node's BSL UART (e.g. /dev/ttyUSB0)")
    p.add_argument("--mcu", default="msp430f1611", choices=sorted(MCUS), help="target MCU (default msp430f1611)")
    p.add_argument("--password", type=Path, metavar="FILE",
                   help="image whose interrupt vectors are on the device now (skips the mass erase)")
    p.add_argument("--allow-unmarked", action="store_true",
                   help="accept an ELF without a .dipahrs_mcu section (checked on its addresses only)")
    p.add_argument("--no-reset-pattern", action="store_true",
                   help="do not toggle RST/TEST on DTR/RTS (the node is already in its BSL)")
    p.add_argument("--invert-reset", action="store_true", help="RST is driven by inverted DTR")
    p.add_argument("--invert-test", action="store_true", help="TEST is driven by inverted RTS")
    p.add_argument("--no-run", action="store_true", help="do not start the new firmware")
    p.add_argument("--timeout", type=float, default=1.0, metavar="S",
                   help="seconds to wait for each BSL answer (default 1)")
    p.set_defaults(func=run_cli)


def flash(port: str, image: Path, mcu: str = "msp430f1611", *, password: Optional[Path] = None,
          allow_unmarked: bool = False, start_pattern: bool = True, invert_reset: bool = False,
          invert_test: bool = False, run: bool = True, timeout: float = 1.0, say=None) -> dict:
    """Check ``image`` against ``mcu`` and write it through the BSL on ``port``."""
    if mcu not in MCUS:
        raise SettingsError(f"--mcu {mcu}: unknown (known: {', '.join(sorted(MCUS))})")
    if timeout <= 0:
        raise SettingsError(f"--timeout {timeout}: must be positive")
    spec = MCUS[mcu]
    img = load_image(Path(image))
    check_image(img, spec, allow_unmarked=allow_unmarked)
    if password is not None:
        pw = load_image(Path(password))
        missing = [a for a in range(0xFFE0, 0x10000) if pw.byte_at(a) is None]
        if missing:
            raise DipahrsError(f"password file {password} lacks the interrupt vectors at "
                               f"0x{missing[0]:04x}..0xffff: it must hold all of 0xffe0..0xffff")
    say = say or (lambda text, progress=False: None)
    say(f"{img.path}: {img.fmt}, {img.size} bytes in {len(img.segments)} segment(s), for "
        f"{img.marker or spec.name + ' (by its addresses)'}; reset vector 0x{reset_vector(img):04x}")
    fn = flash_f1xx if spec.family == "f1xx" else flash_f5xx
    return fn(port, spec, img, password=password, start_pattern=start_pattern,
              invert_reset=invert_reset, invert_test=invert_test, run=run, timeout=timeout, say=say)


def run_cli(args) -> int:
    tty = sys.stderr.isatty()

    def say(text, progress=False):
        if progress and not tty:
            return
        end = "\r" if progress else "\n"
        print(("\x1b[2K" if tty else "") + text, end=end, file=sys.stderr, flush=True)

    result = flash(args.port, args.image, args.mcu, password=args.password,
                   allow_unmarked=args.allow_unmarked, start_pattern=not args.no_reset_pattern,
                   invert_reset=args.invert_reset, invert_test=args.invert_test, run=not args.no_run,
                   timeout=args.timeout, say=say)
    print(f"flashed {result['bytes']} bytes to {args.mcu} on {args.port}")
    return 0
