# SPDX-License-Identifier: MIT
"""firmware/can_msgs.c against dbc/brake.dbc (the source of truth), with cantools:
every message, both directions. For random in-range raw values the firmware's
frame (build/host/can_msgs_tool) must equal cantools' encode of the same
physical values with the E2E fields computed here, and the firmware's unpack
of cantools' frame must give the values back. Also: the CRC-8 SAE J1850 check
value, the identifiers, DLCs and cycle times of firmware/can_msgs.h, and the
CAN_ID_* aliases of hal/cortexm/can_ids.h. The DBC describes the SecOC secured
CAN FD frames: the firmware's messages are its payload signals (CAN_MSGS_DLC
bytes), the trailer signals and the FD attributes are checked against
firmware/secoc.h's constants; the four freshness synchronisation messages
against the layout of docs/SECURITY.md."""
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
SECOC_H = os.path.join(ROOT, "firmware", "secoc.h")
E2E_SIGNALS = ("crc8", "alive_counter")
TRAILER_SIGNALS = ("secoc_freshness", "secoc_mac")
SYNC_MSGS = {0x7E0: "SECOC_SYNC_REQ_VCU", 0x7E1: "SECOC_SYNC_RESP_NODES", 0x7E8: "SECOC_SYNC_REQ_NODES",
             0x7E9: "SECOC_SYNC_RESP_VCU"}
XCP_MSGS = {0x7F2: "XCP_CMD", 0x7F3: "XCP_RES"}                   # a calibration tool's XCP on CAN
NODES_TO_VCU = ["PEDAL", "ABS", "INV_F", "INV_R", "BMS"]          # the nodes that send to the VCU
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


def secoc_h(name):
    text = open(SECOC_H, encoding="utf-8").read()
    return int(re.search(rf"^#define {name} (\d+)u", text, re.M).group(1))


def data_messages(db):
    """The firmware's messages: every DBC message but the synchronisation and XCP ones."""
    return [m for m in db.messages if m.frame_id not in SYNC_MSGS and m.frame_id not in XCP_MSGS]


def payload_signals(msg):
    return [s for s in msg.signals if s.name not in TRAILER_SIGNALS]


def protected(msg):
    return all(any(s.name == n for s in msg.signals) for n in E2E_SIGNALS)


def cantools_frame(msg, raw, counter):
    """The payload (the first CAN_MSGS_DLC bytes of cantools' frame, trailer signals 0) and the
    physical values."""
    n = secoc_h("SECOC_PAYLOAD_BYTES")
    phys = {s.name: raw[s.name] * s.scale + s.offset for s in payload_signals(msg) if s.name not in E2E_SIGNALS}
    trailer = {s: 0 for s in TRAILER_SIGNALS}
    if protected(msg):
        phys.update(crc8=0, alive_counter=counter)
        data = bytearray(msg.encode({**phys, **trailer}))[:n]
        phys["crc8"] = frame_crc(msg.frame_id, bytes(data))
    return bytes(msg.encode({**phys, **trailer}))[:n], phys


def test_crc8_j1850_check_value_is_0x4b():
    assert crc8_j1850(b"123456789") == 0x4B


def period_us(name):
    """CAN_MSGS_<name> of firmware/can_msgs.h."""
    text = open(CAN_MSGS_H, encoding="utf-8").read()
    return int(re.search(rf"#define CAN_MSGS_{name} (\d+)u", text).group(1))


def test_dbc_every_data_message_8_byte_payload_5_ms_and_e2e_layout(db):
    payload_bits = 8 * secoc_h("SECOC_PAYLOAD_BYTES")
    for msg in data_messages(db):
        # Every message at 5 ms but the calibration's ID, once a second (the firmware's period).
        want = period_us("CALIB_ID_PERIOD_US") // 1000 if msg.name == "VCU_CALIB_ID" else 5
        assert msg.cycle_time == want, msg.name
        for s in payload_signals(msg):
            assert s.byte_order == "little_endian", (msg.name, s.name)
            assert s.start + s.length <= payload_bits, (msg.name, s.name)
        if protected(msg):
            crc = msg.get_signal_by_name("crc8")
            ctr = msg.get_signal_by_name("alive_counter")
            assert (crc.start, crc.length, ctr.start, ctr.length) == (0, 8, 8, 4), msg.name
    assert sum(protected(m) for m in db.messages) == 14


