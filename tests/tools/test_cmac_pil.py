# SPDX-License-Identifier: MIT
"""Tests of tools/cmac_pil.py's file formats, comparison and cost parsing: a target
check that cannot see a wrong MAC would pass anything."""
import struct

import pytest

from brakecheck import cmac_cases, cmac_pil

CASES = cmac_cases.cases(count=5)


def macs_file(tmp_path, macs, magic=cmac_pil.OUT_MAGIC):
    p = tmp_path / "out.bin"
    p.write_bytes(struct.pack("<2I", magic, len(macs)) + b"".join(macs))
    return p


def test_pack_cases_header_and_records_layout_of_target():
    data = cmac_pil.pack_cases(CASES)
    assert struct.unpack_from("<4I", data) == (cmac_pil.IN_MAGIC, 1, 5, 132)
    key, length, msg = cmac_pil.RECORD.unpack_from(data, 16 + 132)
    assert (key, msg[:length]) == CASES[1]
    assert len(data) == 16 + 5 * 132


def test_pack_cases_message_too_long_rejected():
    with pytest.raises(ValueError):
        cmac_pil.pack_cases([(bytes(16), bytes(cmac_pil.MSG_MAX + 1))])


def test_read_macs_round_trip_and_bad_magic_rejected(tmp_path):
    macs = [bytes([i]) * 16 for i in range(3)]
    assert cmac_pil.read_macs(macs_file(tmp_path, macs)) == macs
    with pytest.raises(ValueError):
        cmac_pil.read_macs(macs_file(tmp_path, macs, magic=0))


def test_first_differences_equal_macs_none():
    ref = [cmac_cases.reference_mac(k, m) for k, m in CASES]
    assert cmac_pil.first_differences(CASES, ref, ref) == (0, [])


@pytest.mark.parametrize("side", ["target", "host"])
def test_first_differences_one_bit_reported_with_case(side):
    ref = [cmac_cases.reference_mac(k, m) for k, m in CASES]
    wrong = list(ref)
    wrong[3] = bytes([ref[3][0]]) + bytes([ref[3][1] ^ 1]) + ref[3][2:]
    target, host = (wrong, ref) if side == "target" else (ref, wrong)
    n, bad = cmac_pil.first_differences(CASES, target, host)
    assert n == 1 and bad[0]["case"] == 3 and bad[0][side] == wrong[3].hex()


def test_parse_costs_systick_times_40_per_call():
    costs = cmac_pil.parse_costs("noise\ncost mac_8_bytes 1000 135025\ncost init 10 5\n")
    assert costs["mac_8_bytes"] == {"calls": 1000, "systick": 135025, "instr_per_call": 5401.0}
    assert costs["init"]["instr_per_call"] == 20.0
