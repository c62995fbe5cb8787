"""SocketCAN link check inside a real Linux kernel: boots one virtme-ng / qemu VM with vcan.

This machine's kernel has no AF_CAN, so the host side boots the installed Debian kernel under
`vng --disable-kvm` (with KVM the guest hangs here) with the host file system read-only and OUT
writable, creates vcan0 and runs this script again inside (`--guest`). In the guest:
1. equivalence: every scenario of tests/sim/test_links.py (CASES) with brake_ctrl_step called
   directly and over `sil --link vcan` (plant gateway <-> build/host/brake_ecu on vcan0, lockstep)
   must give a byte-identical trace CSV and summary JSON;
2. outside clients: during the first scenario's vcan run, `candump -L vcan0` (can-utils) and a
   python-can socketcan reader listen; both must see every ECU message of dbc/brake.dbc once per
   tick, decode it with cantools, find a good CRC-8 and alive counter on protected frames and
   agree with each other frame for frame (their recordings are judged on the host after the VM);
3. faults over vcan: the injected-fault cases of tests/sim/link_fault_cases.py (the table
   tests/sim/test_link_faults.py runs over LCM) over `sil --link vcan`: same expected ECU
   counts and hydraulic take-over checks; and the plant (sil, --timing realtime) killed
   mid-brake, judged from the ECU's own record.
Results go to OUT/results.json; the host prints one line per check (one clear line per failure)
and exits 1 on any failure or when the VM did not produce results.
With --bench the guest runs the link bench instead (tools/link_bench.py): lockstep ticks per
second over vcan and real-time latency and deadline misses, RUNS repeats, into OUT/bench.json.
"""
import argparse
import csv
import glob
import importlib.util
import io
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time

from brakeutil import paths

ROOT = str(paths.ROOT)
ENTRY = str(paths.tool("vcan_vm.py"))  # the guest and the reader run the command again
SIL = os.path.join(ROOT, "build", "host", "sil")
DBC = os.path.join(ROOT, "dbc", "brake.dbc")
CAN_IF = "vcan0"
ECU_SENDER = "VCU"
SO_RCVBUFFORCE = 33             # <asm-generic/socket.h>; Python's socket module does not name it
SYNC_IDS = {0x7F0, 0x7F1}       # lockstep sync frames (hal/host_link.h), not in the DBC
VM_TIMEOUT_S = 900
RUN_TIMEOUT_S = 600
# Before a run the guest sends frames with this identifier until both readers have logged one:
# a reader that sees it is receiving, so no frame of the run can come before it binds (a fixed
# wait is not enough when the emulated guest is slow to start Python).
START_ID = 0x7FD
READER_READY_S = 300.0
# The TCG-emulated guest's readers run slower than the lockstep pair: without a receive buffer
# for the whole run their sockets drop frames. 128 MiB holds ~100 000 CAN frames.
READER_RCVBUF_BYTES = 128 << 20
# After a run the guest sends one frame with this identifier (neither in the DBC nor a sync frame):
# a socket has received every earlier frame once it sees it, so the readers stop on it instead of
# on a quiet spell, which the emulated guest's scheduling makes unreliable.
END_ID = 0x7FE
READER_END_S = 600.0


