# SPDX-License-Identifier: MIT
"""brakeutil.secoc, the Python reference of the SecOC-style frame authenticator:
the CMAC it uses against RFC 4493's examples, the frame layout against an
independent construction and fixed vectors (which the C side must reproduce),
sender/receiver round trips, rejection of forged, wrong-key and replayed frames
with L unchanged, lost frames, the 16-bit FV boundary and FV exhaustion; the
freshness synchronisation's request, answer and acceptance against answers built
here with cryptography's CMAC."""
from __future__ import annotations

import random
import struct

import pytest
from cryptography.hazmat.primitives.ciphers import algorithms
from cryptography.hazmat.primitives.cmac import CMAC

from brakeutil import secoc

RFC4493_KEY = bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c")
RFC4493_MSG = bytes.fromhex("6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e51"
                            "30c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710")
RFC4493_MACS = {0: "bb1d6929e95937287fa37d129b756746", 16: "070a16b46b4d4144f79bdd9dd04a287c",
                40: "dfa66747de9ae63030ca32611497c827", 64: "51f0bebf7e3b9d92fc49741779363cfe"}

KEY = random.Random(969).randbytes(16)      # test key, made here
OTHER_KEY = random.Random(4493).randbytes(16)
CAN_ID = 0x080                              # DRIVER_DEMAND
PAYLOAD = bytes.fromhex("1122334455667788")
# (key, CAN ID, payload, FV) -> the secured frame's 16 bytes, fixed for the C cross-check.
VECTORS = [
    (RFC4493_KEY, 0x080, bytes(range(8)), 1, "00010203040506070001813fbcd194d5"),
    (RFC4493_KEY, 0x213, bytes.fromhex("a55a0102030405f0"), 0x12345678, "a55a0102030405f056788be2e86bd9a8"),
]


def cmac(key: bytes, msg: bytes) -> bytes:
    c = CMAC(algorithms.AES(key))
    c.update(msg)
    return c.finalize()


def synced(fv: int = 0) -> tuple[secoc.Sender, secoc.Receiver]:
    """A sender and a receiver of KEY, both synchronised to fv."""
    tx, rx = secoc.Sender(KEY), secoc.Receiver(KEY)
    tx.sync(fv)
    rx.sync(fv)
    return tx, rx


