# SPDX-License-Identifier: MIT
"""firmware/cmac.c (through build/host/cmac_tool) against Python cryptography's
AES-128 CMAC: 1 000 random keys and messages of 0..100 bytes from a fixed seed
(tools/brakecheck/cmac_cases.py), every MAC bit-exact; and the reference
itself against RFC 4493's four examples, so a wrong reference cannot pass."""
import os
import subprocess

import pytest

from brakecheck import cmac_cases

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TOOL = os.path.join(ROOT, "build", "host", "cmac_tool")

RFC4493_KEY = bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c")
RFC4493_MSG = bytes.fromhex("6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e51"
                            "30c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710")
RFC4493_MACS = {0: "bb1d6929e95937287fa37d129b756746", 16: "070a16b46b4d4144f79bdd9dd04a287c",
                40: "dfa66747de9ae63030ca32611497c827", 64: "51f0bebf7e3b9d92fc49741779363cfe"}


def run_tool(lines):
    assert os.access(TOOL, os.X_OK), f"{TOOL} not built (make test builds it)"
    r = subprocess.run([TOOL], input="".join(ln + "\n" for ln in lines), capture_output=True, text=True,
                       timeout=120)
    return r


@pytest.mark.parametrize("length", sorted(RFC4493_MACS))
def test_reference_mac_rfc4493_examples_match(length):
    assert cmac_cases.reference_mac(RFC4493_KEY, RFC4493_MSG[:length]).hex() == RFC4493_MACS[length]


@pytest.mark.parametrize("length", sorted(RFC4493_MACS))
def test_cmac_tool_rfc4493_examples_match(length):
    r = run_tool([cmac_cases.tool_line(RFC4493_KEY, RFC4493_MSG[:length])])
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.split() == [RFC4493_MACS[length]]


def test_cases_fixed_seed_every_length_and_distinct_keys():
    cases = cmac_cases.cases()
    assert cases == cmac_cases.cases()
    assert len(cases) == 1000
    # Every length 0..100 occurs: the empty message, whole blocks (K1) and
    # partial blocks (K2) of one to seven blocks are all among them.
    assert {len(m) for _, m in cases} == set(range(cmac_cases.MAX_LEN + 1))
    assert len({k for k, _ in cases}) == len(cases)


def test_cmac_tool_random_messages_equal_cryptography():
    cases = cmac_cases.cases()
    r = run_tool([cmac_cases.tool_line(k, m) for k, m in cases])
    assert r.returncode == 0, r.stdout[-500:] + r.stderr
    got = r.stdout.split()
    assert len(got) == len(cases)
    bad = [(k.hex(), m.hex(), g) for (k, m), g in zip(cases, got) if g != cmac_cases.reference_mac(k, m).hex()]
    assert not bad, f"{len(bad)} of {len(cases)} differ, first: {bad[0]}"


def test_cmac_tool_bad_line_error_and_status_2():
    r = run_tool(["00" * 16, "zz" * 16 + " 00", "00" * 15 + " 00", "00" * 16 + " 0"])
    assert r.returncode == 2
    assert r.stdout.splitlines() == ["error: expected KEY32 MSGHEX"] + ["error: bad hex"] * 3
