# SPDX-License-Identifier: MIT
"""firmware/secoc.c (through build/host/cmac_tool's protect and verify verbs) against the
Python reference tools/brakeutil/secoc.py, which is itself built on Python cryptography's
CMAC: trailers bit-exact on 1 000 random keys, IDs, payloads and freshness values from a
fixed seed; and the receiver's decision (accept with which freshness value, or reject) the
same on genuine frames, frames MACed with another key, random trailers and replays, from
random last-accepted values including the 16-bit block edges and the end of the counter."""
import os
import random
import subprocess

import pytest

from brakeutil import secoc

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TOOL = os.path.join(ROOT, "build", "host", "cmac_tool")
SEED = 20261224
CASES = 1000


def run_tool(lines):
    assert os.access(TOOL, os.X_OK), f"{TOOL} not built (make test builds it)"
    r = subprocess.run([TOOL], input="".join(ln + "\n" for ln in lines), capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout[-500:] + r.stderr
    return r.stdout.splitlines()


def random_case(rng):
    key = rng.randbytes(16)
    can_id = rng.randrange(0x800)
    payload = rng.randbytes(8)
    fv = rng.choice([rng.randrange(1 << 32), rng.randrange(1 << 16), (1 << 32) - 1 - rng.randrange(4)])
    return key, can_id, payload, fv


def test_secoc_protect_random_cases_equal_python_reference():
    rng = random.Random(SEED)
    cases = [random_case(rng) for _ in range(CASES)]
    got = run_tool([f"protect {k.hex()} {i:03x} {p.hex()} {fv:08x}" for k, i, p, fv in cases])
    assert len(got) == len(cases)
    bad = [(c, g) for c, g in zip(cases, got) if g != secoc.protect(*c)[secoc.PAYLOAD_BYTES:].hex()]
    assert not bad, f"{len(bad)} of {len(cases)} differ, first: {bad[0]}"


def frames(rng):
    """(key, last accepted FV, can_id, payload, trailer, what) over the kinds of frame a receiver meets."""
    out = []
    for _ in range(CASES):
        key, can_id, payload, _ = random_case(rng)
        last = rng.choice([rng.randrange(1 << 32), (rng.randrange(1 << 16) << 16) | 0xFFFF,
                           rng.randrange(1 << 16) << 16, (1 << 32) - 1 - rng.randrange(3)])
        kind = rng.choice(["genuine", "genuine", "other-key", "random", "replay"])
        if kind == "genuine":
            fv = min(last + rng.choice([1, 2, rng.randrange(1, 1 << 16), 1 << 16]), (1 << 32) - 1)
            k = key
        elif kind == "replay":
            fv = max(last - rng.randrange(0, 1 << 20), 0)
            k = key
        else:
            fv = min(last + 1, (1 << 32) - 1)
            k = rng.randbytes(16)
        data = secoc.protect(k, can_id, payload, fv)
        if kind == "random":
            data = data[:secoc.PAYLOAD_BYTES + 2] + rng.randbytes(6)
        out.append((key, last, can_id, payload, data[secoc.PAYLOAD_BYTES:], kind))
    return out


def python_decision(key, last, can_id, payload, trailer):
    rx = secoc.Receiver(key)
    rx.sync(last)
    if rx.verify(can_id, payload + trailer):
        return f"ok {rx.last_fv:08x}"
    return "reject " + ("FRESHNESS" if secoc.reconstruct(last, int.from_bytes(trailer[:2], "big")) is None
                        else "MAC")


def test_secoc_verify_random_frames_same_decision_as_python_reference():
    rng = random.Random(SEED + 1)
    cases = frames(rng)
    got = run_tool([f"verify {k.hex()} {last:08x} {i:03x} {p.hex()} {t.hex()}" for k, last, i, p, t, _ in cases])
    assert len(got) == len(cases)
    want = [python_decision(k, last, i, p, t) for k, last, i, p, t, _ in cases]
    bad = [(c, g, w) for c, g, w in zip(cases, got, want) if g != w]
    assert not bad, f"{len(bad)} of {len(cases)} differ, first: {bad[0]}"
    # The decisions are the scheme's, not only the two implementations' agreement:
    # forgeries and replays never pass; a genuine frame passes unless its value is at or
    # below the last one (the counter's end).
    for (_, last, _, _, trailer, kind), g in zip(cases, got):
        if kind in ("other-key", "random", "replay"):
            assert g.startswith("reject"), (kind, last, g)
    kinds = {kind for *_, kind in cases}
    assert kinds == {"genuine", "other-key", "random", "replay"}
    assert sum(g.startswith("ok") for g in got) > CASES // 4


def test_secoc_tool_bad_lines_error_and_status_2():
    r = subprocess.run([TOOL], input="protect 00 1\nverify 2b7e151628aed2a6abf7158809cf4f3c 0 800 "
                       "5a13e803204e0010 00015fccc6768455\n", capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert r.stdout.splitlines() == ["error: expected protect KEY32 ID4 PAYLOAD16 FV8", "error: bad hex"]


@pytest.mark.parametrize("fv", [1, 0x0001FFFF, 0xFFFFFFFE])
def test_secoc_protect_known_answers_of_firmware_test_equal_python_reference(fv):
    """The trailers tests/firmware/test_secoc.c expects, from the reference here."""
    key = bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c")
    payload = bytes([0x5A, 0x13, 0xE8, 0x03, 0x20, 0x4E, 0x00, 0x10])
    can_id = 0x213 if fv == 0xFFFFFFFE else 0x080
    want = {1: "00015fccc6768455", 0x0001FFFF: "ffff1e49c7f74b00", 0xFFFFFFFE: "fffeb68553d861b5"}[fv]
    assert secoc.protect(key, can_id, payload, fv)[secoc.PAYLOAD_BYTES:].hex() == want
    assert run_tool([f"protect {key.hex()} {can_id:03x} {payload.hex()} {fv:08x}"]) == [want]
