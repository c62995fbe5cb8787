# SPDX-License-Identifier: MIT
"""CAN frame authentication in the manner of AUTOSAR SecOC: the Python reference
the firmware's C implementation is cross-checked against.

Sources of the facts used: AUTOSAR, Specification of Secure Onboard Communication
Protocol (AUTOSAR_FO_PRS_SecOcProtocol, document 969: the freshness value, the
authenticator over Data ID, authentic payload and freshness value, the truncated
freshness value and MAC in the secured frame), and RFC 4493 (AES-CMAC). The
lengths and byte orders below are this project's choice.

Scheme
------
Key: AES-128 (KEY_BYTES = 16), one per protected message (tools/brakeutil/secoc_keys.py).

Freshness value (FV): a 32-bit unsigned counter per message and direction. After
synchronisation to a base F the sender's first frame carries F + 1, every further
frame the previous FV + 1. FV_MAX = 2^32 - 1 is the last usable value: the counter
never wraps, a frame after it is an error.

Authenticator input: the Data ID (the 11-bit CAN ID, 2 bytes big-endian), the
authentic payload (the message's 8 data bytes as sent, E2E CRC and alive counter
included), the full FV (4 bytes big-endian): 14 bytes.

MAC: AES-128-CMAC(key, authenticator input) (RFC 4493), truncated to its first
(most significant) MAC_TX_BITS = 48 bits.

Secured frame (16 data bytes, a CAN FD frame): payload (8 bytes), the FV's low
FV_TX_BITS = 16 bits (2 bytes big-endian), the truncated MAC (6 bytes).

Receiver: keeps L, the last accepted full FV (set by synchronisation). From the
received 16-bit t the candidate FV is (L & 0xFFFF0000) | t, plus 0x10000 when that is
not above L; a candidate above FV_MAX is rejected (freshness exhausted). The frame
is accepted iff the truncated MAC over the candidate equals the received one
(constant-time comparison); then L becomes the candidate. A rejected frame leaves L
as it was. So up to 65535 lost frames in a row are tolerated, and a replayed frame is
checked against an FV above L, not its own, so it fails (but for the 2^-48 chance of a
forgery). An unsynchronised receiver rejects every frame.
"""
from __future__ import annotations

import hmac

from cryptography.hazmat.primitives.ciphers import algorithms
from cryptography.hazmat.primitives.cmac import CMAC

KEY_BYTES = 16
CAN_ID_MAX = 0x7FF                      # 11-bit (standard) CAN identifier
DATA_ID_BYTES = 2
PAYLOAD_BYTES = 8
FV_BYTES = 4
FV_MAX = (1 << (8 * FV_BYTES)) - 1      # last usable freshness value; no wrap
FV_TX_BITS = 16
MAC_TX_BITS = 48
TRAILER_BYTES = (FV_TX_BITS + MAC_TX_BITS) // 8
SECURED_BYTES = PAYLOAD_BYTES + TRAILER_BYTES
AUTHENTICATOR_BYTES = DATA_ID_BYTES + PAYLOAD_BYTES + FV_BYTES
FV_TX_MASK = (1 << FV_TX_BITS) - 1


