# SPDX-License-Identifier: MIT
"""brakeutil.secoc_keys and tools/secoc_keys.py: the key file follows the DBC,
generate writes mode 0600 atomically and does not overwrite, and every bad file
gives one KeyFileError line naming the file and the field (the command: that
line on stderr, exit status 2). Keys are made here, in tmp_path."""
from __future__ import annotations

import random
import stat
from pathlib import Path

import cantools
import pytest

from brakeutil import secoc_keys
from brakeutil.secoc_keys import KeyFileError
from conftest import ROOT, run_tool

DBC = ROOT / "dbc" / "brake.dbc"
TOOL = ROOT / "tools" / "secoc_keys.py"
MESSAGES = cantools.database.load_file(str(DBC)).messages
NAMES = [m.name for m in MESSAGES if {"secoc_freshness", "secoc_mac"} <= {s.name for s in m.signals}]
TRAILER = """ SG_ secoc_freshness : 71|16@0+ (1,0) [0|65535] "" A
 SG_ secoc_mac : 87|48@0+ (1,0) [0|281474976710655] "" A
"""
SMALL_DBC = """VERSION ""
NS_ :
BS_:
BU_: A
BO_ 16 ONE: 16 A
 SG_ x : 0|8@1+ (1,0) [0|255] "" A
""" + TRAILER + """BO_ 17 TWO: 16 A
 SG_ y : 0|8@1+ (1,0) [0|255] "" A
""" + TRAILER + """BO_ 18 NOT_SECURED: 8 A
 SG_ z : 0|8@1+ (1,0) [0|255] "" A
"""


def keys_text(keys: dict[str, str], head: str = 'format = "brake-secoc-keys"\nversion = 1\n') -> str:
    return head + "[keys]\n" + "".join(f'{n} = "{v}"\n' for n, v in keys.items())


def good_keys(seed: int = 1) -> dict[str, str]:
    rng = random.Random(seed)
    return {n: rng.randbytes(16).hex() for n in NAMES}


def write(tmp_path: Path, text, name: str = "keys.toml") -> Path:
    p = tmp_path / name
    p.write_bytes(text) if isinstance(text, bytes) else p.write_text(text)
    return p


def load_error(path: Path) -> str:
    with pytest.raises(KeyFileError) as exc:
        secoc_keys.load(path, DBC)
    return str(exc.value)


def test_dbc_has_19_secured_messages_sync_messages_not_keyed():
    assert len(NAMES) == 19 and "DRIVER_DEMAND" in NAMES and "ESC_HYD_PRESSURE" in NAMES
    assert list(secoc_keys.messages(DBC)) == NAMES
    assert {m.name for m in MESSAGES} - set(NAMES) == {"SECOC_SYNC_REQ_VCU", "SECOC_SYNC_RESP_NODES",
                                                        "SECOC_SYNC_REQ_NODES", "SECOC_SYNC_RESP_VCU",
                                                        "XCP_CMD", "XCP_RES"}  # a calibration tool's, classic


@pytest.mark.parametrize("what,edits,error", [
    ("24 bytes", [("BO_ 16 ONE: 16 A", "BO_ 16 ONE: 24 A")], "ONE: 24 data bytes, secured messages have 16"),
    ("FV little-endian", [(" SG_ secoc_freshness : 71|16@0+", " SG_ secoc_freshness : 64|16@1+")],
     "ONE: secoc_freshness: expected unsigned big-endian 16 bits from byte 8 (start bit 71@0+)"),
    ("FV in bytes 6..7", [(" SG_ secoc_freshness : 71|16@0+", " SG_ secoc_freshness : 55|16@0+")],
     "ONE: secoc_freshness: expected unsigned big-endian 16 bits from byte 8 (start bit 71@0+)"),
    ("MAC 40 bits", [(" SG_ secoc_mac : 87|48@0+", " SG_ secoc_mac : 87|40@0+")],
     "ONE: secoc_mac: expected unsigned big-endian 48 bits from byte 10 (start bit 87@0+)"),
    ("payload signal after the trailer",
     [("BO_ 16 ONE: 16 A", "BO_ 16 ONE: 24 A"), (" SG_ x : 0|8@1+", " SG_ x : 128|8@1+")],
     "ONE: 24 data bytes, secured messages have 16"),
])
def test_messages_secured_message_laid_out_wrong_one_line_naming_dbc(tmp_path, what, edits, error):
    text = SMALL_DBC
    for old, new in edits:
        text = text.replace(old, new, 1)
    dbc = write(tmp_path, text, "small.dbc")
    with pytest.raises(KeyFileError) as exc:
        secoc_keys.messages(dbc)
    assert str(exc.value) == f"{dbc}: {error}", what


def test_messages_big_endian_payload_signal_inside_payload_accepted(tmp_path):
    dbc = write(tmp_path, SMALL_DBC.replace(" SG_ x : 0|8@1+", " SG_ x : 15|16@0+", 1), "small.dbc")
    assert secoc_keys.messages(dbc) == {"ONE": 16, "TWO": 17}


