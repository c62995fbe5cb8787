"""Tests of tools/pil.py's comparison and trace counting, and of tools/target_report.py's
prologue parsing: a PIL that cannot see a difference would pass anything."""

from __future__ import annotations

import struct

from brakecheck import pil, target_report

FIELDS = ["a", "b", "c"]


def pack(rows):
    return b"".join(struct.pack("<3i", *r) for r in rows)


def test_first_difference_identical_none():
    rows = [(1, 2, 3), (4, 5, 6)]
    assert pil.first_difference(pack(rows), pack(rows), 3, FIELDS) is None


def test_first_difference_one_bit_reports_tick_and_field():
    host = pack([(1, 2, 3), (4, 5, 6), (7, 8, 9)])
    tgt = pack([(1, 2, 3), (4, 5, 6 ^ 1), (7, 8, 9)])
    assert pil.first_difference(host, tgt, 3, FIELDS) == (1, "c", 6, 7)


def test_first_difference_short_target_reports_count():
    host = pack([(1, 2, 3), (4, 5, 6)])
    tgt = pack([(1, 2, 3)])
    tick, field, n_host, n_tgt = pil.first_difference(host, tgt, 3, FIELDS)
    assert (tick, field, n_host, n_tgt) == (1, "(record count)", 2, 1)


def test_count_trace_counts_step_entry_to_return(tmp_path):
    # caller at 0x100..0x120, step at 0x200; a callee at 0x300 is counted with the step
    pcs = [0x100, 0x104, 0x200, 0x202, 0x300, 0x302, 0x204, 0x108, 0x10a, 0x200, 0x202, 0x10c]
    trace = tmp_path / "t.log"
    trace.write_text("".join(f"Trace 0: 0x7f00 [00800408/{pc:08x}/00000110/ff000201] f\n" for pc in pcs))
    assert pil.count_trace(str(trace), 0x200, 0x100, 0x120) == [5, 2]


def test_out_fields_match_header():
    fields = pil.out_fields(str(pil.ROOT) + "/hal/cortexm/pil_format.h")
    assert fields[0] == "motor_torque_front_mNm" and "diag_flags" in fields and len(fields) == len(set(fields))


def test_strategies_include_curve_i():
    found = dict(pil.strategies(str(pil.ROOT) + "/firmware/brake_calib.h"))
    assert found["curve_i"] == 0


def test_disassembly_prologue_sums_pushes_and_sub(monkeypatch):
    listing = ("08000000 <f>:\n"
               " 8000000:\tpush\t{r4, r5, r6, lr}\n"
               " 8000002:\tsub\tsp, #24\n"
               " 8000004:\tbl\t8000010 <g>\n"
               "08000010 <g>:\n"
               " 8000010:\tstmdb\tsp!, {r4, r5, r6, r7, r8, r9, sl, lr}\n"
               " 8000014:\tbx\tlr\n")
    monkeypatch.setattr(target_report, "run", lambda cmd: listing)
    funcs = target_report.disassembly("objdump", "x.elf")
    assert funcs["f"]["prologue"] == 16 + 24 and funcs["f"]["calls"] == {"g"}
    assert funcs["g"]["prologue"] == 32
    (depth, chain), errors = target_report.worst_path(funcs, {}, "f")
    assert depth == 72 and chain == ["f", "g"] and errors == []