def _int_in(name: str, value, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{name}: expected an integer, got {type(value).__name__}")
    if not 0 <= value <= hi:
        raise ValueError(f"{name}: expected 0..{hi:#x}, got {value:#x}")
    return value


def _bytes_of(name: str, value, length: int) -> bytes:
    if not isinstance(value, (bytes, bytearray, memoryview)):
        raise ValueError(f"{name}: expected {length} bytes, got {type(value).__name__}")
    value = bytes(value)
    if len(value) != length:
        raise ValueError(f"{name}: expected {length} bytes, got {len(value)}")
    return value


def authenticator(can_id: int, payload: bytes, fv: int) -> bytes:
    """The 14-byte authenticator input: Data ID (CAN ID, 2 bytes BE), payload (8 bytes), FV (4 bytes BE)."""
    can_id = _int_in("can_id", can_id, CAN_ID_MAX)
    payload = _bytes_of("payload", payload, PAYLOAD_BYTES)
    fv = _int_in("fv", fv, FV_MAX)
    return can_id.to_bytes(DATA_ID_BYTES, "big") + payload + fv.to_bytes(FV_BYTES, "big")


def mac48(key: bytes, can_id: int, payload: bytes, fv: int) -> bytes:
    """The first 48 bits (6 bytes) of AES-128-CMAC(key, authenticator(can_id, payload, fv))."""
    key = _bytes_of("key", key, KEY_BYTES)
    c = CMAC(algorithms.AES(key))
    c.update(authenticator(can_id, payload, fv))
    return c.finalize()[:MAC_TX_BITS // 8]


def protect(key: bytes, can_id: int, payload: bytes, fv: int) -> bytes:
    """The 16 data bytes of the secured frame: payload, FV low 16 bits (BE), 48-bit MAC."""
    mac = mac48(key, can_id, payload, fv)
    return bytes(payload) + (fv & FV_TX_MASK).to_bytes(FV_TX_BITS // 8, "big") + mac


def reconstruct(last_fv: int, fv_tx: int) -> int | None:
    """The full FV a receiver that last accepted last_fv tries for the received
    16-bit fv_tx: the smallest value above last_fv whose low 16 bits are fv_tx;
    None when that is above FV_MAX (freshness exhausted)."""
    last_fv = _int_in("last_fv", last_fv, FV_MAX)
    fv_tx = _int_in("fv_tx", fv_tx, FV_TX_MASK)
    candidate = (last_fv & ~FV_TX_MASK & FV_MAX) | fv_tx
    if candidate <= last_fv:
        candidate += 1 << FV_TX_BITS
    return candidate if candidate <= FV_MAX else None


class Sender:
    """The sending side of one message: its key and the FV of the last frame sent."""

    def __init__(self, key: bytes):
        self._key = _bytes_of("key", key, KEY_BYTES)
        self.last_fv: int | None = None      # None until sync()

    def sync(self, fv: int) -> None:
        """Synchronise to the FV base fv: the next frame carries fv + 1."""
        self.last_fv = _int_in("fv", fv, FV_MAX)

    def protect(self, can_id: int, payload: bytes) -> bytes:
        """The 16-byte secured frame of payload with the next FV. ValueError when
        not synchronised or when the FV would pass FV_MAX (nothing changes then)."""
        if self.last_fv is None:
            raise ValueError("sender: not synchronised (call sync first)")
        if self.last_fv >= FV_MAX:
            raise ValueError(f"sender: freshness exhausted (last FV {self.last_fv:#x} is FV_MAX)")
        data = protect(self._key, can_id, payload, self.last_fv + 1)
        self.last_fv += 1
        return data


class Receiver:
    """The receiving side of one message: its key, L (the last accepted full FV,
    None until sync()) and counts of accepted and rejected frames; reject_run is
    the number of frames rejected since the last accepted one."""

    def __init__(self, key: bytes):
        self._key = _bytes_of("key", key, KEY_BYTES)
        self.last_fv: int | None = None
        self.accepted = 0
        self.rejected = 0
        self.reject_run = 0

    def sync(self, fv: int) -> None:
        """Synchronise: L = fv (the first frame accepted carries an FV above it). The counters stay."""
        self.last_fv = _int_in("fv", fv, FV_MAX)

    def verify(self, can_id: int, data16: bytes) -> bool:
        """True, and L set to the frame's full FV, iff the 16-byte secured frame
        data16 of can_id is authentic and fresh; False otherwise, L unchanged.
        ValueError (nothing counted) for a CAN ID out of range or data16 not 16 bytes."""
        can_id = _int_in("can_id", can_id, CAN_ID_MAX)
        data16 = _bytes_of("data16", data16, SECURED_BYTES)
        payload = data16[:PAYLOAD_BYTES]
        fv_tx = int.from_bytes(data16[PAYLOAD_BYTES:PAYLOAD_BYTES + FV_TX_BITS // 8], "big")
        mac = data16[PAYLOAD_BYTES + FV_TX_BITS // 8:]
        candidate = None if self.last_fv is None else reconstruct(self.last_fv, fv_tx)
        if candidate is not None and hmac.compare_digest(mac, mac48(self._key, can_id, payload, candidate)):
            self.last_fv = candidate
            self.accepted += 1
            self.reject_run = 0
            return True
        self.rejected += 1
        self.reject_run += 1
        return False


# Freshness synchronisation (docs/SECURITY.md): a receiver that knows no last value, or has lost
# track, asks with a request carrying a fresh random nonce; each sender of the other side answers
# for every message it sends with the last freshness value it used, MACed over the nonce with the
# key of that message. Answers travel on their own IDs, in one 16-byte CAN FD frame each:
#     data_id (2 B BE) | FV (4 B BE) | MAC: first 64 bits of AES-128-CMAC(key of data_id,
#     resp_id (2 B BE) | data_id (2 B BE) | FV (4 B BE) | nonce (8 B)) | 2 zero bytes
SYNC_REQ_VCU = 0x7E0                    # the VCU asks, the nodes answer on SYNC_RESP_NODES
SYNC_RESP_NODES = 0x7E1
SYNC_REQ_NODES = 0x7E8                  # the nodes ask, the VCU answers on SYNC_RESP_VCU
SYNC_RESP_VCU = 0x7E9
SYNC_RESP_OF_REQ = {SYNC_REQ_VCU: SYNC_RESP_NODES, SYNC_REQ_NODES: SYNC_RESP_VCU}
SYNC_REQ_OF_RESP = {resp: req for req, resp in SYNC_RESP_OF_REQ.items()}
NONCE_BYTES = 8
SYNC_MAC_BYTES = 8
SYNC_ANSWER_BYTES = DATA_ID_BYTES + FV_BYTES + SYNC_MAC_BYTES + 2
SYNC_AUTH_BYTES = DATA_ID_BYTES + DATA_ID_BYTES + FV_BYTES + NONCE_BYTES   # one CMAC block
SYNC_REJECT_NO_REQUEST = "no-request"   # no request of this receiver outstanding
SYNC_REJECT_MAC = "mac"                 # wrong MAC: another key, a forgery, an answer to another nonce
SYNC_REJECT_STALE = "stale"             # a synchronised receiver offered an FV below its last value


def _resp_id(resp_id: int) -> int:
    if resp_id not in SYNC_REQ_OF_RESP:
        raise ValueError(f"resp_id: expected {SYNC_RESP_NODES:#05x} or {SYNC_RESP_VCU:#05x}, got {resp_id!r}")
    return resp_id


def sync_request(nonce: bytes | None = None) -> bytes:
    """The 8 data bytes of a synchronisation request: nonce, or NONCE_BYTES fresh random bytes."""
    if nonce is None:
        import secrets
        return secrets.token_bytes(NONCE_BYTES)
    return _bytes_of("nonce", nonce, NONCE_BYTES)


def sync_answer_mac(key: bytes, resp_id: int, data_id: int, fv: int, nonce: bytes) -> bytes:
    """The first 64 bits of AES-128-CMAC(key, resp_id | data_id | fv | nonce), all big-endian."""
    key = _bytes_of("key", key, KEY_BYTES)
    msg = (_resp_id(resp_id).to_bytes(DATA_ID_BYTES, "big") + _int_in("data_id", data_id, CAN_ID_MAX)
           .to_bytes(DATA_ID_BYTES, "big") + _int_in("fv", fv, FV_MAX).to_bytes(FV_BYTES, "big")
           + _bytes_of("nonce", nonce, NONCE_BYTES))
    c = CMAC(algorithms.AES(key))
    c.update(msg)
    return c.finalize()[:SYNC_MAC_BYTES]


def sync_answer(resp_id: int, data_id: int, fv: int, nonce: bytes, key: bytes) -> bytes:
    """The 16 data bytes of the answer on resp_id for message data_id, whose sender last used fv
    (its next data frame carries fv + 1), to the request that carried nonce; key: data_id's."""
    mac = sync_answer_mac(key, resp_id, data_id, fv, nonce)
    return data_id.to_bytes(DATA_ID_BYTES, "big") + fv.to_bytes(FV_BYTES, "big") + mac + bytes(2)


def sync_answer_fields(answer: bytes) -> tuple[int, int, bytes]:
    """(data_id, fv, mac) of a 16-byte answer."""
    answer = _bytes_of("answer", answer, SYNC_ANSWER_BYTES)
    fv_at = DATA_ID_BYTES
    mac_at = fv_at + FV_BYTES
    return (int.from_bytes(answer[:fv_at], "big"), int.from_bytes(answer[fv_at:mac_at], "big"),
            answer[mac_at:mac_at + SYNC_MAC_BYTES])


def sync_accept(key: bytes, resp_id: int, answer: bytes, nonce: bytes | None, last_fv: int,
                synced: bool) -> tuple[int | None, str | None]:
    """A receiver's decision on an answer received on resp_id: (the new L, None) when accepted,
    (None, reason) when not. nonce: the nonce of the receiver's latest request (None: none is
    outstanding); last_fv, synced: its L and whether it was synchronised; key: the key of the
    message the answer is for. Accepted iff a request is outstanding, the MAC over that nonce
    matches (constant-time comparison) and, if synchronised, the answer's FV >= last_fv; then L
    becomes the FV. The caller leaves its state as it was on a rejection."""
    _resp_id(resp_id)
    last_fv = _int_in("last_fv", last_fv, FV_MAX)
    data_id, fv, mac = sync_answer_fields(answer)
    if nonce is None:
        return None, SYNC_REJECT_NO_REQUEST
    if data_id > CAN_ID_MAX or not hmac.compare_digest(mac, sync_answer_mac(key, resp_id, data_id, fv, nonce)):
        return None, SYNC_REJECT_MAC
    if synced and fv < last_fv:
        return None, SYNC_REJECT_STALE
    return fv, None