def test_dbc_data_messages_secured_can_fd_frames_as_secoc_h(db):
    """Every data message: SECOC_FRAME_BYTES long, CAN FD with bit rate switch, the freshness's
    SECOC_FV_TX_bits then the MAC's SECOC_MAC_TX_bits big-endian right after the payload."""
    payload = secoc_h("SECOC_PAYLOAD_BYTES")
    fv_bits, mac_bits = secoc_h("SECOC_FV_TX_bits"), secoc_h("SECOC_MAC_TX_bits")
    assert (payload, fv_bits, mac_bits, secoc_h("SECOC_FRAME_BYTES")) == (8, 16, 48, 16)
    assert db.dbc.attributes["BusType"].value == "CAN FD"
    for msg in data_messages(db):
        assert msg.length == secoc_h("SECOC_FRAME_BYTES") and msg.is_fd, msg.name
        assert msg.dbc.attributes["CANFD_BRS"].value == 1, msg.name
        fv, mac = (msg.get_signal_by_name(n) for n in TRAILER_SIGNALS)
        assert (fv.byte_order, fv.start, fv.length, fv.is_signed) == ("big_endian", 8 * payload + 7, fv_bits, False)
        mac_byte = payload + fv_bits // 8
        assert (mac.byte_order, mac.start, mac.length, mac.is_signed) == ("big_endian", 8 * mac_byte + 7, mac_bits,
                                                                          False)
        assert mac_byte + mac_bits // 8 == msg.length
        data = bytes(range(1, 17))
        got = msg.decode(data, decode_choices=False)
        assert got["secoc_freshness"] == int.from_bytes(data[8:10], "big"), msg.name
        assert got["secoc_mac"] == int.from_bytes(data[10:16], "big"), msg.name
        assert fv.comment and mac.comment, msg.name
        assert set(fv.receivers) == set(mac.receivers) == {r for s in payload_signals(msg) for r in s.receivers}, \
            msg.name


def test_dbc_data_message_payload_alone_decodes_truncated(db):
    """A run without a key file sends the 8-byte payload alone: it decodes to the payload signals."""
    msg = db.get_message_by_name("BMS_LIMITS")
    got = msg.decode(bytes(range(8)), decode_choices=False, allow_truncated=True)
    assert set(got) == {s.name for s in payload_signals(msg)}


def test_dbc_sync_messages_layout_senders_receivers(db):
    """The four freshness synchronisation messages of docs/SECURITY.md: requests of an 8-byte nonce,
    answers of data_id (2 B), FV (4 B), MAC (8 B), 2 zero bytes, all big-endian, CAN FD."""
    assert {m.frame_id: m.name for m in db.messages if m.frame_id in SYNC_MSGS} == SYNC_MSGS
    for fid in (0x7E0, 0x7E8):
        msg = db.get_message_by_frame_id(fid)
        (nonce,) = msg.signals
        assert (msg.length, msg.is_fd, nonce.name, nonce.byte_order, nonce.start, nonce.length) == \
            (8, True, "secoc_sync_nonce", "big_endian", 7, 64)
    for fid in (0x7E1, 0x7E9):
        msg = db.get_message_by_frame_id(fid)
        assert msg.length == 16 and msg.is_fd
        layout = [(s.name, s.byte_order, s.start, s.length, s.is_signed) for s in msg.signals]
        assert layout == [("secoc_sync_data_id", "big_endian", 7, 16, False),
                          ("secoc_sync_fv", "big_endian", 23, 32, False),
                          ("secoc_sync_mac", "big_endian", 55, 64, False),
                          ("secoc_sync_reserved", "big_endian", 119, 16, False)]
        data = bytes.fromhex("0213" "12345678" "0011223344556677" "0000")
        assert msg.decode(data) == {"secoc_sync_data_id": 0x213, "secoc_sync_fv": 0x12345678,
                                    "secoc_sync_mac": 0x0011223344556677, "secoc_sync_reserved": 0}
    req_vcu, resp_nodes, req_nodes, resp_vcu = (db.get_message_by_frame_id(i) for i in SYNC_MSGS)
    vcu_rx_senders = sorted({n for m in data_messages(db) if "VCU" in m.receivers for n in m.senders})
    vcu_tx_receivers = sorted({n for m in data_messages(db) if "VCU" in m.senders for n in m.receivers})
    assert sorted(NODES_TO_VCU) == vcu_rx_senders
    assert req_vcu.senders == ["VCU"] and sorted(req_vcu.receivers) == vcu_rx_senders
    assert sorted(resp_nodes.senders) == vcu_rx_senders and resp_nodes.receivers == {"VCU"}
    assert sorted(req_nodes.senders) == vcu_tx_receivers and req_nodes.receivers == {"VCU"}
    assert resp_vcu.senders == ["VCU"] and sorted(resp_vcu.receivers) == vcu_tx_receivers


