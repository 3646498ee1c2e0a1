"""Bootstrap-loader peers: an MSP430F1xx ROM BSL (:class:`BslPeer`, MSP430F1611) and an F5xx
UART BSL (:class:`Bsl5Peer`, MSP430F5437A) emulated on a file descriptor (one end of a pty),
for testing ``dipahrs flash`` without hardware.

It implements the F1xx BSL serial protocol as TI documents it (SLAU319, "MSP430 Programming
With the Bootloader", F1xx/F2xx/F4xx chapter; SLAA089):

* synchronisation: the host sends SYNC 0x80, the BSL answers DATA_ACK 0x90;
* a command frame ``HDR(0x80) CMD L1 L2 AL AH LL LH D1..Dn CKL CKH`` with L1 = L2 = the number
  of bytes after L2 (without the checksum), and a checksum that is the inverted XOR of the
  frame's 16-bit little-endian words (CKL over the even bytes, CKH over the odd ones);
* answers: DATA_ACK 0x90, DATA_NAK 0xA0 (bad frame, bad checksum, locked or failed command),
  or a data frame ``0x80 0x00 L1 L2 D1..Dn CKL CKH`` (TX data block);
* commands: RX password 0x10 (unlocks the protected commands if the 32 bytes equal the
  interrupt vectors at 0xFFE0..0xFFFF), RX data block 0x12 (write; protected), TX data block
  0x14 (read; protected), erase segment 0x16 (protected), mass erase 0x18 (main and
  information memory; not protected; the vectors, hence the password, become 32 x 0xFF),
  load PC 0x1A (protected; ACK, then the BSL is left), erase check 0x1C, change baud rate
  0x20 (protected; ACK), TX BSL version 0x1E (NAK: not in ROM BSL 1.61; hosts fall back to
  reading 0x0FF0).

Memory behaves like NOR flash: programming can only clear bits (``new = old & data``), so a
flasher that forgets to erase fails its verify, as it would on a device. Addresses outside
the MCU's flash, RAM and peripherals read 0x00 and refuse writes (NAK).
"""
from __future__ import annotations

import os
import select
import struct
import threading
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

SYNC = 0x80
HDR = 0x80
DATA_ACK = 0x90
DATA_NAK = 0xA0

RX_PASSWORD = 0x10
RX_DATA_BLOCK = 0x12
TX_DATA_BLOCK = 0x14
ERASE_SEGMENT = 0x16
MASS_ERASE = 0x18
LOAD_PC = 0x1A
ERASE_CHECK = 0x1C
TX_BSL_VERSION = 0x1E
CHANGE_BAUD = 0x20

MAX_DATA = 250


def checksum(frame: bytes) -> bytes:
    """CKL CKH of an F1xx BSL frame (inverted XOR of its little-endian 16-bit words)."""
    ckl = 0
    ckh = 0
    for i in range(0, len(frame) - 1, 2):
        ckl ^= frame[i]
        ckh ^= frame[i + 1]
    return bytes([ckl ^ 0xFF, ckh ^ 0xFF])


@dataclass
class F1611Memory:
    """The MSP430F1611 address space as the BSL sees it."""
    info: Tuple[int, int] = (0x1000, 0x10FF)       # 2 x 128-byte information segments
    main: Tuple[int, int] = (0x4000, 0xFFFF)       # 48 KB, 512-byte segments
    ram: Tuple[int, int] = (0x1100, 0x38FF)        # 10 KB
    boot_rom: Tuple[int, int] = (0x0C00, 0x0FFF)   # BSL ROM with the device id at 0x0FF0
    device_id: int = 0xF16C                        # bytes 0xF1 0x6C at 0x0FF0 (F161x)
    bsl_version: int = 0x0161
    mem: bytearray = field(default_factory=lambda: bytearray(0x10000))

    def __post_init__(self):
        for lo, hi in (self.info, self.main):
            self.mem[lo:hi + 1] = b"\xff" * (hi - lo + 1)
        self.mem[0x0FF0:0x0FF2] = self.device_id.to_bytes(2, "big")
        self.mem[0x0FFA:0x0FFC] = self.bsl_version.to_bytes(2, "big")

    def is_flash(self, a: int) -> bool:
        return self.info[0] <= a <= self.info[1] or self.main[0] <= a <= self.main[1]

    def writable(self, a: int) -> bool:
        return self.is_flash(a) or self.ram[0] <= a <= self.ram[1] or 0x0000 <= a <= 0x01FF

    def segment(self, a: int) -> Tuple[int, int]:
        if self.main[0] <= a <= self.main[1]:
            lo = a & ~0x1FF
            return lo, lo + 0x200
        lo = a & ~0x7F
        return lo, lo + 0x80

    def flash_contents(self) -> bytes:
        """Main and information memory, for comparison with an image."""
        return bytes(self.mem)


