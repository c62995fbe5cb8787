"""Processor-in-the-loop: host build against the Cortex-M4 image under qemu, bitwise, every tick.

For every strategy the firmware defines (CALIB_STRATEGY_* in firmware/brake_calib.h) and every
case (Table 4 of Ma & Sun: z 0.10, 0.35, 0.75 from 80 km/h with the launch; a full UDDS), it
1. records the SIL run's controller inputs, calibration and host outputs (build/host/pil_record);
2. runs the PIL image on qemu mps2-an386 (`run`, under -icount shift=0 so SysTick counts
   instructions: one count per 40 at the board's 25 MHz) and compares the outputs with the host's,
   word by word; a difference fails with its first tick and field;
3. replays the PIL_WORST_MAX costliest ticks of the run (state before the step restored) under
   `-singlestep -d exec,nochain` and counts the instructions from the entry of brake_ctrl_step to
   the return into its caller: the exact instruction count of those ticks; their outputs must
   equal the host's at the same ticks.
Writes OUT/results.json and prints one line per case; exit 1 on any mismatch or error. A strategy
the SIL rejects as unknown (defined in the firmware, not yet wired into the SIL) is reported as
skipped: there is no host reference to compare with.
"""
import argparse
import json
import os
import re
import struct
import subprocess
import sys
import time

from brakeutil import paths

ROOT = str(paths.ROOT)
TABLE4 = [("z010", "0.10"), ("z035", "0.35"), ("z075", "0.75")]
SYSTICK_INSTR = 40  # mps2-an386 SysTick at 25 MHz, -icount shift=0: 1 ns per instruction
QEMU_TIMEOUT_S = 600


def strategies(header):
    """Strategy names and ids, from the CALIB_STRATEGY_* defines of brake_calib.h."""
    text = open(header, encoding="utf-8").read()
    found = re.findall(r"^#define\s+CALIB_STRATEGY_([A-Z0-9_]+)\s+(\d+)u?\b", text, re.M)
    return [(name.lower(), int(val)) for name, val in found]


def out_fields(header):
    """Output field names in file order, from PIL_OUT_FIELDS of pil_format.h."""
    text = open(header, encoding="utf-8").read()
    block = re.search(r"#define PIL_OUT_FIELDS\(X\)(.*?)\n\n", text, re.S).group(1)
    return re.findall(r"X\(([\w\[\]]+)\)", block)


def read_outputs(path, nfields):
    with open(path, "rb") as f:
        data = f.read()
    magic, version, words, ticks = struct.unpack_from("<4I", data, 0)
    if magic != 0x554F5042 or version != 1 or words != nfields:
        raise ValueError(f"{path}: not a PIL outputs file with {nfields} words per tick")
    body = data[16:]
    if len(body) != ticks * words * 4:
        raise ValueError(f"{path}: {len(body)} bytes for {ticks} ticks")
    return ticks, body


