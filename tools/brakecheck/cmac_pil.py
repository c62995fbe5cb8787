# SPDX-License-Identifier: MIT
"""The firmware's AES-128 CMAC on the Cortex-M4 (qemu mps2-an386) against Python cryptography and the host.

1. writes the cases of brakecheck.cmac_cases (the host cross-check's: 1 000 random
   keys and messages of 0..100 bytes, fixed seed) to a cases file;
2. runs build/cortexm/cmac_pil.elf (`mac IN OUT`, under -icount shift=0) and
   build/host/cmac_tool on them; every target MAC must equal the host's and
   Python cryptography's (the target also checks its cmac_verify on each);
3. reads the target's cost lines: SysTick counts for CMAC_PIL_COST_CALLS calls,
   40 instructions per count under -icount shift=0 (as tools/pil.py), so the
   instructions per call of an 8-byte frame's MAC, its verification (24-bit
   tag) and a key set-up, each including the call and loop of the harness;
4. runs the image once more (`once IN`) under qemu's instruction trace and counts
   the instructions of one call of each from its entry to its return (exact).
Writes OUT/results.json; exit 0 when every MAC agrees, 1 when one differs, 2 on a
harness error."""
from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
from pathlib import Path

from brakecheck import cmac_cases
from brakecheck.pil import SYSTICK_INSTR, count_trace, qemu, symbols
from brakeutil.files import write_atomic

IN_MAGIC = 0x43414D43
OUT_MAGIC = 0x4F414D43
VERSION = 1
MSG_MAX = 112          # CMAC_PIL_MSG_MAX of tests/target/cmac_pil_main.c
RECORD = struct.Struct(f"<16sI{MSG_MAX}s")


def pack_cases(cases) -> bytes:
    out = [struct.pack("<4I", IN_MAGIC, VERSION, len(cases), RECORD.size)]
    for key, msg in cases:
        if len(msg) > MSG_MAX:
            raise ValueError(f"message of {len(msg)} bytes > {MSG_MAX}")
        out.append(RECORD.pack(key, len(msg), msg.ljust(MSG_MAX, b"\0")))
    return b"".join(out)


def read_macs(path) -> list[bytes]:
    data = Path(path).read_bytes()
    magic, count = struct.unpack_from("<2I", data, 0)
    if magic != OUT_MAGIC or len(data) != 8 + 16 * count:
        raise ValueError(f"{path}: not a CMAC output file of {count} MACs")
    return [data[8 + 16 * i:24 + 16 * i] for i in range(count)]


def parse_costs(console: str) -> dict[str, dict]:
    """`cost NAME CALLS SYSTICK` lines -> NAME: calls, systick, instructions per call."""
    costs = {}
    for ln in console.splitlines():
        parts = ln.split()
        if len(parts) == 4 and parts[0] == "cost":
            calls, systick = int(parts[2]), int(parts[3])
            costs[parts[1]] = {"calls": calls, "systick": systick,
                               "instr_per_call": round(SYSTICK_INSTR * systick / calls, 1)}
    return costs


# Callee and the harness function that calls it once in `once` mode.
EXACT = {"init": ("cmac_init", "measured_init"), "mac_8_bytes": ("cmac_compute", "measured_mac"),
         "verify_8_bytes_24_bits": ("cmac_verify", "measured_verify"),
         "secoc_protect_frame": ("secoc_protect", "measured_protect"),
         "secoc_verify_frame": ("secoc_verify", "measured_secoc_verify")}


def exact_counts(args, in_path) -> dict[str, int]:
    """Instructions of one call of each EXACT callee, from an instruction trace of `once`."""
    syms = symbols(args.nm, args.elf)
    trace = os.path.join(args.out, "once.trace")
    qemu(args, args.elf, ["once", in_path], ["-singlestep", "-d", "exec,nochain", "-D", trace],
         os.path.join(args.out, "once.log"))
    out = {}
    for name, (callee, caller_prefix) in EXACT.items():
        caller = next(v for k, v in syms.items() if k.startswith(caller_prefix))
        lo = caller[0] & ~1
        counts = count_trace(trace, syms[callee][0] & ~1, lo, lo + caller[1])
        if len(counts) != 1:
            raise RuntimeError(f"{callee}: {len(counts)} counted calls in the trace, expected 1")
        out[name] = counts[0]
    os.remove(trace)
    return out


def first_differences(cases, target, host, limit=3):
    bad = []
    for i, (key, msg) in enumerate(cases):
        ref = cmac_cases.reference_mac(key, msg)
        if target[i] != ref or host[i] != ref:
            bad.append({"case": i, "key": key.hex(), "msg": msg.hex(), "reference": ref.hex(),
                        "target": target[i].hex(), "host": host[i].hex()})
    return len(bad), bad[:limit]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elf", required=True, help="CMAC check image (build/cortexm/cmac_pil.elf)")
    ap.add_argument("--tool", required=True, help="build/host/cmac_tool")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--qemu", default="qemu-system-arm")
    ap.add_argument("--nm", default="arm-none-eabi-nm")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    cases = cmac_cases.cases()
    in_path = os.path.join(args.out, "cases.bin")
    tgt_path = os.path.join(args.out, "target.bin")
    with open(in_path, "wb") as f:
        f.write(pack_cases(cases))
    try:
        log = os.path.join(args.out, "qemu.log")
        qemu(args, args.elf, ["mac", in_path, tgt_path], ["-icount", "shift=0"], log)
        console = Path(log).read_text(encoding="utf-8", errors="replace")  # the console is on qemu's stderr
        target = read_macs(tgt_path)
        r = subprocess.run([args.tool], input="".join(cmac_cases.tool_line(k, m) + "\n" for k, m in cases),
                           capture_output=True, text=True, timeout=120)
        if r.returncode != 0:
            raise RuntimeError(f"{args.tool}: exit {r.returncode}: {r.stdout[-300:]}{r.stderr[-300:]}")
        host = [bytes.fromhex(h) for h in r.stdout.split()]
        exact = exact_counts(args, in_path)
    except (RuntimeError, ValueError, OSError, StopIteration, KeyError, subprocess.TimeoutExpired) as e:
        print(f"cmac-pil: error: {e}", file=sys.stderr)
        return 2
    if len(target) != len(cases) or len(host) != len(cases):
        print(f"cmac-pil: error: {len(cases)} cases, {len(target)} target and {len(host)} host MACs",
              file=sys.stderr)
        return 2
    n_bad, bad = first_differences(cases, target, host)
    costs = parse_costs(console)
    for name, n in exact.items():
        costs.setdefault(name, {})["exact_instr"] = n
    summary = {"cases": len(cases), "seed": cmac_cases.SEED, "max_len": cmac_cases.MAX_LEN,
               "differ": n_bad, "first_differences": bad, "costs": costs,
               "identical": n_bad == 0}
    write_atomic(Path(args.out) / "results.json", json.dumps(summary, indent=1, sort_keys=True) + "\n")
    cost_txt = ", ".join(f"{k} {v.get('exact_instr')} instructions exact"
                         + (f" ({v['instr_per_call']} in the loop)" if v.get("instr_per_call") is not None else "")
                         for k, v in sorted(costs.items()))
    print(f"cmac-pil: {len(cases) - n_bad} of {len(cases)} target MACs equal to host and Python cryptography; "
          f"per call: {cost_txt}")
    return 0 if n_bad == 0 else 1