class BslPeer:
    """Serve the BSL protocol on ``fd`` in a thread until :meth:`stop`.

    ``answer=False`` makes a dead peer (reads, never answers: the no-answer test).
    ``vectors`` presets the interrupt vectors of an "old" firmware (hence the password).
    """

    def __init__(self, fd: int, vectors: Optional[bytes] = None, answer: bool = True,
                 memory: Optional[F1611Memory] = None):
        self.fd = fd
        self.answer = answer
        self.memory = memory or F1611Memory()
        if vectors is not None:
            assert len(vectors) == 32
            self.memory.mem[0xFFE0:0x10000] = vectors
        self.unlocked = False
        self.log: List[Tuple[str, int, int]] = []   # (command, address, length)
        self.started_at: Optional[int] = None       # LOAD PC address
        self.errors: List[str] = []
        self._buf = bytearray()
        self._want_sync = True
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bsl-peer", daemon=True)

    # -- lifecycle --
    def start(self) -> "BslPeer":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    # -- I/O --
    def _run(self) -> None:
        while not self._stop.is_set():
            r, _, _ = select.select([self.fd], [], [], 0.05)
            if not r:
                continue
            try:
                data = os.read(self.fd, 4096)
            except OSError:
                return                               # the other end closed
            if not data:
                return
            if not self.answer:
                continue
            self._buf += data
            self._process()

    def _send(self, data: bytes) -> None:
        os.write(self.fd, data)

    def _process(self) -> None:
        # Every command frame is preceded by its own SYNC (0x80 -> DATA_ACK); then the next
        # 0x80 is the frame's HDR. Bytes other than SYNC while waiting for one are ignored.
        buf = self._buf
        while buf:
            if self._want_sync:
                b = buf.pop(0)
                if b == SYNC:
                    self._want_sync = False
                    self._send(bytes([DATA_ACK]))
                else:
                    self.errors.append(f"ignored byte 0x{b:02x} while waiting for SYNC")
                continue
            if len(buf) >= 2 and buf[0] == SYNC and buf[1] == SYNC:
                del buf[0]                           # a SYNC repeated (host retry): ACK again
                self._send(bytes([DATA_ACK]))
                continue
            if buf[0] != HDR:
                self.errors.append(f"frame starts with 0x{buf[0]:02x}, not HDR")
                buf.clear()
                self._want_sync = True
                self._send(bytes([DATA_NAK]))
                return
            if len(buf) < 4:
                return                               # wait for the header
            cmd, l1, l2 = buf[1], buf[2], buf[3]
            if l1 != l2 or l1 < 4 or l1 > MAX_DATA + 4:
                self.errors.append(f"bad length bytes {l1} {l2}")
                buf.clear()
                self._want_sync = True
                self._send(bytes([DATA_NAK]))
                return
            total = 4 + l1 + 2
            if len(buf) < total:
                return
            frame = bytes(buf[:total])
            del buf[:total]
            self._want_sync = True
            if checksum(frame[:-2]) != frame[-2:]:
                self.errors.append("checksum error")
                self._send(bytes([DATA_NAK]))
                continue
            self._command(cmd, frame[4:-2])

    # -- commands --
    def _command(self, cmd: int, body: bytes) -> None:
        a, ln = struct.unpack_from("<HH", body)
        data = body[4:]
        m = self.memory
        name = {RX_PASSWORD: "password", RX_DATA_BLOCK: "write", TX_DATA_BLOCK: "read",
                ERASE_SEGMENT: "erase", MASS_ERASE: "mass_erase", LOAD_PC: "load_pc",
                ERASE_CHECK: "erase_check", TX_BSL_VERSION: "version",
                CHANGE_BAUD: "baud"}.get(cmd, f"0x{cmd:02x}")
        self.log.append((name, a, ln))
        ack, nak = bytes([DATA_ACK]), bytes([DATA_NAK])
        if cmd == RX_PASSWORD:
            ok = len(data) == 32 and data == bytes(m.mem[0xFFE0:0x10000])
            self.unlocked = self.unlocked or ok
            self._send(ack if ok else nak)
        elif cmd == MASS_ERASE:
            for lo, hi in (m.info, m.main):
                m.mem[lo:hi + 1] = b"\xff" * (hi - lo + 1)
            self._send(ack)
        elif cmd in (TX_BSL_VERSION,) or not self.unlocked:
            self._send(nak)                          # locked, or not in this BSL
        elif cmd == RX_DATA_BLOCK:
            if ln != len(data) or a & 1 or ln & 1 or not all(m.writable(x) for x in range(a, a + ln)):
                self._send(nak)
                return
            for i, b in enumerate(data):
                x = a + i
                m.mem[x] = (m.mem[x] & b) if m.is_flash(x) else b
            self._send(ack)
        elif cmd == TX_DATA_BLOCK:
            if ln == 0 or ln > MAX_DATA or a + ln > 0x10000:
                self._send(nak)
                return
            payload = bytes(m.mem[a:a + ln])
            frame = bytes([HDR, 0x00, ln, ln]) + payload
            self._send(frame + checksum(frame))
        elif cmd == ERASE_SEGMENT:
            if not m.is_flash(a):
                self._send(nak)
                return
            lo, hi = m.segment(a)
            m.mem[lo:hi] = b"\xff" * (hi - lo)
            self._send(ack)
        elif cmd == ERASE_CHECK:
            ok = all(b == 0xFF for b in m.mem[a:a + ln])
            self._send(ack if ok else nak)
        elif cmd == LOAD_PC:
            self.started_at = a
            self._send(ack)
            self.unlocked = False                    # the BSL has been left
        elif cmd == CHANGE_BAUD:
            self._send(ack)
        else:
            self._send(nak)