def first_difference(host, target, nfields, fields):
    """None if identical, else (tick, field, host value, target value)."""
    if host == target:
        return None
    n = min(len(host), len(target))
    i = next(k for k in range(0, n, 4) if host[k:k + 4] != target[k:k + 4]) if host[:n] != target[:n] else n
    word = i // 4
    tick, field = divmod(word, nfields)
    if i >= n:
        return (tick, "(record count)", len(host) // (4 * nfields), len(target) // (4 * nfields))
    hv = struct.unpack_from("<i", host, i)[0]
    tv = struct.unpack_from("<i", target, i)[0]
    return (tick, fields[field], hv, tv)


def symbols(nm, elf):
    """name -> (address, size) of the function symbols."""
    out = subprocess.run([nm, "-S", elf], capture_output=True, text=True, check=True).stdout
    syms = {}
    for ln in out.splitlines():
        parts = ln.split()
        if len(parts) == 4 and parts[2] in "tTwW":
            syms[parts[3]] = (int(parts[0], 16), int(parts[1], 16))
    return syms


def count_trace(trace_path, step_addr, caller_lo, caller_hi):
    """Instructions per call of brake_ctrl_step: from its entry to the return into the caller."""
    counts = []
    n = None
    pat = re.compile(r"^Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/")
    with open(trace_path, encoding="ascii", errors="replace") as f:
        for ln in f:
            m = pat.match(ln)
            if not m:
                continue
            pc = int(m.group(1), 16)
            if n is None:
                if pc == step_addr:
                    n = 1
            elif caller_lo <= pc < caller_hi:
                counts.append(n)
                n = None
            else:
                n += 1
    return counts


def read_worst(path):
    with open(path, "rb") as f:
        data = f.read()
    magic, version, n, rec = struct.unpack_from("<4I", data, 0)
    if magic != 0x53575042:
        raise ValueError(f"{path}: not a worst-tick file")
    return [struct.unpack_from("<2I", data, 16 + i * rec) for i in range(n)]


def qemu(args, elf, sh_args, extra, log):
    cmd = [args.qemu, "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
           "-semihosting-config", "enable=on,target=native," + ",".join("arg=" + a for a in sh_args),
           *extra, "-kernel", elf]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=QEMU_TIMEOUT_S)
    with open(log, "w", encoding="utf-8") as f:
        f.write(" ".join(cmd) + "\n" + r.stdout + r.stderr)
    if r.returncode != 0:
        raise RuntimeError(f"qemu exit {r.returncode}: {(r.stdout + r.stderr).strip()[:300]} (see {log})")
    return r.stdout.strip()