def load_module(name):
    spec = importlib.util.spec_from_file_location(name, os.path.join(ROOT, "tests", "sim", f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def load_cases():
    """The scenarios of tests/sim/test_links.py, so both checks run the same list."""
    return load_module("test_links").CASES


def crc8_j1850(frame_id: int, payload: bytes) -> int:
    """CRC-8 SAE J1850 as the DBC comment defines it: over the 11-bit ID (2 bytes LE), then bytes 1..7."""
    crc = 0xFF
    for b in bytes([frame_id & 0xFF, (frame_id >> 8) & 0xFF]) + payload[1:8]:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


# ---------------------------------------------------------------- guest side

def reader_main(out_path, ready_path):
    """python-can socketcan reader: every frame on CAN_IF as a JSON line until SIGTERM."""
    import can
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    with can.Bus(interface="socketcan", channel=CAN_IF) as bus, open(out_path, "w", encoding="utf-8") as f:
        bus.socket.setsockopt(socket.SOL_SOCKET, SO_RCVBUFFORCE, READER_RCVBUF_BYTES)
        while True:
            msg = bus.recv(timeout=0.2)
            if msg is None:
                if stop:
                    break       # asked to stop and the socket's backlog is drained
                continue
            if msg.arbitration_id == START_ID:
                if not os.path.exists(ready_path):
                    with open(ready_path, "w", encoding="utf-8") as r:
                        r.write("ready\n")
                continue        # the harness's probe, not a frame of the run
            if msg.arbitration_id == END_ID:
                break           # every frame of the run came before it
            f.write(json.dumps({"id": msg.arbitration_id, "data": msg.data.hex()}) + "\n")
    return 0


def parse_candump(path):
    frames = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            parts = line.split()
            if len(parts) == 3 and "#" in parts[2]:
                can_id, data = parts[2].split("#", 1)
                if int(can_id, 16) != START_ID:
                    frames.append({"id": int(can_id, 16), "data": data.lower()})
    return frames


TICK_MS = 5  # the controller tick (calib tick_us 5000) and every message's cycle time but VCU_CALIB_ID's


def check_frames(tool, frames, db, ticks):
    """Checks of one outside client's frames: (name, ok, detail) tuples."""
    import cantools  # noqa: F401  (db is a cantools database)
    from brakeutil.secoc import PAYLOAD_BYTES
    from brakeutil.secoc_keys import is_secured
    ecu_msgs = {m.frame_id: m for m in db.messages if ECU_SENDER in m.senders and is_secured(m)}   # not SECOC_SYNC_*
    by_id = {i: [] for i in ecu_msgs}
    for fr in frames:
        if fr["id"] in by_id:
            by_id[fr["id"]].append(bytes.fromhex(fr["data"]))
    res = []
    counts = {ecu_msgs[i].name: len(v) for i, v in by_id.items()}
    # Once per tick, or once per its cycle time (VCU_CALIB_ID: 1 s), the first at the first tick.
    every = {ecu_msgs[i].name: max(1, (ecu_msgs[i].cycle_time or TICK_MS) // TICK_MS) for i in ecu_msgs}
    want = {n: -(-ticks // every[n]) for n in counts}
    bad_count = {n: c for n, c in counts.items() if c != want[n]}
    res.append((f"{tool} sees every ECU message once per tick or per its cycle time ({len(ecu_msgs)} messages, "
                f"{ticks} ticks)", not bad_count, f"counts {bad_count}" if bad_count else ""))
    errors = []
    decoded = 0
    nonzero_hyd = False
    for i, payloads in by_id.items():
        msg = ecu_msgs[i]
        sig_names = {s.name for s in msg.signals}
        last_alive = None
        for k, p in enumerate(payloads):
            try:
                # an unkeyed run sends the secured messages' 8-byte payload alone
                vals = msg.decode(p, decode_choices=False, scaling=False, allow_truncated=len(p) == PAYLOAD_BYTES)
            except Exception as e:  # cantools raises several types on bad frames
                errors.append(f"{msg.name} frame {k}: decode failed ({e})")
                continue
            decoded += 1
            if "crc8" in sig_names and vals["crc8"] != crc8_j1850(i, p):
                errors.append(f"{msg.name} frame {k}: CRC {vals['crc8']:#04x} != {crc8_j1850(i, p):#04x}")
            if "alive_counter" in sig_names:
                if last_alive is not None and vals["alive_counter"] != (last_alive + 1) % 16:
                    errors.append(f"{msg.name} frame {k}: alive counter {last_alive} -> {vals['alive_counter']}")
                last_alive = vals["alive_counter"]
            if msg.name == "VCU_HYD_REQ" and any(v != 0 for n, v in vals.items()
                                                 if n not in ("crc8", "alive_counter")):
                nonzero_hyd = True
    res.append((f"{tool} frames decode with dbc/brake.dbc, good CRC-8 and alive counters ({decoded} frames)",
                not errors and decoded > 0, "; ".join(errors[:3])))
    res.append((f"{tool} decodes a non-zero hydraulic request while braking", nonzero_hyd, ""))
    return res


def run_sil(args, link, out, tag):
    summary = os.path.join(out, f"{tag}.json")
    trace = os.path.join(out, f"{tag}.csv")
    cmd = [SIL, *args, "--summary-json", summary, "--trace-csv", trace]
    if link:
        cmd += ["--link", link, "--can-if", CAN_IF]
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    dt = time.monotonic() - t0
    if r.returncode != 0:
        return None, None, dt, (r.stderr.strip().splitlines() or [f"exit {r.returncode}"])[-1]
    with open(summary, "rb") as f:
        s = f.read()
    with open(trace, "rb") as f:
        t = f.read()
    return s, t, dt, ""


def client_checks(out, deferred):
    """The outside clients' checks of one run (check_frames for each, and the two against each other),
    from the recordings the guest left in OUT."""
    import cantools
    db = cantools.database.load_file(DBC)
    name, ticks = deferred["clients_of"], deferred["ticks"]
    cd_log, pc_log = os.path.join(out, deferred["candump"]), os.path.join(out, deferred["python_can"])
    results = []
    for tool, frames in (("candump", parse_candump(cd_log)), ("python-can", read_jsonl(pc_log))):
        for cname, ok, det in check_frames(tool, frames, db, ticks):
            results.append({"name": f"outside client {name}: {cname}", "ok": ok, "detail": det})
    a = [(f["id"], f["data"]) for f in parse_candump(cd_log) if f["id"] not in SYNC_IDS | {END_ID}]
    b = [(f["id"], f["data"]) for f in read_jsonl(pc_log) if f["id"] not in SYNC_IDS | {END_ID}]
    results.append({"name": f"outside client {name}: candump and python-can saw the same "
                            f"{len(a)} frames in the same order", "ok": a == b and len(a) > 0,
                    "detail": "" if a == b else f"{len(a)} vs {len(b)} frames"})
    return results


def guest_main(out):
    results = []
    cases = load_cases()
    first = sorted(cases)[0]
    with open("/proc/sys/net/core/rmem_max", "w", encoding="utf-8") as f:
        f.write(f"{READER_RCVBUF_BYTES}\n")
    for name in sorted(cases):
        args = cases[name]
        d_sum, d_trace, _, err = run_sil(args, None, out, f"{name}.direct")
        if err:
            results.append({"name": f"equivalence {name}", "ok": False, "detail": f"direct run: {err}"})
            continue
        readers = []
        if name == first:
            cd_log = os.path.join(out, "candump.log")
            pc_log = os.path.join(out, "python_can.jsonl")
            ready = os.path.join(out, "python_can.ready")
            with open(cd_log, "w", encoding="utf-8") as f:
                readers.append(subprocess.Popen(["candump", "-L", "-r", str(READER_RCVBUF_BYTES), CAN_IF],
                                                stdout=f))
            readers.append(subprocess.Popen([sys.executable, ENTRY, "--reader", pc_log,
                                             "--ready", ready]))
            not_ready = wait_readers(ready, cd_log)
            if not_ready:
                stop_readers(readers, cd_log)
                results.append({"name": f"outside client {name}: readers", "ok": False, "detail": not_ready})
                readers = []
        v_sum, v_trace, dt, err = run_sil(args, "vcan", out, f"{name}.vcan")
        reader_err = stop_readers(readers, cd_log) if readers else ""
        if err:
            results.append({"name": f"equivalence {name}", "ok": False, "detail": f"vcan run: {err}"})
            continue
        ticks = d_trace.count(b"\n") - 1
        same_t = v_trace == d_trace
        same_s = v_sum == d_sum
        detail = "" if same_t and same_s else ("trace CSV differs" if not same_t else "summary JSON differs")
        results.append({"name": f"equivalence {name}: direct vs --link vcan trace CSV and summary JSON "
                                f"byte-identical ({ticks} ticks)",
                        "ok": same_t and same_s and ticks > 100, "detail": detail,
                        "ticks": ticks, "vcan_s": round(dt, 2), "ticks_per_s": round(ticks / dt) if dt else 0})
        if reader_err:
            results.append({"name": f"outside client {name}: readers", "ok": False, "detail": reader_err})
        elif readers:
            # The two clients' recordings are judged on the host once the VM is done (client_checks):
            # decoding ~74 000 frames with cantools takes the emulated guest about 20 s.
            results.append({"clients_of": name, "ticks": ticks, "candump": os.path.basename(cd_log),
                            "python_can": os.path.basename(pc_log)})
    results += fault_checks(out)
    results += auth_checks(out)
    with open(os.path.join(out, "results.json"), "w", encoding="utf-8") as f:
        json.dump({"results": results}, f, indent=1, sort_keys=True)
    return 0


KILL_ATTEMPTS = 3          # realtime runs tried for a kill point in the emulated guest


def fault_checks(out):
    """The fault table of tests/sim/link_fault_cases.py over --link vcan, and the plant killed mid-brake."""
    fc = load_module("link_fault_cases")
    link = ["--link", "vcan", "--can-if", CAN_IF]
    results = []
    fdir = os.path.join(out, "faults")
    os.makedirs(fdir, exist_ok=True)
    try:
        base = fc.run_fault(SIL, link, fdir, None, timeout_s=RUN_TIMEOUT_S)
    except fc.RunError as e:
        return [{"name": "faults over vcan: no-fault run", "ok": False, "detail": str(e)}]
    takeover = dict(fc.TAKEOVER_CASES)
    for fault, want in fc.COUNT_CASES:
        try:
            counts, rows = fc.run_fault(SIL, link, fdir, fault, timeout_s=RUN_TIMEOUT_S)
        except fc.RunError as e:
            results.append({"name": f"fault {fault} over vcan", "ok": False, "detail": str(e)})
            continue
        fails = fc.count_failures(counts, rows, want, base[1])
        results.append({"name": f"fault {fault} over vcan: the ECU counts {want} (crc, counter, dlc, timeouts, "
                                f"unknown ids), run reaches standstill", "ok": not fails, "detail": "; ".join(fails)})
        if fault in takeover:
            fails = fc.takeover_failures(base[1], rows, takeover[fault])
            results.append({"name": f"fault {fault} over vcan: hydraulic take-over within the transient",
                            "ok": not fails, "detail": "; ".join(fails[:3])})
    # The emulated guest cannot hold real time (most of the plant's deadlines are missed, latencies
    # of a few hundred ms): the inverters then apply requests late, the torque monitor sees the
    # delivered torque off its model and rightly takes regen out, so the plant may die with no
    # regen left. The case still checks the timeouts, the held demand and the push-through; the
    # host's LCM case (tests/sim/test_link_faults.py) keeps the >= KILL_MIN_REGEN_N N condition.
    # The kill waits for a step that brakes as asked; when the late plant has made the monitors push
    # through before one came, the run is started again (at most KILL_ATTEMPTS runs; the count is
    # in the figures). The checks after the kill are the host's, unchanged.
    fails, fig = fc.plant_kill(SIL, link, fdir, limit_s=120.0, min_regen_N=0, attempts=KILL_ATTEMPTS)
    results.append({"name": "plant killed mid-brake over vcan (realtime): the ECU keeps stepping, times out and "
                            "counts every message, regen off, hydraulic holds the demand",
                    "ok": not fails, "detail": "; ".join(fails[:3]), "figures": fig})
    return results


AUTH_STOP = ["--brake-z", "0.35", "--v0-kmh", "80"]
AUTH_RX_MESSAGES = 9       # the messages the VCU receives (firmware/can_msgs.h CAN_MSGS_RX_COUNT)
AUTH_ATTACK_S = 2          # the attacks below run from 1 s for 2 s
AUTH_TICK_S = 0.005        # the controller tick (calib tick_us 5000)
AUTH_FORGED = AUTH_RX_MESSAGES * round(AUTH_ATTACK_S / AUTH_TICK_S)  # one forgery per message and tick
AUTH_BIT = 1 << 16         # DIAG_ID_AUTH (firmware/diag.h)


def trace_but_diag(data):
    """The trace's rows without the diag_active column, and the diag_active values."""
    rows = list(csv.DictReader(io.StringIO(data.decode())))
    return [[v for k, v in r.items() if k != "diag_active"] for r in rows], [int(r["diag_active"]) for r in rows]


def auth_checks(out):
    """Authenticated CAN FD frames over vcan (sil --key-file, docs/SECURITY.md): the run stays
    byte-identical to the direct call, and under a forgery and a replay attack of every received
    message the ECU drops and counts every forged frame and the trace does not move but for
    DIAG_ID_AUTH (bit AUTH_BIT of diag_active) reporting the attack."""
    adir = os.path.join(out, "auth")
    os.makedirs(adir, exist_ok=True)
    keys = os.path.join(adir, "vm.keys.toml")
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "secoc_keys.py"), "generate", keys, "--force"],
                       capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    if r.returncode != 0:
        return [{"name": "authenticated vcan: key file", "ok": False, "detail": r.stderr.strip()[-300:]}]
    d_sum, d_trace, _, err = run_sil(AUTH_STOP, None, adir, "direct")
    if err:
        return [{"name": "authenticated vcan: direct run", "ok": False, "detail": err}]
    results = []
    for fault in (None, f"forge-wrongkey@1:{AUTH_ATTACK_S}", f"replay@1:{AUTH_ATTACK_S}"):
        args = [*AUTH_STOP, "--key-file", keys] + (["--link-fault", fault] if fault else [])
        tag = fault.split("@")[0] if fault else "keyed"
        summary, trace = os.path.join(adir, f"{tag}.json"), os.path.join(adir, f"{tag}.csv")
        cmd = [SIL, *args, "--summary-json", summary, "--trace-csv", trace, "--link", "vcan", "--can-if", CAN_IF]
        # An outside client on the bus beside the run: can_monitor (python-can) verifying every frame
        # with the same key file, stopped by SIGINT once the run is over.
        mon_json = os.path.join(adir, f"{tag}.monitor.json")
        mon_lines = os.path.join(adir, f"{tag}.monitor.lines")
        with open(mon_lines, "w", encoding="utf-8") as mon_out:
            mon = subprocess.Popen([sys.executable, os.path.join(ROOT, "tools", "can_monitor.py"), "--interface",
                                    "socketcan", "--channel", CAN_IF, "--key-file", keys, "--hide-sync", "--lines",
                                    "--summary-json", mon_json], stdout=mon_out, stderr=subprocess.PIPE, text=True)
        # Probe frames until the monitor prints one: its socket is open before the run's first frame.
        t_end = time.monotonic() + READER_READY_S
        while time.monotonic() < t_end and mon.poll() is None:
            subprocess.run(["cansend", CAN_IF, f"{START_ID:03X}#"], check=False)
            time.sleep(0.2)
            if os.path.getsize(mon_lines) > 0:
                break
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
        mon.send_signal(signal.SIGINT)
        try:
            mon.wait(timeout=60)
        except subprocess.TimeoutExpired:
            mon.kill()
        mon_auth = None
        if os.path.exists(mon_json):
            with open(mon_json, encoding="utf-8") as f:
                mon_auth = json.load(f).get("auth")
        if p.returncode != 0:
            results.append({"name": f"authenticated vcan {tag}", "ok": False,
                            "detail": (p.stderr.strip().splitlines() or [f"exit {p.returncode}"])[-1]})
            continue
        with open(trace, "rb") as f:
            t = f.read()
        with open(summary, "rb") as f:
            same_s = f.read() == d_sum
        if fault is None:
            same_t = t == d_trace
        else:
            (rows, diag), (base_rows, base_diag) = trace_but_diag(t), trace_but_diag(d_trace)
            same_t = rows == base_rows and not any(d & AUTH_BIT for d in base_diag) and any(d & AUTH_BIT for d in diag)
        want = AUTH_FORGED if fault else 0
        m = re.search(r"brake_ecu: authenticated; frames dropped unauthenticated (\d+)", p.stderr)
        dropped = int(m.group(1)) if m else None
        ok = same_t and (same_s or fault is not None) and dropped == want
        what = ("byte-identical to the direct call" if fault is None else
                "trace identical to the direct call but for DIAG_ID_AUTH reporting the attack")
        results.append({"name": f"authenticated vcan ({tag}): {what}, the ECU dropped {want} frames", "ok": ok,
                        "detail": "" if ok else f"trace same {same_t}, summary same {same_s}, dropped {dropped}"})
        # The monitor saw the genuine frames of both directions verify and only the attack's frames fail,
        # each with the attack's verdict (a replay it reports as stale freshness, a wrong key as a bad MAC).
        # A Python monitor in the emulated guest keeps up with only part of the bus (its socket drops
        # frames it has no time for; 1 300 to 2 900 of them seen, as the guest's load allows), so it is
        # held to what it saw, not to a count: genuine frames verified, more of them than the attack's
        # failures (on the bus the genuine frames outnumber the attack's several times: both sides
        # send every tick of the stop, the attack only AUTH_ATTACK_S of it), and no other verdict.
        kind = "freshness" if tag == "replay" else "mac"
        other = "mac" if kind == "freshness" else "freshness"
        a = mon_auth or {}
        mon_ok = (mon_auth is not None and a.get("ok", 0) > a.get(kind, 0) and a.get("unsecured", -1) == 0 and
                  (a.get(kind, -1) == 0 if not fault else 0 < a.get(kind, 0) <= want) and a.get(other, -1) == 0)
        results.append({"name": f"authenticated vcan ({tag}): can_monitor --key-file on the bus verifies the genuine "
                                f"frames{' and fails only the attack frames, as ' + kind if fault else ''}",
                        "ok": mon_ok, "monitor": a,
                        "detail": "" if mon_ok else f"monitor auth counts {mon_auth} ({mon.stderr.read()[-200:]})"})
    return results


def wait_readers(ready, cd_log):
    """Send START_ID frames until the python-can reader (its ready file) and candump (its log) have
    each received one. Returns "" or what did not come up within READER_READY_S."""
    t_end = time.monotonic() + READER_READY_S
    start_line = f" {START_ID:03X}#"
    while time.monotonic() < t_end:
        subprocess.run(["cansend", CAN_IF, f"{START_ID:03X}#"], check=False)
        time.sleep(0.2)
        with open(cd_log, encoding="utf-8") as f:
            cd_ok = start_line in f.read()
        if cd_ok and os.path.exists(ready):
            return ""
    return f"the readers did not receive a probe frame within {READER_READY_S:g} s"


def stop_readers(readers, cd_log):
    """Send the end frame; the python-can reader stops on it, candump once its log shows it.
    Returns "" or what went wrong (a reader that never saw the end frame is stopped by signal)."""
    subprocess.run(["cansend", CAN_IF, f"{END_ID:03X}#"], check=False)
    t_end = time.monotonic() + READER_END_S
    err = []
    end_line = f" {END_ID:03X}#"
    while time.monotonic() < t_end:
        with open(cd_log, encoding="utf-8") as f:
            if end_line in f.read():
                break
        time.sleep(0.2)
    else:
        err.append(f"candump did not log the end frame within {READER_END_S:g} s")
    for p in readers:
        if p.args[0] == "candump":
            p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=max(t_end - time.monotonic(), 30.0))
        except subprocess.TimeoutExpired:
            err.append(f"{p.args[0]} still running {READER_END_S:g} s after the end frame")
            p.send_signal(signal.SIGTERM)
            p.wait(timeout=30)
    return "; ".join(err)


def read_jsonl(path):
    with open(path, encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]


# ---------------------------------------------------------------- host side

def find_kernel(explicit):
    if explicit:
        return explicit
    kernels = sorted(glob.glob("/boot/vmlinuz-*"))
    return kernels[-1] if kernels else None


GUEST_SITE = "guest_site"
# `import can` loads python-can's MF4 log writer, which imports asammdf when it is installed (the
# venv has it for --trace-mf4); in the emulated guest, reading asammdf and numpy over 9p takes
# ~40 s per Python process (measured with -X importtime). No guest process writes MF4, so the
# guest's Python processes (this script, the python-can reader, can_monitor) run with asammdf
# marked absent: python-can then leaves its MF4 writer out, as on a machine without asammdf.
GUEST_SITECUSTOMIZE = (
    "# Written by tools/brakesim/vcan_vm.py for the emulated guest's Python processes only.\n"
    "import sys\n"
    "sys.modules.setdefault('asammdf', None)\n")


def write_guest_site(out):
    """OUT/guest_site/sitecustomize.py (GUEST_SITECUSTOMIZE); returns the folder, for PYTHONPATH."""
    site = os.path.join(out, GUEST_SITE)
    os.makedirs(site, exist_ok=True)
    with open(os.path.join(site, "sitecustomize.py"), "w", encoding="utf-8") as f:
        f.write(GUEST_SITECUSTOMIZE)
    return site


def host_main(out, kernel, guest_args="--guest", results="results.json"):
    kernel = find_kernel(kernel)
    beside = os.path.join(os.path.dirname(sys.executable), "vng")   # the venv's, as make installs it
    vng = beside if os.access(beside, os.X_OK) else shutil.which("vng")
    missing = [w for w, ok in (("a kernel in /boot (Debian linux-image-amd64)", kernel),
                               ("vng (PyPI virtme-ng)", vng),
                               ("qemu-system-x86_64 (Debian qemu-system-x86)", shutil.which("qemu-system-x86_64")),
                               ("candump (Debian can-utils)", shutil.which("candump")),
                               ("busybox (Debian busybox-static)", shutil.which("busybox"))) if not ok]
    if missing:
        print(f"vcan_vm: FAIL missing: {', '.join(missing)}")
        return 1
    out = os.path.abspath(out)
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    site = write_guest_site(out)
    guest = (f"modprobe vcan && ip link add dev {CAN_IF} type vcan && ip link set {CAN_IF} mtu 72 && "
             f"ip link set up {CAN_IF} && "
             f"cd {ROOT} && PYTHONPATH={site} {sys.executable} {ENTRY} {guest_args} --out {out}")
    env = dict(os.environ)
    env["PATH"] = os.path.dirname(vng) + os.pathsep + env.get("PATH", "")   # vng calls virtme-run beside it
    t0 = time.monotonic()
    try:
        r = subprocess.run([vng, "--disable-kvm", "-r", kernel, "--rwdir", out, "--exec", guest],
                           capture_output=True, text=True, timeout=VM_TIMEOUT_S, env=env, stdin=subprocess.DEVNULL)
        log = r.stdout + r.stderr
    except subprocess.TimeoutExpired as e:
        log = f"timeout after {VM_TIMEOUT_S} s\n{e.stdout or ''}{e.stderr or ''}"
    with open(os.path.join(out, "vm.log"), "w", encoding="utf-8") as f:
        f.write(log if isinstance(log, str) else log.decode(errors="replace"))
    res_path = os.path.join(out, results)
    if not os.path.exists(res_path):
        tail = [ln for ln in str(log).strip().splitlines()][-3:]
        print(f"vcan_vm: FAIL the VM produced no {res_path} ({' | '.join(tail)[:300]})")
        return 1
    if results != "results.json":
        print(f"vcan_vm: VM run {time.monotonic() - t0:.0f} s, log {os.path.join(out, 'vm.log')}")
        return 0
    with open(res_path, encoding="utf-8") as f:
        results = json.load(f)["results"]
    results = [r for res in results for r in (client_checks(out, res) if "clients_of" in res else [res])]
    with open(res_path, "w", encoding="utf-8") as f:
        json.dump({"results": results}, f, indent=1, sort_keys=True)
    failed = 0
    for res in results:
        extra = f" [{res['ticks_per_s']} ticks/s in the VM]" if "ticks_per_s" in res else ""
        if res.get("figures"):
            extra += " [" + ", ".join(f"{k} {v}" for k, v in sorted(res["figures"].items())) + "]"
        print(f"[{'ok  ' if res['ok'] else 'FAIL'}] {res['name']}{extra}"
              f"{(' - ' + res['detail']) if res.get('detail') else ''}")
        failed += 0 if res["ok"] else 1
    print(f"vcan_vm: VM run {time.monotonic() - t0:.0f} s, log {os.path.join(out, 'vm.log')}")
    return 1 if failed or not results else 0


def guest_bench(out, runs, lockstep_s, realtime_s):
    """tools/link_bench.py over vcan inside the VM (with the guest's bare-loop baseline): OUT/bench.json."""
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "link_bench.py"), "--links", "vcan",
                        "--can-if", CAN_IF, "--runs", str(runs), "--lockstep-s", str(lockstep_s),
                        "--realtime-s", str(realtime_s), "--pacing-s", str(realtime_s), "--json",
                        os.path.join(out, "bench.json")], capture_output=True, text=True, timeout=VM_TIMEOUT_S)
    with open(os.path.join(out, "bench.log"), "w", encoding="utf-8") as f:
        f.write(r.stdout + r.stderr)
    return r.returncode


