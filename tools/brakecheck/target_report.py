"""Budgets of the Cortex-M4 VCU image: flash, static RAM, worst-case stack, no float helpers,
worst-case instructions per controller step (from the PIL results).

Worst-case stack: every function's frame comes from GCC's -fstack-usage (.su files of the
objects built for the image; a "dynamic" or "bounded" entry is an error), or, for library code
without .su (libgcc, newlib), from its prologue in the disassembly (push/stmdb register count x 4
plus `sub sp, #N`, summed over the whole function: an upper bound). Call edges come from the disassembly of the linked image (`bl` and tail-call
branches to a function's first address), so inlining and --gc-sections are already applied.
The worst path is the deepest chain from the reset handler, plus each enabled interrupt's own
deepest chain and its 32-byte exception frame (soft-float: no FP context), since the CAN receive
interrupt may preempt SysTick and both may preempt the loop. Limits: indirect calls (`blx rN`)
cannot be followed and are reported; recursion is reported as an error; alloca/VLAs are errors
through the "dynamic" marks.
"""
import argparse
import json
import os
import re
import subprocess
import sys

KIB = 1024
EXC_FRAME = 32  # r0-r3, r12, lr, pc, xPSR
ROOT_RESET = "startup_reset"
ISRS = ["startup_isr_systick", "startup_isr_can1_rx0"]
FLOAT_HELPER = re.compile(r"^__aeabi_[fd]|^__(add|sub|mul|div|neg|cmp|eq|ne|lt|le|gt|ge|un)[sd]f[23]$|"
                          r"^__(float|fix|extend|trunc)\w*[sd]f")


def run(cmd):
    return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout


def sections(readelf, elf):
    out = run([readelf, "-S", "-W", elf])
    sec = {}
    for m in re.finditer(r"\]\s+(\.\S+)\s+(\w+)\s+([0-9a-f]+)\s+[0-9a-f]+\s+([0-9a-f]+)", out):
        sec[m.group(1)] = (m.group(2), int(m.group(3), 16), int(m.group(4), 16))
    return sec


def su_frames(su_files):
    frames, bad = {}, []
    for path in su_files:
        for ln in open(path, encoding="utf-8"):
            parts = ln.rstrip("\n").split("\t")
            if len(parts) != 3:
                continue
            name = parts[0].rsplit(":", 1)[-1]
            size, kind = int(parts[1]), parts[2]
            if kind != "static":
                bad.append(f"{parts[0]}: {kind} stack")
            frames[name] = max(frames.get(name, 0), size)
    return frames, bad


def disassembly(objdump, elf):
    """functions: name -> {"calls": set, "indirect": bool, "prologue": bytes}."""
    funcs, cur = {}, None
    addr_name = {}
    text = run([objdump, "-d", "--no-show-raw-insn", elf])
    for ln in text.splitlines():
        m = re.match(r"^([0-9a-f]+) <([^>]+)>:$", ln)
        if m:
            cur = m.group(2)
            addr_name[int(m.group(1), 16)] = cur
            funcs[cur] = {"calls": set(), "indirect": False, "prologue": 0, "insns": 0}
            continue
        if cur is None or not ln.startswith(" "):
            continue
        parts = ln.split("\t")
        if len(parts) < 2:
            continue
        op = parts[1].strip()
        arg = parts[2].strip() if len(parts) > 2 else ""
        f = funcs[cur]
        f["insns"] += 1
        # Every stack push of the function, summed: an upper bound of its frame (used without .su).
        if op in ("push", "push.w", "stmdb", "stmdb.w") and ("sp!" in arg or op.startswith("push")):
            regs = re.search(r"\{([^}]*)\}", arg).group(1)
            n = 0
            for r in regs.split(","):
                r = r.strip()
                if "-" in r:
                    a, b = (int(x.strip()[1:]) for x in r.split("-"))
                    n += b - a + 1
                elif r:
                    n += 1
            f["prologue"] += 4 * n
        m2 = re.match(r"sp, (?:sp, )?#(\d+)", arg)
        if op in ("sub", "sub.w", "subw") and m2:
            f["prologue"] += int(m2.group(1))
        if op in ("blx",) and not re.search(r"<", arg):
            f["indirect"] = True
        m3 = re.search(r"<([^>+]+)>$", arg)
        if m3 and (op.startswith("bl") or re.match(r"^b(eq|ne|cs|cc|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?(\.w|\.n)?$", op)):
            target = m3.group(1)
            if target != cur:
                f["calls"].add(target)
    return funcs


