# SPDX-License-Identifier: MIT
"""firmware/can_msgs.c against dbc/brake.dbc (the source of truth), with cantools:
every message, both directions. For random in-range raw values the firmware's
frame (build/host/can_msgs_tool) must equal cantools' encode of the same
physical values with the E2E fields computed here, and the firmware's unpack
of cantools' frame must give the values back. Also: the CRC-8 SAE J1850 check
value, the identifiers, DLCs and cycle times of firmware/can_msgs.h, and the
CAN_ID_* aliases of hal/cortexm/can_ids.h."""
import os
import random
import re
import subprocess

import cantools
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DBC = os.path.join(ROOT, "dbc", "brake.dbc")
TOOL = os.path.join(ROOT, "build", "host", "can_msgs_tool")
CAN_MSGS_H = os.path.join(ROOT, "firmware", "can_msgs.h")
CAN_IDS_H = os.path.join(ROOT, "hal", "cortexm", "can_ids.h")
E2E_SIGNALS = ("crc8", "alive_counter")
SAMPLES = 200


def crc8_j1850(data: bytes) -> int:
    """Independent bitwise reference: poly 0x1D, init 0xFF, xor-out 0xFF."""
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def frame_crc(frame_id: int, payload: bytes) -> int:
    return crc8_j1850(bytes([frame_id & 0xFF, (frame_id >> 8) & 0xFF]) + payload[1:])


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(DBC)


