"""End-to-end protection of dbc/brake.dbc's protected frames, as firmware/e2e.c does it.

Byte 0 is a CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xor-out 0xFF, not reflected) over the
identifier's low 16 bits as two bytes little endian (the data ID), then payload bytes 1..dlc-1;
bits 8..11 are a 4-bit alive counter. RxCheck gives the firmware receiver's verdicts in the
firmware's order: wrong DLC, bad CRC, repeated counter, counter jump above MAX_DELTA.
"""

from __future__ import annotations

CRC8_POLY = 0x1D
CRC8_INIT = 0xFF
CRC8_XOR_OUT = 0xFF
CRC8_CHECK = 0x4B             # CRC of b"123456789"
BYTE_CRC = 0
BYTE_COUNTER = 1
COUNTER_MASK = 0x0F
COUNTER_MOD = 16
MIN_DLC = 2
TIMEOUT_PERIODS = 4           # E2E_TIMEOUT_PERIODS
MAX_DELTA = TIMEOUT_PERIODS   # E2E_MAX_DELTA: up to 3 lost frames are accepted

OK = "ok"
ERR_DLC = "dlc"
ERR_CRC = "crc"
ERR_REPEATED = "repeated"
ERR_SEQUENCE = "sequence"
VERDICTS = (OK, ERR_DLC, ERR_CRC, ERR_REPEATED, ERR_SEQUENCE)


def _table() -> tuple[int, ...]:
    out = []
    for byte in range(256):
        c = byte
        for _ in range(8):
            c = ((c << 1) ^ CRC8_POLY) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        out.append(c)
    return tuple(out)


_TABLE = _table()


def crc8_update(crc: int, data: bytes) -> int:
    """CRC-8 J1850 continued from crc over data, without the final xor."""
    for b in data:
        crc = _TABLE[crc ^ b]
    return crc


def crc8_j1850(data: bytes) -> int:
    """Complete CRC-8 SAE J1850 of data (init and xor-out applied)."""
    return crc8_update(CRC8_INIT, data) ^ CRC8_XOR_OUT


def frame_crc(frame_id: int, data: bytes) -> int:
    """CRC of a protected frame: data ID (id & 0xFFFF, little endian), then data[1:]."""
    crc = crc8_update(CRC8_INIT, bytes((frame_id & 0xFF, (frame_id >> 8) & 0xFF)))
    return crc8_update(crc, bytes(data[1:])) ^ CRC8_XOR_OUT


def protect(frame_id: int, counter: int, data: bytes) -> bytes:
    """data with the counter (low 4 bits) in byte 1's low nibble and the CRC in byte 0."""
    if len(data) < MIN_DLC:
        raise ValueError(f"a protected frame needs at least {MIN_DLC} bytes (got {len(data)})")
    out = bytearray(data)
    out[BYTE_COUNTER] = (out[BYTE_COUNTER] & ~COUNTER_MASK & 0xFF) | (counter & COUNTER_MASK)
    out[BYTE_CRC] = frame_crc(frame_id, bytes(out))
    return bytes(out)


def counter_of(data: bytes) -> int:
    return data[BYTE_COUNTER] & COUNTER_MASK


class RxCheck:
    """Receive check of one protected message, without timeouts (they need the receiver's clock).

    The first frame, and the first after reset(), is taken with any counter; a repeated counter
    is ERR_REPEATED; a jump above MAX_DELTA (also a counter that went back) is ERR_SEQUENCE and
    re-syncs to the received counter, like the firmware.
    """

    def __init__(self, dlc: int):
        self.dlc = dlc
        self.last_counter: int | None = None

    def reset(self) -> None:
        self.last_counter = None

    def check(self, frame_id: int, data: bytes) -> str:
        if len(data) != self.dlc or len(data) < MIN_DLC:
            return ERR_DLC
        if data[BYTE_CRC] != frame_crc(frame_id, data):
            return ERR_CRC
        ctr = counter_of(data)
        if self.last_counter is not None:
            delta = (ctr - self.last_counter) % COUNTER_MOD
            if delta == 0:
                return ERR_REPEATED
            if delta > MAX_DELTA:
                self.last_counter = ctr
                return ERR_SEQUENCE
        self.last_counter = ctr
        return OK