def worst_path(funcs, frames, root):
    memo, errors = {}, []

    def frame(name):
        if name in frames:
            return frames[name]
        return funcs.get(name, {}).get("prologue", 0)

    def walk(name, stack):
        if name in memo:
            return memo[name]
        if name in stack:
            errors.append("recursion: " + " -> ".join(stack + [name]))
            return (0, [name])
        best = (0, [])
        for c in sorted(funcs.get(name, {}).get("calls", ())):
            d = walk(c, stack + [name])
            if d[0] > best[0]:
                best = d
        memo[name] = (frame(name) + best[0], [name] + best[1])
        return memo[name]

    return walk(root, []), errors


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elf", required=True)
    ap.add_argument("--pil-elf", help="PIL image: checked for float helpers too")
    ap.add_argument("--su", nargs="+", required=True, help="the .su files of the image's objects")
    ap.add_argument("--pil-results", help="results.json of tools/pil.py (instruction budget)")
    ap.add_argument("--prefix", default="arm-none-eabi-")
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument("--flash-max", type=int, default=64 * KIB)
    ap.add_argument("--ram-max", type=int, default=16 * KIB)
    ap.add_argument("--stack-max", type=int, default=2 * KIB)
    ap.add_argument("--instr-max", type=int, default=20000)
    args = ap.parse_args()
    p = args.prefix
    sec = sections(p + "readelf", args.elf)
    # The calibration sector (.calib, hal/cortexm/stm32f405.ld) counts too: code and calibration together.
    flash = sum(sec[s][2] for s in (".isr_vector", ".text", ".ARM.exidx", ".rodata", ".data", ".calib") if s in sec)
    ram_data = sum(sec[s][2] for s in (".data", ".bss") if s in sec)
    stack_res = sec.get(".stack", ("", 0, 0))[2]
    ram = ram_data + stack_res
    frames, su_bad = su_frames(args.su)
    funcs = disassembly(p + "objdump", args.elf)
    (main_depth, main_chain), errs = worst_path(funcs, frames, ROOT_RESET)
    isr = []
    for name in ISRS:
        if name in funcs:
            (d, chain), e = worst_path(funcs, frames, name)
            errs += e
            isr.append((name, d + EXC_FRAME, chain))
    stack = main_depth + sum(d for _, d, _ in isr)
    (step_depth, step_chain), e = worst_path(funcs, frames, "brake_ctrl_step")
    errs += e
    no_su = sorted(n for n in funcs if n not in frames and funcs[n]["insns"] > 0 and
                   (n in main_chain or any(n in c for _, _, c in isr)))
    indirect = sorted(n for n in funcs if funcs[n]["indirect"])
    float_syms = {}
    for elf in [args.elf] + ([args.pil_elf] if args.pil_elf else []):
        names = run([p + "nm", elf]).split()
        float_syms[os.path.basename(elf)] = sorted({s for s in names if FLOAT_HELPER.match(s)})
    instr = None
    if args.pil_results and os.path.exists(args.pil_results):
        with open(args.pil_results, encoding="utf-8") as f:
            instr = json.load(f).get("worst_step_instr")
    checks = [
        ("flash", flash, args.flash_max, flash <= args.flash_max),
        ("static RAM (data + bss + stack reservation)", ram, args.ram_max, ram <= args.ram_max),
        ("worst-case stack", stack, args.stack_max, stack <= args.stack_max and not errs and not su_bad),
        ("float helper symbols", sum(len(v) for v in float_syms.values()), 0,
         all(not v for v in float_syms.values())),
        ("instructions per controller step (worst, qemu)", instr, args.instr_max,
         instr is not None and 0 < instr <= args.instr_max),
    ]
    print(f"target-report: {args.elf}")
    print(f"  flash  {flash:6d} B  (vectors {sec.get('.isr_vector', (0, 0, 0))[2]}, text+rodata "
          f"{sec.get('.text', (0, 0, 0))[2]}, exidx {sec.get('.ARM.exidx', (0, 0, 0))[2]}, "
          f"data {sec.get('.data', (0, 0, 0))[2]}, calibration sector {sec.get('.calib', (0, 0, 0))[2]})")
    print(f"  RAM    {ram:6d} B  (data+bss {ram_data}, stack reservation {stack_res})")
    print(f"  stack  {stack:6d} B worst case: loop {main_depth} ({' > '.join(main_chain)})")
    for name, d, chain in isr:
        print(f"         + {name} {d} incl. {EXC_FRAME} B exception frame ({' > '.join(chain)})")
    print(f"         brake_ctrl_step alone: {step_depth} B ({' > '.join(step_chain)})")
    if no_su:
        print(f"         frames from prologues (no .su): {', '.join(no_su)}")
    if indirect:
        print(f"         indirect calls not followed in: {', '.join(indirect)}")
    for e in errs + su_bad:
        print(f"  ERROR  {e}")
    for elf, syms in float_syms.items():
        print(f"  float helpers in {elf}: {', '.join(syms) if syms else 'none'}")
    print(f"  worst instructions per brake_ctrl_step: {instr if instr is not None else 'not measured (run make pil)'}")
    for name, val, lim, ok in checks:
        print(f"  [{'ok  ' if ok else 'FAIL'}] {name}: {val} (limit {lim})")
    if args.json:
        doc = {"flash_B": flash, "ram_B": ram, "ram_data_bss_B": ram_data, "stack_reserved_B": stack_res,
               "stack_worst_B": stack, "stack_loop_B": main_depth, "stack_step_B": step_depth,
               "stack_chain": main_chain, "isr_stack": {n: d for n, d, _ in isr}, "errors": errs + su_bad,
               "float_helpers": float_syms, "worst_step_instr": instr,
               "checks": [{"name": n, "value": v, "limit": lim, "ok": ok} for n, v, lim, ok in checks]}
        with open(args.json + ".tmp", "w", encoding="utf-8") as f:
            json.dump(doc, f, indent=1, sort_keys=True)
        os.replace(args.json + ".tmp", args.json)
    return 0 if all(ok for *_, ok in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