@pytest.fixture(scope="module")
def tool():
    assert os.access(TOOL, os.X_OK), f"{TOOL} not built (make test builds it)"

    def run(lines):
        r = subprocess.run([TOOL], input="".join(ln + "\n" for ln in lines), capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 0, r.stdout[-500:] + r.stderr
        return r.stdout.splitlines()
    return run


def raw_range(sig):
    lo = sig.minimum if sig.minimum is not None else (-(1 << (sig.length - 1)) if sig.is_signed else 0)
    hi = sig.maximum if sig.maximum is not None else ((1 << (sig.length - 1)) - 1 if sig.is_signed else
                                                       (1 << sig.length) - 1)
    return round((lo - sig.offset) / sig.scale), round((hi - sig.offset) / sig.scale)


def protected(msg):
    return all(any(s.name == n for s in msg.signals) for n in E2E_SIGNALS)


def cantools_frame(msg, raw, counter):
    phys = {s.name: raw[s.name] * s.scale + s.offset for s in msg.signals if s.name not in E2E_SIGNALS}
    if protected(msg):
        phys.update(crc8=0, alive_counter=counter)
        data = bytearray(msg.encode(phys))
        phys["crc8"] = frame_crc(msg.frame_id, bytes(data))
    return bytes(msg.encode(phys)), phys


def test_crc8_j1850_check_value_is_0x4b():
    assert crc8_j1850(b"123456789") == 0x4B


def test_dbc_every_message_8_bytes_5_ms_and_e2e_layout(db):
    for msg in db.messages:
        assert msg.length == 8, msg.name
        assert msg.cycle_time == 5, msg.name
        for s in msg.signals:
            assert s.byte_order == "little_endian", (msg.name, s.name)
        if protected(msg):
            crc = msg.get_signal_by_name("crc8")
            ctr = msg.get_signal_by_name("alive_counter")
            assert (crc.start, crc.length, ctr.start, ctr.length) == (0, 8, 8, 4), msg.name
    assert sum(protected(m) for m in db.messages) == 14


def test_diag_faults_masks_width_matches_firmware_and_table(db):
    """VCU_DIAG_FAULTS' masks are CAN_MSGS_DIAG_MASK_BITS wide (can_msgs.h),
    unsigned over their whole width, and hold every DIAG_ID_* of diag.h."""
    text = open(CAN_MSGS_H, encoding="utf-8").read()
    bits = int(re.search(r"^#define CAN_MSGS_DIAG_MASK_BITS (\d+)u", text, re.M).group(1))
    diag_h = open(os.path.join(ROOT, "firmware", "diag.h"), encoding="utf-8").read()
    count = int(re.search(r"^#define DIAG_ID_COUNT (\d+)u", diag_h, re.M).group(1))
    msg = db.get_message_by_name("VCU_DIAG_FAULTS")
    for name in ("diag_active_mask", "diag_latched_mask"):
        s = msg.get_signal_by_name(name)
        assert (s.length, s.is_signed, s.minimum, s.maximum) == (bits, False, 0, (1 << bits) - 1), name
    assert count <= bits
    assert sum(s.length for s in msg.signals) == 8 * msg.length


def test_firmware_ids_match_dbc(db):
    text = open(CAN_MSGS_H, encoding="utf-8").read()
    fw = {m.group(1): int(m.group(2), 16) for m in re.finditer(r"#define CAN_MSGS_ID_(\w+) (0x[0-9A-Fa-f]+)u", text)}
    assert fw == {m.name: m.frame_id for m in db.messages}
    ids = open(CAN_IDS_H, encoding="utf-8").read()
    for name, alias in re.findall(r"#define CAN_ID_(\w+) CAN_MSGS_ID_(\w+)", ids):
        assert name == alias and name in fw
    assert re.search(r"#define CAN_MSGS_PERIOD_US 5000u", text)
    assert re.search(r"#define CAN_MSGS_DLC 8u", text)


@pytest.mark.parametrize("name", [
    "DRIVER_DEMAND", "INV_FRONT_STATUS", "INV_REAR_STATUS", "BMS_LIMITS", "BMS_STATE", "WHEEL_SPEEDS_F",
    "WHEEL_SPEEDS_R", "ESC_ACCEL", "ESC_HYD_PRESSURE", "VCU_MOTOR_REQ", "VCU_HYD_REQ", "VCU_STATUS", "VCU_BRAKE_LAMP",
    "VCU_ABS_REQ", "VCU_DIAG_FORCES", "VCU_DIAG_SPEED", "VCU_E2E_COUNTERS", "VCU_DIAG_FAULTS"])
def test_firmware_pack_unpack_equals_cantools_both_directions(db, tool, name):
    msg = db.get_message_by_name(name)
    rng = random.Random(name)
    cases = []
    for k in range(SAMPLES):
        raw = {}
        for s in msg.signals:
            if s.name in E2E_SIGNALS:
                continue
            lo, hi = raw_range(s)
            raw[s.name] = lo if k == 0 else hi if k == 1 else rng.randint(lo, hi)
        cases.append((raw, k % 16))
    pack_lines = [f"pack {name} {ctr} " + " ".join(f"{n}={v}" for n, v in raw.items()) for raw, ctr in cases]
    packed = tool(pack_lines)
    expected = [cantools_frame(msg, raw, ctr) for raw, ctr in cases]
    for (raw, ctr), got, (want, _) in zip(cases, packed, expected):
        assert got == want.hex(), f"{name} {raw} counter {ctr}: firmware {got}, cantools {want.hex()}"
    unpacked = tool([f"unpack {name} {want.hex()}" for want, _ in expected])
    for (raw, ctr), line, (want, phys) in zip(cases, unpacked, expected):
        vals = dict(kv.split("=") for kv in line.split())
        for n, v in raw.items():
            assert int(vals[n]) == v, f"{name}.{n}: firmware {vals[n]}, sent {v}"
        decoded = msg.decode(want, decode_choices=False)
        for n in raw:
            assert decoded[n] == pytest.approx(phys[n], abs=0), (name, n)
        if protected(msg):
            assert vals["crc_ok"] == "1" and int(vals["alive_counter"]) == ctr


def test_firmware_unpack_bad_crc_reported(db, tool):
    msg = db.get_message_by_name("BMS_LIMITS")
    want, _ = cantools_frame(msg, {"bms_charge_power_limit_W": 5000, "bms_charge_current_limit_mA": 100000}, 3)
    bad = bytearray(want)
    bad[4] ^= 0x01
    (line,) = tool([f"unpack BMS_LIMITS {bytes(bad).hex()}"])
    assert "crc_ok=0" in line