def test_messages_no_secured_message_one_line_naming_dbc(tmp_path):
    dbc = write(tmp_path, SMALL_DBC.split("BO_ 18")[0].split("BO_ 16")[0] + "BO_ 18 NOT_SECURED: 8 A\n"
                " SG_ z : 0|8@1+ (1,0) [0|255] \"\" A\n", "none.dbc")
    with pytest.raises(KeyFileError, match=f"^{dbc}: no secured messages"):
        secoc_keys.messages(dbc)


def test_load_good_file_returns_key_per_can_id(tmp_path):
    keys = good_keys()
    got = secoc_keys.load(write(tmp_path, keys_text(keys)), DBC)
    ids = {m.name: m.frame_id for m in cantools.database.load_file(str(DBC)).messages}
    assert got == {ids[n]: bytes.fromhex(v) for n, v in keys.items()}


def test_load_upper_case_hex_accepted(tmp_path):
    keys = {n: v.upper() for n, v in good_keys().items()}
    assert len(secoc_keys.load(write(tmp_path, keys_text(keys)), DBC)) == 19


def test_load_names_follow_the_dbc(tmp_path):
    dbc = write(tmp_path, SMALL_DBC, "small.dbc")
    path = write(tmp_path, keys_text({"ONE": "01" * 16, "TWO": "02" * 16}))
    assert secoc_keys.load(path, dbc) == {16: b"\x01" * 16, 17: b"\x02" * 16}
    assert "keys.ONE: not a message of brake.dbc" in load_error(path)


def bad_cases():
    """(name, file text, the field the error names, a phrase of the error)."""
    k = good_keys()
    head = 'format = "brake-secoc-keys"\nversion = 1\n'

    def with_key(name, value):
        return keys_text({**k, name: value})

    missing = dict(k)
    del missing["BMS_STATE"]
    two_missing = dict(missing)
    del two_missing["ESC_ACCEL"]
    return [
        ("unknown name", keys_text({**k, "NOT_A_MESSAGE": "11" * 16}), "keys.NOT_A_MESSAGE", "not a message of brake.dbc"),
        ("missing name", keys_text(missing), "keys.BMS_STATE", "missing"),
        ("two missing", keys_text(two_missing), "keys.BMS_STATE", "missing (and 1 more)"),
        ("name twice", keys_text(k) + f'DRIVER_DEMAND = "{"33" * 16}"\n', "keys.DRIVER_DEMAND", "more than once"),
        ("wrong format", keys_text(k, 'format = "other"\nversion = 1\n'), "format", "expected 'brake-secoc-keys'"),
        ("no format", keys_text(k, "version = 1\n"), "format", "got nothing"),
        ("wrong version", keys_text(k, 'format = "brake-secoc-keys"\nversion = 2\n'), "version", "expected 1, got 2"),
        ("version string", keys_text(k, 'format = "brake-secoc-keys"\nversion = "1"\n'), "version", "got '1'"),
        ("version bool", keys_text(k, 'format = "brake-secoc-keys"\nversion = true\n'), "version", "got True"),
        ("no version", keys_text(k, 'format = "brake-secoc-keys"\n'), "version", "got nothing"),
        ("unknown field", keys_text(k, head + "extra = 1\n"), "extra", "unknown field"),
        ("no keys table", head, "keys", "got nothing"),
        ("keys not table", head + 'keys = "x"\n', "keys", "got a string"),
        ("non-hex", with_key("VCU_STATUS", "g" + "0" * 31), "keys.VCU_STATUS", "hex digits, got 'g'"),
        ("space in hex", with_key("VCU_STATUS", "00 " + "1" * 29), "keys.VCU_STATUS", "hex digits, got ' '"),
        ("short", with_key("DRIVER_DEMAND", "1" * 31), "keys.DRIVER_DEMAND", "expected 32 hex digits, got 31"),
        ("long", with_key("DRIVER_DEMAND", "1" * 34), "keys.DRIVER_DEMAND", "expected 32 hex digits, got 34"),
        ("not a string", keys_text(k).replace(f'BMS_LIMITS = "{k["BMS_LIMITS"]}"', "BMS_LIMITS = 5"),
         "keys.BMS_LIMITS", "got an integer"),
        ("all zero", with_key("ESC_ACCEL", "0" * 32), "keys.ESC_ACCEL", "all-zero key"),
        ("duplicate key", with_key("VCU_HYD_REQ", k["VCU_MOTOR_REQ"]), "keys.VCU_HYD_REQ", "same key as keys.VCU_MOTOR_REQ"),
        ("invalid toml", keys_text(k) + "this is not toml\n", "", "not valid TOML"),
        ("not utf-8", b"\xff\xfe" + keys_text(k).encode(), "", "not UTF-8"),
    ]


@pytest.mark.parametrize("case", bad_cases(), ids=lambda c: c[0])
def test_load_bad_file_one_line_naming_file_and_field(tmp_path, case):
    _, text, field, phrase = case
    path = write(tmp_path, text)
    msg = load_error(path)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: {field + ': ' if field else ''}"), msg
    assert phrase in msg, msg