def flip(data: bytes, bit: int) -> bytes:
    out = bytearray(data)
    out[bit // 8] ^= 0x80 >> (bit % 8)
    return bytes(out)


@pytest.mark.parametrize("length", sorted(RFC4493_MACS))
def test_cmac_rfc4493_examples_match(length):
    assert cmac(RFC4493_KEY, RFC4493_MSG[:length]).hex() == RFC4493_MACS[length]


def test_constants_frame_layout_16_bytes():
    assert (secoc.FV_TX_BITS, secoc.MAC_TX_BITS, secoc.FV_BYTES) == (16, 48, 4)
    assert (secoc.PAYLOAD_BYTES, secoc.TRAILER_BYTES, secoc.SECURED_BYTES) == (8, 8, 16)


def test_authenticator_fields_id_payload_fv_big_endian():
    assert secoc.authenticator(0x7FF, PAYLOAD, 0x01020304) == bytes.fromhex("07ff") + PAYLOAD + bytes.fromhex("01020304")


def test_mac48_first_48_bits_of_cmac_over_authenticator():
    msg = CAN_ID.to_bytes(2, "big") + PAYLOAD + (0xCAFE0001).to_bytes(4, "big")
    assert secoc.mac48(KEY, CAN_ID, PAYLOAD, 0xCAFE0001) == cmac(KEY, msg)[:6]


@pytest.mark.parametrize("key, can_id, payload, fv, frame", VECTORS)
def test_protect_fixed_vectors_match(key, can_id, payload, fv, frame):
    by_hand = payload + (fv & 0xFFFF).to_bytes(2, "big") + cmac(key, can_id.to_bytes(2, "big") + payload +
                                                                 fv.to_bytes(4, "big"))[:6]
    assert secoc.protect(key, can_id, payload, fv).hex() == by_hand.hex() == frame


@pytest.mark.parametrize("call, message", [
    (lambda: secoc.authenticator(0x800, PAYLOAD, 1), "can_id: expected 0..0x7ff, got 0x800"),
    (lambda: secoc.authenticator(-1, PAYLOAD, 1), "can_id: expected 0..0x7ff, got -0x1"),
    (lambda: secoc.authenticator(CAN_ID, PAYLOAD[:7], 1), "payload: expected 8 bytes, got 7"),
    (lambda: secoc.authenticator(CAN_ID, "12345678", 1), "payload: expected 8 bytes, got str"),
    (lambda: secoc.authenticator(CAN_ID, PAYLOAD, 1 << 32), "fv: expected 0..0xffffffff, got 0x100000000"),
    (lambda: secoc.mac48(KEY[:15], CAN_ID, PAYLOAD, 1), "key: expected 16 bytes, got 15"),
    (lambda: secoc.reconstruct(0, 0x10000), "fv_tx: expected 0..0xffff, got 0x10000"),
    (lambda: secoc.reconstruct(1 << 32, 0), "last_fv: expected 0..0xffffffff"),
    (lambda: secoc.Receiver(KEY).verify(CAN_ID, bytes(15)), "data16: expected 16 bytes, got 15"),
    (lambda: secoc.Sender(bytes(17)), "key: expected 16 bytes, got 17"),
    (lambda: secoc.Sender(KEY).protect(CAN_ID, PAYLOAD), "sender: not synchronised"),
])
def test_bad_arguments_value_error_names_argument(call, message):
    with pytest.raises(ValueError, match="^" + message.replace("(", r"\(").replace(")", r"\)")):
        call()


def test_sender_first_frame_after_sync_carries_base_plus_one():
    tx, _ = synced(0x0001FFFF)
    frame = tx.protect(CAN_ID, PAYLOAD)
    assert frame == secoc.protect(KEY, CAN_ID, PAYLOAD, 0x00020000)
    assert tx.last_fv == 0x00020000
    assert tx.protect(CAN_ID, PAYLOAD)[8:10] == b"\x00\x01"


def test_protect_verify_round_trip_accepts_every_frame():
    tx, rx = synced(0xFFF0)        # crosses the 16-bit boundary
    rng = random.Random(1)
    for _ in range(64):
        assert rx.verify(CAN_ID, tx.protect(CAN_ID, rng.randbytes(8)))
    assert (rx.accepted, rx.rejected, rx.reject_run, rx.last_fv) == (64, 0, 0, 0xFFF0 + 64)


def test_verify_unsynchronised_receiver_rejects():
    tx, _ = synced(0)
    rx = secoc.Receiver(KEY)
    assert not rx.verify(CAN_ID, tx.protect(CAN_ID, PAYLOAD))
    assert (rx.accepted, rx.rejected, rx.last_fv) == (0, 1, None)


def assert_rejected_then_recovers(tx, rx, bad: bytes):
    """bad is rejected, L does not move, and the sender's next genuine frame is accepted."""
    last, rejected = rx.last_fv, rx.rejected
    assert not rx.verify(CAN_ID, bad)
    assert rx.last_fv == last and rx.rejected == rejected + 1 and rx.reject_run >= 1
    assert rx.verify(CAN_ID, tx.protect(CAN_ID, PAYLOAD))
    assert rx.reject_run == 0


def test_verify_wrong_key_rejected_l_unchanged():
    tx, rx = synced(100)
    forger = secoc.Sender(OTHER_KEY)
    forger.sync(100)
    assert_rejected_then_recovers(tx, rx, forger.protect(CAN_ID, PAYLOAD))


def test_verify_wrong_can_id_rejected_l_unchanged():
    tx, rx = synced(100)
    other = secoc.Sender(KEY)
    other.sync(100)
    assert_rejected_then_recovers(tx, rx, other.protect(CAN_ID + 1, PAYLOAD))


@pytest.mark.parametrize("bit", range(128))
def test_verify_any_flipped_bit_rejected_l_unchanged(bit):
    # bits 0..63 payload, 64..79 FV, 80..127 MAC
    tx, rx = synced(0x1234)
    good = secoc.protect(KEY, CAN_ID, PAYLOAD, 0x1235)
    assert_rejected_then_recovers(tx, rx, flip(good, bit))


def test_verify_replayed_frame_rejected_l_unchanged():
    tx, rx = synced(7)
    frame = tx.protect(CAN_ID, PAYLOAD)
    assert rx.verify(CAN_ID, frame)
    assert_rejected_then_recovers(tx, rx, frame)


def test_verify_old_frame_after_70000_newer_rejected_l_unchanged():
    tx, rx = synced(0)
    old = tx.protect(CAN_ID, PAYLOAD)
    assert rx.verify(CAN_ID, old)
    for i in range(70000):
        assert rx.verify(CAN_ID, tx.protect(CAN_ID, i.to_bytes(8, "little")))
    assert rx.last_fv == 70001
    assert_rejected_then_recovers(tx, rx, old)


def test_verify_65535_lost_frames_accepted():
    tx, rx = synced(0xABCD0123)
    tx.sync(0xABCD0123 + 65535)            # frames +1 .. +65535 lost
    assert rx.verify(CAN_ID, tx.protect(CAN_ID, PAYLOAD))
    assert rx.last_fv == 0xABCD0123 + 65536


def test_verify_65536_lost_frames_rejected():
    # the limit of a 16-bit FV: the receiver takes the frame for the one after L
    tx, rx = synced(0xABCD0123)
    tx.sync(0xABCD0123 + 65536)
    assert not rx.verify(CAN_ID, tx.protect(CAN_ID, PAYLOAD))
    assert rx.last_fv == 0xABCD0123


def test_verify_reject_run_counts_consecutive_rejections():
    tx, rx = synced(0)
    for n in range(1, 4):
        assert not rx.verify(CAN_ID, bytes(16))
        assert rx.reject_run == n
    assert rx.verify(CAN_ID, tx.protect(CAN_ID, PAYLOAD))
    assert (rx.accepted, rx.rejected, rx.reject_run) == (1, 3, 0)


@pytest.mark.parametrize("last_fv, fv_tx, expected", [
    (0, 1, 1),
    (0, 0, 0x10000),                          # equal low bits: the next 16-bit round
    (0x0001FFFF, 0x0000, 0x00020000),         # the 16-bit boundary
    (0x0001FFFF, 0xFFFF, 0x0002FFFF),
    (0x00020000, 0xFFFF, 0x0002FFFF),
    (0x0002FFFE, 0xFFFF, 0x0002FFFF),
    (0xFFFEFFFF, 0xFFFF, 0xFFFFFFFF),         # the last usable FV
    (0xFFFF0000, 0xFFFF, 0xFFFFFFFF),
    (0xFFFF0001, 0x0000, None),               # would be 0x1_0000_0000: exhausted
    (0xFFFFFFFE, 0xFFFF, 0xFFFFFFFF),
    (0xFFFFFFFF, 0xFFFF, None),
    (0xFFFFFFFF, 0x0000, None),
])
def test_reconstruct_boundaries_expected(last_fv, fv_tx, expected):
    assert secoc.reconstruct(last_fv, fv_tx) == expected


def test_sender_last_fv_used_then_exhausted_error():
    tx, rx = synced(0xFFFFFFFE)
    assert rx.verify(CAN_ID, tx.protect(CAN_ID, PAYLOAD))
    assert rx.last_fv == tx.last_fv == 0xFFFFFFFF
    with pytest.raises(ValueError, match="freshness exhausted"):
        tx.protect(CAN_ID, PAYLOAD)
    assert tx.last_fv == 0xFFFFFFFF


def test_verify_exhausted_receiver_rejects_everything():
    _, rx = synced(0xFFFFFFFF)
    for fv_tx in (0, 1, 0xFFFF):
        frame = secoc.protect(KEY, CAN_ID, PAYLOAD, 0xFFFF0000 | fv_tx)
        assert not rx.verify(CAN_ID, frame)
    assert (rx.last_fv, rx.rejected) == (0xFFFFFFFF, 3)


# Freshness synchronisation: the expected answers are built here with struct and cryptography's
# CMAC over the layout docs/SECURITY.md gives, not with brakeutil.secoc.
NONCE = bytes.fromhex("0123456789abcdef")
OTHER_NONCE = bytes.fromhex("fedcba9876543210")


def answer_of(key: bytes, resp_id: int, data_id: int, fv: int, nonce: bytes) -> bytes:
    mac = cmac(key, struct.pack(">HHI", resp_id, data_id, fv) + nonce)[:8]
    return struct.pack(">HI", data_id, fv) + mac + b"\x00\x00"


def test_sync_request_given_nonce_is_its_8_bytes():
    assert secoc.sync_request(NONCE) == NONCE


def test_sync_request_without_nonce_fresh_8_random_bytes():
    got = {secoc.sync_request() for _ in range(64)}
    assert len(got) == 64 and all(len(n) == 8 for n in got)


@pytest.mark.parametrize("bad", [b"\x00" * 7, b"\x00" * 9, "01234567"])
def test_sync_request_nonce_not_8_bytes_raises(bad):
    with pytest.raises(ValueError):
        secoc.sync_request(bad)


@pytest.mark.parametrize("resp_id,data_id,fv", [(0x7E1, 0x080, 0), (0x7E1, 0x213, 0x12345678),
                                                (0x7E9, 0x100, 0xFFFFFFFF), (0x7E9, 0x133, 65536)])
def test_sync_answer_equals_independent_cmac_layout(resp_id, data_id, fv):
    got = secoc.sync_answer(resp_id, data_id, fv, NONCE, KEY)
    assert len(got) == 16 and got[14:] == b"\x00\x00"
    assert got == answer_of(KEY, resp_id, data_id, fv, NONCE)


def test_sync_answer_mac_covers_resp_id_data_id_fv_and_nonce():
    base = secoc.sync_answer(0x7E1, 0x200, 1000, NONCE, KEY)
    others = [secoc.sync_answer(0x7E9, 0x200, 1000, NONCE, KEY), secoc.sync_answer(0x7E1, 0x201, 1000, NONCE, KEY),
              secoc.sync_answer(0x7E1, 0x200, 1001, NONCE, KEY),
              secoc.sync_answer(0x7E1, 0x200, 1000, OTHER_NONCE, KEY),
              secoc.sync_answer(0x7E1, 0x200, 1000, NONCE, OTHER_KEY)]
    assert len({a[6:14] for a in [base, *others]}) == 6


@pytest.mark.parametrize("resp_id", [0x7E0, 0x7E8, 0x080, -1])
def test_sync_answer_resp_id_not_an_answer_id_raises(resp_id):
    with pytest.raises(ValueError):
        secoc.sync_answer(resp_id, 0x080, 1, NONCE, KEY)


def test_sync_accept_genuine_answer_unsynced_receiver_takes_its_fv():
    ans = answer_of(KEY, 0x7E1, 0x200, 5, NONCE)
    assert secoc.sync_accept(KEY, 0x7E1, ans, NONCE, 70000, False) == (5, None)


@pytest.mark.parametrize("last", [0, 199999, 200000])
def test_sync_accept_genuine_answer_synced_at_or_below_fv_accepted(last):
    ans = answer_of(KEY, 0x7E9, 0x100, 200000, NONCE)
    assert secoc.sync_accept(KEY, 0x7E9, ans, NONCE, last, True) == (200000, None)


def test_sync_accept_synced_receiver_fv_below_last_rejected_stale():
    ans = answer_of(KEY, 0x7E9, 0x100, 199999, NONCE)
    assert secoc.sync_accept(KEY, 0x7E9, ans, NONCE, 200000, True) == (None, "stale")


def test_sync_accept_no_outstanding_request_rejected_no_request():
    ans = answer_of(KEY, 0x7E1, 0x200, 5, NONCE)
    assert secoc.sync_accept(KEY, 0x7E1, ans, None, 0, True) == (None, "no-request")


def test_sync_accept_answer_to_older_nonce_rejected_mac():
    replay = answer_of(KEY, 0x7E1, 0x200, 5, OTHER_NONCE)
    assert secoc.sync_accept(KEY, 0x7E1, replay, NONCE, 0, True) == (None, "mac")


def test_sync_accept_wrong_key_rejected_mac():
    forged = answer_of(OTHER_KEY, 0x7E1, 0x200, 5, NONCE)
    assert secoc.sync_accept(KEY, 0x7E1, forged, NONCE, 0, False) == (None, "mac")


def test_sync_accept_answer_of_the_other_direction_rejected_mac():
    ans = answer_of(KEY, 0x7E9, 0x200, 5, NONCE)
    assert secoc.sync_accept(KEY, 0x7E1, ans, NONCE, 0, True) == (None, "mac")


@pytest.mark.parametrize("where", [0, 2, 5, 6, 13])
def test_sync_accept_flipped_bit_rejected_mac(where):
    ans = bytearray(answer_of(KEY, 0x7E1, 0x200, 5, NONCE))
    ans[where] ^= 0x01
    assert secoc.sync_accept(KEY, 0x7E1, bytes(ans), NONCE, 0, False) == (None, "mac")


@pytest.mark.parametrize("length", [8, 15, 17])
def test_sync_accept_answer_not_16_bytes_raises(length):
    with pytest.raises(ValueError):
        secoc.sync_accept(KEY, 0x7E1, bytes(length), NONCE, 0, True)


def test_sync_accept_then_receiver_takes_next_frame_of_restarted_sender():
    """A sender restarted at base 200000 (first frame 200001) is out of a receiver's reach at L=2;
    after the accepted answer (L := 200000) its frames verify."""
    tx = secoc.Sender(KEY)
    tx.sync(200000)
    rx = secoc.Receiver(KEY)
    rx.sync(2)
    assert not rx.verify(CAN_ID, tx.protect(CAN_ID, PAYLOAD))
    fv, reason = secoc.sync_accept(KEY, 0x7E1, answer_of(KEY, 0x7E1, CAN_ID, tx.last_fv, NONCE), NONCE,
                                   rx.last_fv, True)
    assert reason is None
    rx.sync(fv)
    assert rx.verify(CAN_ID, tx.protect(CAN_ID, PAYLOAD)) and rx.last_fv == 200002