# --- F5xx UART BSL ------------------------------------------------------------------------------
# the command codes are the flasher's (one source); the peer's buffer size is its own
from .flash import (F5_ERASE_SEGMENT, F5_LOAD_PC, F5_MASS_ERASE, F5_RX_DATA_BLOCK,  # noqa: E402
                    F5_RX_PASSWORD, F5_TX_DATA_BLOCK, F5_TX_VERSION)
F5_MAX_CORE = 260


@dataclass
class F5437AMemory:
    """The MSP430F5437A address space (20-bit) as its flash BSL sees it."""
    info: Tuple[int, int] = (0x1800, 0x19FF)
    main: Tuple[int, int] = (0x5C00, 0x45BFF)
    ram: Tuple[int, int] = (0x1C00, 0x5BFF)
    mem: bytearray = field(default_factory=lambda: bytearray(0x45C00))

    def __post_init__(self):
        for lo, hi in (self.info, self.main):
            self.mem[lo:hi + 1] = b"\xff" * (hi - lo + 1)

    def is_flash(self, a: int) -> bool:
        return self.info[0] <= a <= self.info[1] or self.main[0] <= a <= self.main[1]

    def writable(self, a: int) -> bool:
        return self.is_flash(a) or self.ram[0] <= a <= self.ram[1]