def test_load_missing_file_one_line_naming_file(tmp_path):
    path = tmp_path / "absent.toml"
    assert load_error(path) == f"{path}: cannot read key file (No such file or directory)"


def test_load_unreadable_file_one_line_naming_file(tmp_path):
    # a folder in place of the file (a mode-000 file is readable when the tests run as root)
    path = tmp_path / "folder.toml"
    path.mkdir()
    msg = load_error(path)
    assert msg.startswith(f"{path}: cannot read key file (") and "\n" not in msg


def test_load_bad_dbc_one_line_naming_dbc(tmp_path):
    path = write(tmp_path, keys_text(good_keys()))
    with pytest.raises(KeyFileError, match=f"^{tmp_path}/none.dbc: cannot read DBC"):
        secoc_keys.load(path, tmp_path / "none.dbc")


def test_generate_file_loads_mode_0600(tmp_path):
    path = tmp_path / "secoc_keys.toml"
    keys = secoc_keys.generate(path, DBC, rng=random.Random(5))
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert secoc_keys.load(path, DBC) == keys
    assert len(keys) == 19 and len(set(keys.values())) == 19
    text = path.read_text()
    assert text.startswith("# brake SecOC keys: secret, never commit this file\n")
    assert [p.name for p in tmp_path.iterdir()] == ["secoc_keys.toml"]   # no temporary left


def test_generate_rng_reproducible_default_random(tmp_path):
    a = secoc_keys.generate(tmp_path / "a.keys.toml", DBC, rng=random.Random(5))
    b = secoc_keys.generate(tmp_path / "b.keys.toml", DBC, rng=random.Random(5))
    c = secoc_keys.generate(tmp_path / "c.keys.toml", DBC)
    assert a == b and set(a.values()).isdisjoint(c.values())


def test_generate_existing_file_refused_unchanged(tmp_path):
    path = write(tmp_path, "keep me\n", "x.keys.toml")
    with pytest.raises(KeyFileError, match=f"^{path}: exists"):
        secoc_keys.generate(path, DBC)
    assert path.read_text() == "keep me\n"
    secoc_keys.generate(path, DBC, overwrite=True)
    assert len(secoc_keys.load(path, DBC)) == 19


def test_generate_missing_folder_error_nothing_written(tmp_path):
    with pytest.raises(KeyFileError, match="cannot write key file"):
        secoc_keys.generate(tmp_path / "no" / "k.keys.toml", DBC)
    assert list(tmp_path.iterdir()) == []


def test_cli_generate_then_check_exit_0(tmp_path):
    path = tmp_path / "k.keys.toml"
    r = run_tool(TOOL, "generate", str(path))
    assert r.returncode == 0, r.stderr
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    r = run_tool(TOOL, "check", str(path))
    assert (r.returncode, r.stdout, r.stderr) == (0, f"secoc_keys: {path}: 19 keys, ok\n", "")


def test_cli_generate_existing_exit_2_unchanged_force_replaces(tmp_path):
    path = tmp_path / "k.keys.toml"
    assert run_tool(TOOL, "generate", str(path)).returncode == 0
    before = path.read_bytes()
    r = run_tool(TOOL, "generate", str(path))
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith(f"secoc_keys: {path}: exists") and r.stderr.count("\n") == 1
    assert path.read_bytes() == before
    assert run_tool(TOOL, "generate", str(path), "--force").returncode == 0
    assert path.read_bytes() != before
    assert stat.S_IMODE(path.stat().st_mode) == 0o600


def test_cli_check_bad_file_exit_2_one_line(tmp_path):
    path = write(tmp_path, keys_text({**good_keys(), "DRIVER_DEMAND": "1" * 31}))
    r = run_tool(TOOL, "check", str(path))
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == f"secoc_keys: {path}: keys.DRIVER_DEMAND: expected 32 hex digits, got 31\n"


def test_cli_check_other_dbc_follows_it(tmp_path):
    dbc = write(tmp_path, SMALL_DBC, "small.dbc")
    path = tmp_path / "small.keys.toml"
    assert run_tool(TOOL, "generate", str(path), "--dbc", str(dbc)).returncode == 0
    r = run_tool(TOOL, "check", str(path), "--dbc", str(dbc))
    assert (r.returncode, r.stdout) == (0, f"secoc_keys: {path}: 2 keys, ok\n")
    r = run_tool(TOOL, "check", str(path))
    assert r.returncode == 2 and "keys.ONE: not a message of brake.dbc" in r.stderr


@pytest.mark.parametrize("args", [[], ["frobnicate"], ["check"], ["generate", "a", "b"]])
def test_cli_usage_error_exit_2_one_line(args):
    r = run_tool(TOOL, *args)
    assert r.returncode == 2 and r.stderr.startswith("secoc_keys: ") and r.stderr.count("\n") == 1


def test_cli_help_exit_0_names_commands():
    r = run_tool(TOOL, "--help")
    assert r.returncode == 0 and "generate" in r.stdout and "check" in r.stdout