def host_bench(out, kernel, runs, lockstep_s, realtime_s):
    """Boot the VM for the link bench; print its table. Returns the exit status."""
    rc = host_main(out, kernel, guest_args=f"--guest-bench --runs {runs} --bench-lockstep-s {lockstep_s} "
                                           f"--bench-realtime-s {realtime_s}", results="bench.json")
    if rc == 0:
        with open(os.path.join(out, "bench.log"), encoding="utf-8") as f:
            print(f.read().strip())
    return rc


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "vcan"), help="results folder (VM --rwdir)")
    ap.add_argument("--kernel", help="kernel image to boot (default: newest /boot/vmlinuz-*)")
    ap.add_argument("--bench", action="store_true", help="run the link bench over vcan in the VM instead of the checks")
    ap.add_argument("--runs", type=int, default=5, help="bench repeats (default 5)")
    ap.add_argument("--bench-lockstep-s", type=float, default=60.0, help="bench: simulated s per lockstep run")
    ap.add_argument("--bench-realtime-s", type=float, default=10.0, help="bench: s per realtime run")
    ap.add_argument("--guest", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--guest-bench", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--reader", help=argparse.SUPPRESS)
    ap.add_argument("--ready", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.reader:
        return reader_main(a.reader, a.ready)
    if a.runs < 1:
        ap.error("--runs: must be >= 1")
    if a.guest:
        return guest_main(a.out)
    if a.guest_bench:
        return guest_bench(a.out, a.runs, a.bench_lockstep_s, a.bench_realtime_s)
    if a.bench:
        return host_bench(a.out, a.kernel, a.runs, a.bench_lockstep_s, a.bench_realtime_s)
    return host_main(a.out, a.kernel)


if __name__ == "__main__":
    sys.exit(main())