class Bsl5Peer(BslPeer):
    """The F5xx UART BSL (SLAU319, "UART protocol" and "BSL core commands"):

    * host -> BSL ``0x80 NL NH core[N] CKL CKH``, CRC-16/CCITT (init 0xFFFF) over the core,
      little-endian; the BSL answers one byte: 0x00 ACK, or 0x51 header incorrect, 0x52
      checksum incorrect, 0x53 packet size zero, 0x54 packet size exceeds buffer;
    * then the core response ``0x80 NL NH 0x3B status CKL CKH`` (message; 0x00 success,
      0x04 BSL locked, 0x05 password error, 0x07 unknown command) or ``0x80 NL NH 0x3A data``;
    * a wrong password mass-erases the main flash (as the F5xx BSL does), LOAD PC has no answer.
    """

    def __init__(self, fd: int, vectors: Optional[bytes] = None, answer: bool = True,
                 memory: Optional[F5437AMemory] = None):
        super().__init__(fd, vectors=None, answer=answer, memory=F1611Memory())
        self.memory = memory or F5437AMemory()
        if vectors is not None:
            self.memory.mem[0xFFE0:0x10000] = vectors

    def _reply(self, core: bytes) -> None:
        import binascii
        crc = binascii.crc_hqx(core, 0xFFFF)
        self._send(b"\x00" + bytes([0x80]) + struct.pack("<H", len(core)) + core + struct.pack("<H", crc))

    def _process(self) -> None:
        import binascii
        buf = self._buf
        while buf:
            if buf[0] != 0x80:
                self.errors.append(f"bad header 0x{buf[0]:02x}")
                del buf[0]
                self._send(b"\x51")
                continue
            if len(buf) < 3:
                return
            n = buf[1] | (buf[2] << 8)
            if n == 0:
                del buf[:3]
                self._send(b"\x53")
                continue
            if n > F5_MAX_CORE:
                buf.clear()
                self._send(b"\x54")
                return
            if len(buf) < 3 + n + 2:
                return
            core = bytes(buf[3:3 + n])
            ck = buf[3 + n] | (buf[4 + n] << 8)
            del buf[:5 + n]
            if binascii.crc_hqx(core, 0xFFFF) != ck:
                self.errors.append("checksum error")
                self._send(b"\x52")
                continue
            self._command5(core[0], core[1:])

    def _command5(self, cmd: int, body: bytes) -> None:
        m = self.memory
        ok, locked = b"\x3b\x00", b"\x3b\x04"
        name = {F5_RX_PASSWORD: "password", F5_RX_DATA_BLOCK: "write", F5_TX_DATA_BLOCK: "read",
                F5_MASS_ERASE: "mass_erase", F5_LOAD_PC: "load_pc", F5_TX_VERSION: "version",
                F5_ERASE_SEGMENT: "erase"}.get(cmd, f"0x{cmd:02x}")
        addr = (body[0] | (body[1] << 8) | (body[2] << 16)) if len(body) >= 3 else 0
        self.log.append((name, addr, len(body)))
        if cmd == F5_RX_PASSWORD:
            if len(body) == 32 and body == bytes(m.mem[0xFFE0:0x10000]):
                self.unlocked = True
                self._reply(ok)
            else:
                lo, hi = m.main
                m.mem[lo:hi + 1] = b"\xff" * (hi - lo + 1)
                self.log.append(("mass_erase", 0, 0))
                self._reply(b"\x3b\x05")
        elif cmd == F5_MASS_ERASE:
            lo, hi = m.main
            m.mem[lo:hi + 1] = b"\xff" * (hi - lo + 1)
            self._reply(ok)
        elif not self.unlocked:
            self._reply(locked)
        elif cmd == F5_RX_DATA_BLOCK:
            data = body[3:]
            if not all(m.writable(x) for x in range(addr, addr + len(data))):
                self._reply(b"\x3b\x01")
                return
            for i, b in enumerate(data):
                x = addr + i
                m.mem[x] = (m.mem[x] & b) if m.is_flash(x) else b
            self._reply(ok)
        elif cmd == F5_TX_DATA_BLOCK:
            n = body[3] | (body[4] << 8)
            self._reply(b"\x3a" + bytes(m.mem[addr:addr + n]))
        elif cmd == F5_ERASE_SEGMENT:
            if not m.is_flash(addr):
                self._reply(b"\x3b\x01")
                return
            size = 512 if m.main[0] <= addr <= m.main[1] else 128
            lo = addr - (addr % size)
            m.mem[lo:lo + size] = b"\xff" * size
            self._reply(ok)
        elif cmd == F5_TX_VERSION:
            self._reply(b"\x3a\x00\x04\x34\x00")
        elif cmd == F5_LOAD_PC:
            self.started_at = addr
            self.unlocked = False
        else:
            self._reply(b"\x3b\x07")
