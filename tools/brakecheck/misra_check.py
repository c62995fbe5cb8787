"""MISRA C:2012 check (cppcheck + its misra addon) with a list of deviations.

  tools/misra_check.py --build build --deviations tools/misra_deviations.txt [SOURCES...]

Two cppcheck runs: the VCU/PIL images (firmware/ with the application loop
firmware/app/, the generated calibrations, hal/cortexm/, the PIL harness
tests/target/pil_main.c) on the 32-bit platform of the Cortex-M4, and hal/linux/ on
unix64; cppcheck's own warning and portability checks are on too. Every
finding is matched against the deviations file (cppcheck suppression syntax,
`ID:FILE-GLOB` a line, `#` comments; each entry is justified in
docs/MISRA.md); a finding no entry covers fails the check. Writes
BUILD/misra/findings.txt and BUILD/misra/summary.json; exit 1 on an
unjustified finding, 2 on usage or tool errors.
"""
import argparse
import collections
import fnmatch
import glob
import json
import os
import subprocess
import sys

TEMPLATE = "{file}\t{line}\t{column}\t{severity}\t{id}\t{message}"
IMAGE_INC = ["-Ifirmware", "-Ihal", "-Itables/generated", "-Ihal/cortexm"]
LINUX_INC = ["-Ifirmware", "-Ihal", "-Itables/generated", "-Ihal/linux", "-Ihost_sim", "-Ihost_sim/lcm",
             "-Ihost_sim/vcan"]


def fail(msg):
    print(f"misra_check.py: {msg}", file=sys.stderr)
    sys.exit(2)


def default_sources():
    """The C files of the VCU and PIL images (the Makefile's FW_SRCS and GEN_CALIB_SRCS, the
    application loop firmware/app/, the PIL harness tests/target/pil_main.c with pil_io.c) and both HALs."""
    gen = [p for p in glob.glob("tables/generated/calib_*.c") if not p.endswith("calib_fields.c")]
    return (sorted(glob.glob("firmware/*.c")) + sorted(glob.glob("firmware/app/*.c")) + sorted(gen) +
            sorted(glob.glob("hal/linux/*.c")) + sorted(glob.glob("hal/cortexm/*.c")) + ["tests/target/pil_io.c", "tests/target/pil_main.c"])


def read_deviations(path):
    entries = []
    with open(path, encoding="utf-8") as f:
        for lineno, raw in enumerate(f, 1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            if line.count(":") != 1:
                fail(f"{path}:{lineno}: expected ID:FILE-GLOB, got '{line}'")
            rule, glob = line.split(":")
            entries.append({"id": rule, "glob": glob, "line": lineno, "count": 0})
    return entries


def run_cppcheck(build, tag, platform, inc, srcs):
    cache = os.path.join(build, "misra", "cache-" + tag)
    os.makedirs(cache, exist_ok=True)
    cmd = ["cppcheck", "--addon=misra", "--std=c11", f"--platform={platform}", "--enable=warning,portability",
           "--inline-suppr", "--error-exitcode=0", "-q", f"--cppcheck-build-dir={cache}", f"--template={TEMPLATE}",
           *inc, *srcs]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"cppcheck ({tag}) exit {r.returncode}: {(r.stderr or r.stdout).strip()[-400:]}")
    findings = []
    for line in (r.stderr + r.stdout).splitlines():
        parts = line.split("\t")
        if len(parts) != 6:
            if line.strip():
                fail(f"cppcheck ({tag}): unexpected output line: {line[:200]}")
            continue
        file, lineno, col, sev, fid, msg = parts
        findings.append({"file": os.path.relpath(file), "line": int(lineno), "column": int(col), "severity": sev,
                         "id": fid, "message": msg})
    return findings


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sources", nargs="*",
                    help="C files (default: firmware/*.c, firmware/app/*.c, the generated calib_<vehicle>.c linked "
                         "into the image, hal/linux/*.c, hal/cortexm/*.c, tests/target/pil_main.c)")
    ap.add_argument("--build", default="build", help="build folder (LCM headers, cache, report)")
    ap.add_argument("--deviations", required=True, help="deviation list (cppcheck suppression syntax)")
    args = ap.parse_args()
    if not os.path.exists(args.deviations):
        fail(f"--deviations: {args.deviations}: no such file")
    deviations = read_deviations(args.deviations)
    if not args.sources:
        args.sources = default_sources()
    missing = [s for s in args.sources if not os.path.exists(s)]
    if missing:
        fail(f"no such source: {', '.join(missing)}")
    linux = [s for s in args.sources if s.startswith("hal/linux/")]
    image = [s for s in args.sources if s not in linux]
    findings = []
    if image:
        findings += run_cppcheck(args.build, "image", "unix32", IMAGE_INC, image)
    if linux:
        found = run_cppcheck(args.build, "linux", "unix64", LINUX_INC + [f"-I{args.build}/lcm/gen"], linux)
        # the image run owns the findings in firmware/ and hal/ headers (unused macros seen from hal/linux alone)
        findings += [f for f in found if f["file"].startswith("hal/linux/")]
    findings.sort(key=lambda f: (f["file"], f["line"], f["id"]))

    unjustified = []
    for fd in findings:
        for d in deviations:
            if d["id"] == fd["id"] and fnmatch.fnmatch(fd["file"], d["glob"]):
                d["count"] += 1
                fd["deviation"] = f"{d['id']}:{d['glob']}"
                break
        else:
            unjustified.append(fd)

    out = os.path.join(args.build, "misra")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "findings.txt"), "w", encoding="utf-8") as f:
        for fd in findings:
            f.write(f"{fd['file']}:{fd['line']}:{fd['column']}: {fd['id']}: {fd['message']}"
                    f" [{fd.get('deviation', 'UNJUSTIFIED')}]\n")
    by_rule = collections.Counter(fd["id"] for fd in findings)
    summary = {"sources": len(args.sources), "findings": len(findings), "deviated": len(findings) - len(unjustified),
               "unjustified": unjustified, "by_rule": dict(sorted(by_rule.items())),
               "deviations": [{"entry": f"{d['id']}:{d['glob']}", "findings": d["count"]} for d in deviations]}
    tmp = os.path.join(out, "summary.json.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")
    os.replace(tmp, os.path.join(out, "summary.json"))

    unused = [d for d in deviations if d["count"] == 0]
    for d in unused:
        print(f"misra: note: deviation {d['id']}:{d['glob']} ({args.deviations}:{d['line']}) matches nothing now")
    for fd in unjustified:
        print(f"misra: UNJUSTIFIED {fd['file']}:{fd['line']}: {fd['id']}: {fd['message']}")
    print(f"misra: {len(args.sources)} files, {len(findings)} findings, {summary['deviated']} under documented "
          f"deviations, {len(unjustified)} unjustified; {out}/findings.txt")
    return 0 if not unjustified else 1


if __name__ == "__main__":
    sys.exit(main())