def run_case(args, name, strategy, sid, scenario, fields, syms):
    d = os.path.join(args.out, strategy)
    os.makedirs(d, exist_ok=True)
    base = os.path.join(d, name)
    label = f"{name}/{strategy}"
    rec = [args.recorder, "--vehicle", args.vehicle, "--strategy", strategy, "--strategy-id", str(sid),
           "--label", label, "--inputs", base + ".in", "--outputs", base + ".host", *scenario]
    r = subprocess.run(rec, capture_output=True, text=True)
    if r.returncode == 2 and "--strategy: unknown strategy" in r.stderr:
        # Defined in the firmware but not runnable by the SIL yet: no host reference to compare.
        return {"case": name, "strategy": strategy, "skipped": r.stderr.strip()}
    if r.returncode != 0:
        raise RuntimeError(f"recorder: {(r.stdout + r.stderr).strip()}")
    t0 = time.monotonic()
    qemu(args, args.elf, ["run", base + ".in", base + ".tgt", base + ".worst"], ["-icount", "shift=0"],
         base + ".run.log")
    run_s = time.monotonic() - t0
    nf = len(fields)
    ticks_h, host = read_outputs(base + ".host", nf)
    ticks_t, tgt = read_outputs(base + ".tgt", nf)
    diff = first_difference(host, tgt, nf, fields)
    worst = read_worst(base + ".worst")
    trace = base + ".trace"
    qemu(args, args.elf, ["replay", base + ".in", base + ".worst", base + ".rep"],
         ["-singlestep", "-d", "exec,nochain", "-D", trace], base + ".replay.log")
    step_addr = syms["brake_ctrl_step"][0] & ~1
    caller = next(v for k, v in syms.items() if k.startswith("measured_step"))
    counts = count_trace(trace, step_addr, caller[0] & ~1, (caller[0] & ~1) + caller[1])
    os.remove(trace)
    _, rep = read_outputs(base + ".rep", nf)
    replay_ok = len(counts) == len(worst)
    for i, (tick, _cost) in enumerate(worst):
        if rep[i * nf * 4:(i + 1) * nf * 4] != host[tick * nf * 4:(tick + 1) * nf * 4]:
            replay_ok = False
    exact = sorted(((c, w[0], w[1]) for c, w in zip(counts, worst)), reverse=True)
    res = {
        "case": name, "strategy": strategy, "ticks": ticks_h, "ticks_target": ticks_t,
        "identical": diff is None,
        "first_difference": None if diff is None else
        {"tick": diff[0], "field": diff[1], "host": diff[2], "target": diff[3]},
        "qemu_run_s": round(run_s, 2),
        "coarse_max_systick": max((w[1] for w in worst), default=0),
        "coarse_max_instr_est": SYSTICK_INSTR * max((w[1] for w in worst), default=0),
        "exact_max_instr": exact[0][0] if exact else None,
        "exact_max_tick": exact[0][1] if exact else None,
        "exact_counted_ticks": len(counts),
        "replay_reproduces_host": replay_ok,
        "exact_vs_coarse": [{"tick": t, "instr": c, "systick": s} for c, t, s in exact],
    }
    for p in (".in", ".host", ".tgt"):
        if not args.keep:
            os.remove(base + p)
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elf", required=True, help="PIL image (build/cortexm/pil.elf)")
    ap.add_argument("--recorder", required=True, help="build/host/pil_record")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--cycle", default=str(paths.CYCLES / "udds.csv"))
    ap.add_argument("--vehicle", default="ma2020")
    ap.add_argument("--qemu", default="qemu-system-arm")
    ap.add_argument("--nm", default="arm-none-eabi-nm")
    ap.add_argument("--keep", action="store_true", help="keep the recorded and output vectors")
    args = ap.parse_args()
    if not os.path.exists(args.cycle):
        print(f"pil: {args.cycle}: drive cycle not found (--cycle)", file=sys.stderr)
        return 2
    fields = out_fields(os.path.join(ROOT, "hal", "cortexm", "pil_format.h"))
    strats = strategies(os.path.join(ROOT, "firmware", "brake_calib.h"))
    syms = symbols(args.nm, args.elf)
    os.makedirs(args.out, exist_ok=True)
    cases = [(f"table4_{n}", ["--brake-z", z, "--v0-kmh", "80", "--launch", "--ramp-s", "0",
                              "--mu", "0.85", "--soc0", "0.40"]) for n, z in TABLE4]
    cases.append(("udds", ["--cycle", args.cycle, "--mu", "0.85", "--soc0", "0.40"]))
    results, failed = [], 0
    for strategy, sid in strats:
        for name, scenario in cases:
            try:
                res = run_case(args, name, strategy, sid, scenario, fields, syms)
            except (RuntimeError, ValueError, subprocess.TimeoutExpired, KeyError, StopIteration) as e:
                res = {"case": name, "strategy": strategy, "identical": False, "error": str(e)}
            results.append(res)
            if "skipped" in res:
                print(f"pil: SKIP {strategy} {name}: {res['skipped']}")
                continue
            ok = res.get("identical") and res.get("replay_reproduces_host")
            failed += 0 if ok else 1
            if "error" in res:
                print(f"pil: FAIL {strategy} {name}: {res['error']}")
            elif not res["identical"]:
                d = res["first_difference"]
                print(f"pil: FAIL {strategy} {name}: first difference at tick {d['tick']} field {d['field']}: "
                      f"host {d['host']}, target {d['target']}")
            else:
                print(f"pil: {'ok  ' if ok else 'FAIL'} {strategy} {name}: {res['ticks']} ticks bitwise identical; "
                      f"worst step {res['exact_max_instr']} instructions (tick {res['exact_max_tick']}, exact), "
                      f"coarse max {res['coarse_max_systick']} SysTick = ~{res['coarse_max_instr_est']}; "
                      f"qemu {res['qemu_run_s']} s"
                      + ("" if res["replay_reproduces_host"] else "; REPLAY DID NOT REPRODUCE THE HOST OUTPUTS"))
    summary = {"strategies": [s for s, _ in strats], "results": results, "failed": failed,
               "worst_step_instr": max((r.get("exact_max_instr") or 0 for r in results), default=0)}
    tmp = os.path.join(args.out, "results.json.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=1, sort_keys=True)
    os.replace(tmp, os.path.join(args.out, "results.json"))
    ran = [r for r in results if "skipped" not in r]
    print(f"pil: {len(ran) - failed} of {len(ran)} runs identical at every tick ({len(results) - len(ran)} skipped); "
          f"worst controller step {summary['worst_step_instr']} instructions")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