def test_dbc_xcp_messages_classic_8_byte_frames_at_can_ids_h(db):
    """XCP on CAN: the tool's commands and the VCU's responses, classic frames of one packet,
    at hal/cortexm/can_ids.h's identifiers, above every other message."""
    assert {m.frame_id: m.name for m in db.messages if m.frame_id in XCP_MSGS} == XCP_MSGS
    cmd, res = db.get_message_by_frame_id(0x7F2), db.get_message_by_frame_id(0x7F3)
    assert (cmd.length, res.length) == (8, 8)
    assert not cmd.is_fd and not res.is_fd
    assert cmd.senders == ["XCP_TOOL"] and res.senders == ["VCU"]
    assert max(m.frame_id for m in db.messages if m.frame_id not in XCP_MSGS) < min(XCP_MSGS)
    ids = open(CAN_IDS_H, encoding="utf-8").read()
    assert int(re.search(r"#define CAN_ID_XCP_CMD (0x[0-9A-F]+)u", ids).group(1), 16) == 0x7F2
    assert int(re.search(r"#define CAN_ID_XCP_RES (0x[0-9A-F]+)u", ids).group(1), 16) == 0x7F3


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
    assert sum(s.length for s in payload_signals(msg)) == 8 * secoc_h("SECOC_PAYLOAD_BYTES")


def test_firmware_ids_match_dbc(db):
    text = open(CAN_MSGS_H, encoding="utf-8").read()
    fw = {m.group(1): int(m.group(2), 16) for m in re.finditer(r"#define CAN_MSGS_ID_(\w+) (0x[0-9A-Fa-f]+)u", text)}
    assert {n: i for n, i in fw.items() if i not in SYNC_MSGS} == {m.name: m.frame_id for m in data_messages(db)}
    assert all(SYNC_MSGS[i] == n for n, i in fw.items() if i in SYNC_MSGS)   # if the firmware names them
    ids = open(CAN_IDS_H, encoding="utf-8").read()
    for name, alias in re.findall(r"#define CAN_ID_(\w+) CAN_MSGS_ID_(\w+)", ids):
        assert name == alias and name in fw
    assert re.search(r"#define CAN_MSGS_PERIOD_US 5000u", text)
    assert re.search(r"#define CAN_MSGS_DLC 8u", text)


@pytest.mark.parametrize("name", [
    "DRIVER_DEMAND", "INV_FRONT_STATUS", "INV_REAR_STATUS", "BMS_LIMITS", "BMS_STATE", "WHEEL_SPEEDS_F",
    "WHEEL_SPEEDS_R", "ESC_ACCEL", "ESC_HYD_PRESSURE", "VCU_MOTOR_REQ", "VCU_HYD_REQ", "VCU_STATUS", "VCU_BRAKE_LAMP",
    "VCU_ABS_REQ", "VCU_DIAG_FORCES", "VCU_DIAG_SPEED", "VCU_E2E_COUNTERS", "VCU_DIAG_FAULTS",
    "VCU_CALIB_ID"])
def test_firmware_pack_unpack_equals_cantools_both_directions(db, tool, name):
    msg = db.get_message_by_name(name)
    rng = random.Random(name)
    cases = []
    for k in range(SAMPLES):
        raw = {}
        for s in payload_signals(msg):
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
        decoded = msg.decode(want, decode_choices=False, allow_truncated=True)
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
