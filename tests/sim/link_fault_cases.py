# SPDX-License-Identifier: MIT
"""Fault cases over the cross-process links, one table and one set of
checks for both callers: tests/sim/test_link_faults.py (LCM on the host) and
tools/vcan_vm.py (SocketCAN inside the VM). Checks return a list of failure
lines (empty: passed), so pytest asserts on them and the VM records them.

1. Injected faults (sil --link-fault KIND@T:D): the ECU counts every bad frame
   exactly (COUNT_CASES) and, when a timeout turns regen off, the hydraulic
   make-up takes over (TAKEOVER_CASES): braking never falls below the no-fault
   run by more than the regen lost, the deficit's impulse is at most the lost
   force x 60 ms (1.5 x the plant's 40 ms hydraulic lag), and 5 hydraulic lags
   (200 ms) after the timeout the applied braking is within 1 % of demand and
   the regen left (the handover bridge of firmware/diag.h) under 1 % of it.
2. Plant killed mid-brake (plant_kill): a --timing realtime run whose plant
   (sil) is SIGKILLed while regen brakes; judged from the ECU's own record
   (brake_ecu --trace-csv through sil --ecu-trace-csv). The ECU keeps stepping,
   every message it receives (those of dbc/brake.dbc with receiver VCU) times
   out 4 periods (20 ms) after the last plant frames and is counted once, regen is off from then on, no traction is commanded,
   the last braking demand is held for controller.demand_hold_s (0.1 s) from the
   timeout, with the commanded braking (the controller's forces, and the
   pressure requests times the calibrated gains) at that demand within the
   rounding documented in firmware/ecu.h (1 N; one kPa of both circuits for the
   pressures); from the end of the hold the VCU asks for hydraulic
   push-through (VCU_HYD_REQ.hyd_push_through) with no pressure request.
3. Driver demand lost while accelerating (DEMAND_CASES, demand_loss_failures):
   DRIVER_DEMAND stops (sil --link-fault demand-stop) while the motors drive;
   the controller sees the timeout (DIAG_ID_DEMAND_LOST) at most two ticks
   after the 20 ms; both motors' commanded traction is 0 from two ticks
   before it (the frame overdue by one period, firmware/ecu.h
   ECU_DEMAND_OVERDUE_PERIODS) until the frames are back (a request of the
   opposite sign takes the inverters' lagging torque to 0 in one tick,
   firmware/traction.h), so at the timeout the inverters' torque is at most
   e^-1 of the drive torque (first-order lag motor.tau_s, 10 ms, over those
   10 ms); the body's speed rises only by what that decaying torque and the
   wheels' traction slip give, not at all from 5 lags after the cut, and the
   car's momentum (body, wheels and rotors) never rises from the timeout on.
"""
import csv
import math
import os
import re
import signal
import subprocess
import time
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

BASE = ["--brake-z", "0.2", "--v0-kmh", "80", "--ramp-s", "0"]
T_FAULT_S = 3.0
DT_S = 0.005
TIMEOUT_S = 4 * DT_S                 # E2E_TIMEOUT_PERIODS x CAN_MSGS_PERIOD_US
HYD_LAG_S = 0.040                    # plant hydraulic lag (tables/ma2020.toml hydraulic.tau_s)
STOP_MPS = 0.05                      # a constant-z run ends below DRIVER_STOP_MPS (host_sim/driver.h)
COUNTS = re.compile(r"ECU rx errors crc (\d+), counter (\d+), dlc (\d+), timeouts (\d+), unknown ids (\d+)")

# fault -> (crc, counter, dlc, timeouts, unknown ids) the ECU must count
COUNT_CASES = [
    ("bms-crc@3:0.015", (3, 0, 0, 0, 0)),
    ("bms-stale@3:0.015", (0, 3, 0, 0, 0)),
    ("bms-dlc@3:0.015", (0, 0, 3, 0, 0)),
    ("unknown-ids@3:0.05", (0, 0, 0, 0, 80)),
    ("inv-front-stop@3:0.5", (0, 0, 0, 1, 0)),
    ("bms-crc@3:0.5", (100, 0, 0, 1, 0)),
]
# fault -> the trace columns of the regen it takes away
TAKEOVER_CASES = [
    ("inv-front-stop@3:0.5", ("force_regen_front_N",)),
    ("bms-crc@3:0.5", ("force_regen_front_N", "force_regen_rear_N")),
]


class RunError(Exception):
    """sil failed: the message is its last stderr line."""


def run_fault(sil, link_args, out_dir, fault, timeout_s=300):
    """One BASE run with fault (None: no fault): (ECU counts, trace rows)."""
    tag = (fault or "none").replace("@", "_").replace(":", "_")
    trace = os.path.join(out_dir, f"fault_{tag}.csv")
    cmd = [sil, *BASE, *link_args, "--trace-csv", trace] + (["--link-fault", fault] if fault else [])
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    if r.returncode != 0:
        raise RunError((r.stderr.strip().splitlines() or [f"exit {r.returncode}"])[-1])
    m = COUNTS.search(r.stdout)
    if not m:
        raise RunError(f"no ECU counts in the output: {r.stdout.strip()[-200:]}")
    with open(trace, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return tuple(int(x) for x in m.groups()), rows


def count_failures(counts, rows, want, base_rows):
    fails = []
    if counts != want:
        fails.append(f"ECU counted {counts}, expected {want} (crc, counter, dlc, timeouts, unknown ids)")
    # Both stop; the handover's transient may move the stop by a few ticks
    # (1 % of the stop: a 0.5 s fault window shifts it by far less).
    if float(rows[-1]["speed_mps"]) > STOP_MPS or abs(len(rows) - len(base_rows)) > 0.01 * len(base_rows):
        fails.append(f"{len(rows)} ticks to standstill (last speed {rows[-1]['speed_mps']} m/s), "
                     f"the no-fault run takes {len(base_rows)}")
    return fails


def applied(r):
    return float(r["brake_force_front_N"]) + float(r["brake_force_rear_N"])


def takeover_failures(base_rows, rows, lost_cols):
    """Hydraulic take-over of the regen lost at the timeout, against the no-fault run."""
    k0 = next(i for i, r in enumerate(base_rows) if float(r["time_s"]) >= T_FAULT_S)
    lost = sum(float(base_rows[k0][c]) for c in lost_cols)
    if lost <= 500.0:
        return [f"the fault must hit while regen is braking ({lost:.0f} N of regen at {T_FAULT_S} s)"]
    fails = []
    deficit = [applied(a) - applied(b) for a, b in zip(base_rows, rows)]
    if max(deficit) > lost + 1.0:
        fails.append(f"applied braking dips {max(deficit):.0f} N below the no-fault run, more than the "
                     f"{lost:.0f} N of regen lost")
    impulse = sum(max(d, 0.0) for d in deficit) * DT_S
    if impulse > lost * 1.5 * HYD_LAG_S:
        fails.append(f"impulse {impulse:.1f} N s for {lost:.0f} N lost (limit {lost * 1.5 * HYD_LAG_S:.1f})")
    t_back = T_FAULT_S + TIMEOUT_S + 5 * HYD_LAG_S
    for r in rows:
        t = float(r["time_s"])
        if t_back <= t < T_FAULT_S + 0.5:
            dem = float(r["force_demand_N"])
            if applied(r) < 0.99 * dem:
                fails.append(f"t {t}: applied {applied(r):.0f} N, demand {dem:.0f} N")
                break
            # Regen handed over (firmware/diag.h): what is left is the bridge's
            # tail, the hydraulics' modelled residual, under 1 % of the demand.
            left = sum(int(r[c]) for c in lost_cols)
            if left > 0.01 * dem:
                fails.append(f"t {t}: {left} N of the lost regen ({', '.join(lost_cols)}) during the fault, "
                             f"above 1 % of the {dem:.0f} N demand")
                break
    return fails


# ---------------------------------------------------------------- driver demand lost while accelerating

MOTOR_TAU_S = 0.010          # plant inverter torque lag (tables/ma2020.toml motor.tau_s)
CUT_LEAD_TICKS = 2           # traction cut before the timeout: E2E_TIMEOUT_PERIODS - ECU_DEMAND_OVERDUE_PERIODS
TORQUE_TRACE_REL = 0.01      # the plant trace's motor torque (4 decimals of ~64 Nm) and the lag's discretisation
DEMAND_LOST_BIT = 1 << 0     # DIAG_ID_DEMAND_LOST in the diag_active columns
SPEED_EPS_MPS = 1e-6         # trace rounding of speed_mps
SLIP_EPS = 0.5e-5            # trace rounding of slip_* (5 decimals)
WHEELS = ("fl", "fr", "rl", "rr")


def _drivetrain(vehicle="ma2020"):
    """(mass kg, dynamic radius m, inertia of one wheel with its half of the axle's rotor reflected
    through the gear kg m^2, per axle) from tables/<vehicle>.toml, as the plant counts them."""
    with open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), "rb") as f:
        v = tomllib.load(f)
    j_w = v["tyre"]["wheel_inertia_kgm2"]["value"]
    j_m = v["motor"]["inertia_kgm2"]["value"]
    ratios = (v["drivetrain"]["gear_ratio_front"]["value"], v["drivetrain"]["gear_ratio_rear"]["value"])
    return (v["vehicle"]["mass_test_kg"]["value"], v["tyre"]["radius_dynamic_m"]["value"],
            tuple(j_w + 0.5 * j_m * g * g for g in ratios))


MASS_KG, RADIUS_M, WHEEL_J_KGM2 = _drivetrain()


def momentum_Ns(r):
    """The car's forward momentum in a plant trace row: the body's m v and the wheels' and rotors'
    angular momentum J w / r, w from the row's slip ((w r - v) / v)."""
    v = float(r["speed_mps"])
    spin = sum(WHEEL_J_KGM2[i // 2] * v * (1.0 + float(r[f"slip_{w}"])) / RADIUS_M ** 2
               for i, w in enumerate(WHEELS))
    return MASS_KG * v + spin


def momentum_eps_Ns(r):
    """What the trace's rounding can hide of momentum_Ns: speed and each slip to half their last digit."""
    v = float(r["speed_mps"])
    j_sum = sum(WHEEL_J_KGM2[i // 2] for i in range(len(WHEELS)))
    return (MASS_KG + j_sum / RADIUS_M ** 2) * SPEED_EPS_MPS + j_sum * v * SLIP_EPS / RADIUS_M ** 2
# (sil arguments, demand-stop start s): a full-pedal launch, 1.5 s in; flat road.
DEMAND_CASES = [
    (["--brake-z", "0.2", "--v0-kmh", "80", "--launch", "--ramp-s", "0", "--grade-pct", "0", "--max-time", "2.5"], 1.5),
]


def run_demand_stop(sil, link_args, out_dir, args, t_stop_s, dur_s=100000, timeout_s=300):
    """One run with DRIVER_DEMAND stopped at t_stop_s for dur_s: (ctrl trace rows, plant trace rows)."""
    ctrl, trace = os.path.join(out_dir, "demand_ctrl.csv"), os.path.join(out_dir, "demand_trace.csv")
    cmd = [sil, *args, *link_args, "--link-fault", f"demand-stop@{t_stop_s}:{dur_s}",
           "--ctrl-trace-csv", ctrl, "--trace-csv", trace]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    if r.returncode != 0:
        raise RunError((r.stderr.strip().splitlines() or [f"exit {r.returncode}"])[-1])
    rows = []
    for path in (ctrl, trace):
        with open(path, encoding="utf-8") as f:
            rows.append(list(csv.DictReader(f)))
    return rows[0], rows[1]


def drive_Nm(r):
    """Commanded traction of a ctrl trace row: the positive motor torques, Nm."""
    return max(float(r["motor_torque_front_cmd_Nm"]), 0.0) + max(float(r["motor_torque_rear_cmd_Nm"]), 0.0)


def demand_lost(r):
    return (int(r["diag_active"]) & DEMAND_LOST_BIT) != 0


def demand_loss_failures(ctrl, trace, t_stop_s, t_back_s, fig=None):
    """Traction cut and speed after DRIVER_DEMAND stopped at t_stop_s (frames back at t_back_s)."""
    fig = {} if fig is None else fig
    k_stop = next(i for i, r in enumerate(ctrl) if float(r["time_s"]) >= t_stop_s - 1e-9)
    k_lost = next((i for i, r in enumerate(ctrl) if i >= k_stop and demand_lost(r)), None)
    if k_lost is None:
        return ["DIAG_ID_DEMAND_LOST never active"]
    k_back = next((i for i, r in enumerate(ctrl) if float(r["time_s"]) >= t_back_s - 1e-9), len(ctrl))
    fails = []
    k_cut = k_lost - CUT_LEAD_TICKS
    fig.update(pedal_permille=int(ctrl[k_stop]["accel_pedal_permille"]), drive_before_Nm=drive_Nm(ctrl[k_stop - 1]),
               t_lost_s=float(ctrl[k_lost]["time_s"]), t_cut_s=float(ctrl[k_cut]["time_s"]))
    if fig["drive_before_Nm"] < 50.0 or float(trace[k_stop]["speed_mps"]) <= float(trace[k_stop - 1]["speed_mps"]):
        fails.append(f"the fault must hit while the motors drive ({fig['drive_before_Nm']:.1f} Nm)")
    if fig["t_lost_s"] - t_stop_s > TIMEOUT_S + 2 * DT_S + 1e-9:
        fails.append(f"DEMAND_LOST only at {fig['t_lost_s']} s, the timeout is at {t_stop_s + TIMEOUT_S} s")
    if drive_Nm(ctrl[k_cut - 1]) <= 0.0:
        fails.append(f"{ctrl[k_cut - 1]['time_s']} s: no traction before the frame was overdue")
    for r in ctrl[k_cut:k_back]:
        if drive_Nm(r) != 0.0:
            fails.append(f"{r['time_s']} s: {drive_Nm(r):.3f} Nm traction {CUT_LEAD_TICKS} ticks before the "
                         f"timeout or later")
            break
    # The torque the inverters still give when the timeout is seen: the
    # drive torque decayed over CUT_LEAD_TICKS ticks of the first-order lag.
    def plant_Nm(r):
        return max(float(r["motor_torque_front_Nm"]), 0.0) + max(float(r["motor_torque_rear_Nm"]), 0.0)
    decay = math.exp(-CUT_LEAD_TICKS * DT_S / MOTOR_TAU_S)
    fig.update(plant_Nm_before=plant_Nm(trace[k_cut - 1]), plant_Nm_at_timeout=plant_Nm(trace[k_lost - 1]))
    if fig["plant_Nm_at_timeout"] > fig["plant_Nm_before"] * decay * (1.0 + TORQUE_TRACE_REL):
        fails.append(f"{fig['plant_Nm_at_timeout']:.2f} Nm of drive torque at the timeout, more than "
                     f"{decay:.3f} of the {fig['plant_Nm_before']:.2f} Nm before the cut")
    # The inverters follow the cut with their lag: the speed may rise by what
    # the decaying torque gives (acceleration at the timeout x tau, twice for
    # margin), and not at all from 5 lags on until the frames are back.
    v0 = float(trace[k_lost]["speed_mps"])
    a0 = max((v0 - float(trace[k_lost - 1]["speed_mps"])) / DT_S, 0.0)
    k_settled = k_cut + round(5 * MOTOR_TAU_S / DT_S)
    fig["speed_rise_mps"] = max(float(r["speed_mps"]) for r in trace[k_lost:k_back]) - v0
    fig["speed_rise_from_timeout_mps"] = (max(float(r["speed_mps"]) for r in trace[k_lost:k_back]) -
                                          float(trace[k_lost - 1]["speed_mps"]))
    if fig["speed_rise_mps"] > 2.0 * a0 * MOTOR_TAU_S:
        fails.append(f"speed rises {fig['speed_rise_mps']:.4f} m/s after the timeout (a0 {a0:.2f} m/s2)")
    for prev, r in zip(trace[k_settled:k_back], trace[k_settled + 1:k_back]):
        if float(r["speed_mps"]) > float(prev["speed_mps"]) + SPEED_EPS_MPS:
            fails.append(f"{r['time_s']} s: speed rises ({prev['speed_mps']} -> {r['speed_mps']} m/s)")
            break
    # The car as a whole (body, wheels and rotors) never gains momentum from
    # the tick before the timeout is seen: what still lifts the body's speed
    # there is the wheels' and rotors' traction slip handed over by the tyres,
    # not drive torque.
    fig["momentum_rise_max_Ns"] = max(momentum_Ns(r) - momentum_Ns(prev)
                                      for prev, r in zip(trace[k_lost - 1:k_back], trace[k_lost:k_back]))
    for prev, r in zip(trace[k_lost - 1:k_back], trace[k_lost:k_back]):
        if momentum_Ns(r) > momentum_Ns(prev) + momentum_eps_Ns(r) + momentum_eps_Ns(prev):
            fails.append(f"{r['time_s']} s: the car's momentum rises ({momentum_Ns(prev):.3f} -> "
                         f"{momentum_Ns(r):.3f} N s)")
            break
    return fails


# ---------------------------------------------------------------- plant killed mid-brake

KILL_ARGS = [*BASE, "--timing", "realtime", "--max-time", "10"]
KILL_AFTER_TICK = 400        # plant tick (2 s of braking) from which the plant is killed ...
KILL_MIN_REGEN_N = 500       # ... as soon as the ECU's last step commands at least this much regen
OBSERVE_PERIODS = 100        # ECU steps recorded after the plant died (0.5 s) before SIGTERM
CTRL_TOL_N = 1               # commanded total vs demand (firmware/ecu.h; tests/firmware/test_ecu.c)
TIMEOUT_US = 20000           # E2E_TIMEOUT_PERIODS x CAN_MSGS_PERIOD_US
HEAL_TICKS = 40              # DIAG_ID_DEMAND_LOST heals after this many ticks without the timeout
DT_MAX_US = 100000           # BRAKE_DT_MAX_us: the controller's longest tick


def rx_messages():
    """How many messages the VCU receives (CAN_MSGS_RX_COUNT), from dbc/brake.dbc, the source of truth."""
    import cantools
    db = cantools.database.load_file(os.path.join(ROOT, "dbc", "brake.dbc"))
    return sum(1 for m in db.messages if "VCU" in m.receivers       # data messages, not SECOC_SYNC_*
               and "secoc_mac" in {s.name for s in m.signals})


def hyd_gains_N_per_kPa(vehicle="ma2020"):
    """Front and rear tyre force per kPa from the calibration source (rear = front (1 - beta_b) / beta_b)."""
    with open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), "rb") as f:
        hyd = tomllib.load(f)["hydraulic"]
    front = hyd["gain_front_N_per_kPa"]["value"]
    beta = hyd["beta_b"]["value"]
    return front, front * (1.0 - beta) / beta


def demand_hold_us(vehicle="ma2020"):
    """How long a timed-out brake demand is held before push-through (controller.demand_hold_s), us."""
    with open(os.path.join(ROOT, "tables", f"{vehicle}.toml"), "rb") as f:
        return round(tomllib.load(f)["controller"]["demand_hold_s"]["value"] * 1e6)


def read_rows(path):
    if not os.path.exists(path):
        return []
    with open(path, encoding="utf-8") as f:
        lines = f.read().splitlines()
    if len(lines) < 2:
        return []
    if not lines[-1].count(",") == lines[0].count(","):
        lines = lines[:-1]       # a row being written
    return [{k: int(v) for k, v in r.items()} for r in csv.DictReader(lines)]


def _children(pid):
    kids = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat", encoding="utf-8") as f:
                st = f.read()
        except OSError:
            continue
        comm = st[st.index("(") + 1:st.rindex(")")]
        ppid = int(st[st.rindex(")") + 2:].split()[1])
        if ppid == pid:
            kids.append((int(d), comm))
    return kids


def _running(pid):
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8") as f:
            st = f.read()
    except OSError:
        return False
    return st[st.rindex(")") + 2:].split()[0] not in ("Z", "X")


def _wait(cond, limit_s, step_s=0.02):
    t_end = time.monotonic() + limit_s
    while time.monotonic() < t_end:
        if cond():
            return True
        time.sleep(step_s)
    return cond()


def healthy_braking(r, min_regen_N):
    """An ECU step that brakes as asked: no message timed out, no push-through, the commanded forces
    meet the demand, with at least min_regen_N N of regen. The plant is killed only from such a step,
    so what follows is the kill's doing (a late plant can make the monitors push through before it)."""
    total = r["force_regen_front_N"] + r["force_regen_rear_N"] + r["force_hyd_front_N"] + r["force_hyd_rear_N"]
    return r["timeout_mask"] == 0 and r["hyd_push_through"] == 0 and r["force_demand_N"] > 0 and \
        total >= r["force_demand_N"] - CTRL_TOL_N and \
        r["force_regen_front_N"] + r["force_regen_rear_N"] >= min_regen_N


def plant_kill(sil, link_args, out_dir, limit_s=30.0, min_regen_N=KILL_MIN_REGEN_N, attempts=1):
    """Realtime run, SIGKILL the plant mid-brake, watch the ECU, SIGTERM it. A run that never reaches
    a kill point (a step braking as asked, healthy_braking) is started again, at most `attempts`
    runs in all; the runs made are figure "attempts". Returns (failures, figures)."""
    for attempt in range(1, attempts + 1):
        fails, fig, no_kill_point = _plant_kill_run(sil, link_args, out_dir, limit_s, min_regen_N)
        if not no_kill_point:
            break
    fig["attempts"] = attempt
    return fails, fig


def _plant_kill_run(sil, link_args, out_dir, limit_s, min_regen_N):
    """One run of plant_kill: (failures, figures, whether it ended for want of a kill point)."""
    trace = os.path.join(out_dir, "plant_kill_ecu.csv")
    log_path = os.path.join(out_dir, "plant_kill.log")
    fails, fig = [], {}
    ecu_pid = None
    with open(log_path, "w", encoding="utf-8") as log:
        sil_p = subprocess.Popen([sil, *KILL_ARGS, *link_args, "--ecu-trace-csv", trace], stdout=log,
                                 stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    try:
        if not _wait(lambda: any(c == "brake_ecu" for _, c in _children(sil_p.pid)) or sil_p.poll() is not None,
                     limit_s):
            return ["brake_ecu did not start"], fig, False
        kids = [p for p, c in _children(sil_p.pid) if c == "brake_ecu"]
        if not kids:
            return [f"sil ended (exit {sil_p.returncode}) before brake_ecu was seen"], fig, False
        ecu_pid = kids[0]

        def kill_point():
            rows = read_rows(trace + ".tmp")
            return bool(rows) and rows[-1]["plant_tick"] >= KILL_AFTER_TICK and healthy_braking(rows[-1], min_regen_N)
        if not _wait(lambda: kill_point() or sil_p.poll() is not None, limit_s, 0.005) or sil_p.poll() is not None:
            return [f"no kill point (plant tick >= {KILL_AFTER_TICK}, no timeout, no push-through, the demand "
                    f"commanded with >= {min_regen_N} N regen) before sil ended (exit {sil_p.returncode})"], fig, True
        sil_p.send_signal(signal.SIGKILL)
        sil_p.wait()

        def observed():
            rows = read_rows(trace + ".tmp")
            last = max((i for i, r in enumerate(rows) if r["rx_frames"] > 0), default=None)
            return last is not None and len(rows) - 1 - last >= OBSERVE_PERIODS
        seen = _wait(observed, limit_s)
        alive = _running(ecu_pid)
        if not seen:
            fails.append(f"the ECU recorded fewer than {OBSERVE_PERIODS} steps after the plant died "
                         f"(running: {alive})")
        if not alive:
            fails.append("the ECU was not running any more after the plant died")
        os.kill(ecu_pid, signal.SIGTERM)
        if not _wait(lambda: os.path.exists(trace) and not _running(ecu_pid), 10.0):
            fails.append("the ECU did not end cleanly on SIGTERM (trace not renamed into place)")
            return fails, fig, False
    finally:
        if sil_p.poll() is None:
            sil_p.kill()
            sil_p.wait()
        if ecu_pid is not None and _running(ecu_pid):
            os.kill(ecu_pid, signal.SIGKILL)
    with open(log_path, encoding="utf-8") as f:
        log_text = f.read()
    if "stopped by a signal" not in log_text:
        fails.append("the ECU's closing line does not say it stopped on the signal")
    fails += plant_kill_failures(read_rows(trace), fig, min_regen_N)
    return fails, fig, False


def plant_kill_failures(rows, fig, min_regen_N=KILL_MIN_REGEN_N):
    """Checks of the ECU's record after the plant died; fills fig with the figures."""
    g_front, g_rear = hyd_gains_N_per_kPa()
    n_rx = rx_messages()
    all_rx = (1 << n_rx) - 1     # timeout mask with every received message timed out
    last_any = max((i for i, r in enumerate(rows) if r["rx_frames"] > 0), default=None)
    last_all = max((i for i, r in enumerate(rows) if r["plant_ticks_new"] > 0), default=None)
    if last_any is None or last_all is None:
        return ["the ECU record has no plant frames"]
    ref = rows[last_all]
    after = rows[last_any + 1:]
    if len(after) < OBSERVE_PERIODS:
        return [f"only {len(after)} ECU steps after the last plant frames"]
    t_any = rows[last_any]["ecu_time_us"]
    demand = ref["force_demand_N"]
    regen = ref["force_regen_front_N"] + ref["force_regen_rear_N"]
    fig.update(plant_tick_last=ref["plant_tick"], demand_N=demand, regen_at_kill_N=regen,
               steps_after=len(after), observed_ms=(after[-1]["ecu_time_us"] - t_any) / 1000.0,
               hyd_kPa_at_kill=(ref["hyd_pressure_front_kPa"], ref["hyd_pressure_rear_kPa"]))
    fails = []
    if regen < min_regen_N or ref["mode"] != 1:
        fails.append(f"the plant must die while regen brakes (mode {ref['mode']}, {regen} N regen)")
    if ref["hyd_push_through"] != 0:
        fails.append("the plant must die while the ECU brakes, not in push-through")
    timed = [r for r in after if r["ecu_time_us"] - t_any >= TIMEOUT_US]
    # No message may time out before TIMEOUT_US after its own last valid
    # frame: the ECU stamps a frame with the step's time and times it out at
    # >= TIMEOUT_US (firmware/e2e.c). rx_ok_mask says which messages got a
    # valid frame at each step (a loaded plant's last tick can straddle
    # several ECU periods, or miss a message).
    last_ok_us = {}
    for r in rows[:last_any + 1]:
        for i in range(n_rx):
            if r["rx_ok_mask"] >> i & 1:
                last_ok_us[i] = r["ecu_time_us"]
    if len(last_ok_us) != n_rx:
        return [f"messages {sorted(set(range(n_rx)) - set(last_ok_us))} never got a valid frame"]
    fig["last_frames_spread_us"] = max(last_ok_us.values()) - min(last_ok_us.values())
    if not timed:
        fails.append("no ECU step 20 ms after the last plant frames")
        return fails
    fig["regen_off_after_us"] = timed[0]["ecu_time_us"] - t_any
    fig["hyd_kPa_after"] = (timed[-1]["hyd_pressure_front_kPa"], timed[-1]["hyd_pressure_rear_kPa"])
    # The hold runs from the first step that saw DRIVER_DEMAND timed out
    # (firmware/pushthru.c); whether that came in time is checked below.
    hold_us = demand_hold_us()
    t_timeout = next((r["ecu_time_us"] for r in after if r["timeout_mask"] != 0), timed[0]["ecu_time_us"])
    # firmware/pushthru.c times the hold over the ticks DRIVER_DEMAND is timed out, from the first
    # of an episode that DEMAND_LOST has not healed (HEAL_TICKS ticks without the timeout), with
    # the controller's dt (at most DT_MAX_US): a timeout shortly before the kill on a loaded link
    # may have started it already.
    push_due = {}
    timing, lost_us, clean, prev_t = False, 0, HEAL_TICKS, None
    for r in rows:
        t = r["ecu_time_us"]
        dt = min(t - prev_t, DT_MAX_US) if prev_t is not None else 0
        prev_t = t
        if r["timeout_mask"] & 1:
            if not timing:
                timing, lost_us = True, 0
            else:
                lost_us += dt
            clean = 0
        else:
            clean += 1
            if clean >= HEAL_TICKS:
                timing = False
        push_due[t] = timing and lost_us >= hold_us
    if after[-1]["ecu_time_us"] - t_timeout < hold_us + TIMEOUT_US:
        fails.append(f"the record ends {after[-1]['ecu_time_us'] - t_timeout} us after the timeout, "
                     f"before the hold ({hold_us} us) is well over")
        return fails
    for r in after:
        t = r["ecu_time_us"] - t_any
        if r["rx_frames"] != 0 or r["plant_ticks_new"] != 0:
            fails.append(f"+{t} us: frames after the plant died")
        for k in ("crc_errors", "counter_errors", "dlc_errors", "unknown_ids"):
            if r[k] != rows[last_any][k]:
                fails.append(f"+{t} us: {k} changed without frames")
        if r["force_demand_N"] != demand:
            fails.append(f"+{t} us: demand {r['force_demand_N']} N, the last demand {demand} N is not held")
        total = r["force_regen_front_N"] + r["force_regen_rear_N"] + r["force_hyd_front_N"] + r["force_hyd_rear_N"]
        pushing = push_due[r["ecu_time_us"]]
        if r["hyd_push_through"] != int(pushing):
            fails.append(f"+{t} us: push-through {r['hyd_push_through']}, expected {int(pushing)} "
                         f"({hold_us} us hold from the timeout)")
        if not pushing and total < demand - CTRL_TOL_N:
            fails.append(f"+{t} us: commanded {total} N below the held demand {demand} N")
        hyd_total = r["force_hyd_front_N"] + r["force_hyd_rear_N"]
        if pushing and (hyd_total != 0 or r["hyd_pressure_front_kPa"] != 0 or r["hyd_pressure_rear_kPa"] != 0):
            fails.append(f"+{t} us: push-through, yet {hyd_total} N and ({r['hyd_pressure_front_kPa']}, "
                         f"{r['hyd_pressure_rear_kPa']}) kPa requested")
        if fails:
            return fails[:3]
    for r in after:
        early = [i for i in range(n_rx)
                 if r["timeout_mask"] >> i & 1 and r["ecu_time_us"] - last_ok_us[i] < TIMEOUT_US]
        if early:
            i = early[0]
            fails.append(f"message {i} timed out {r['ecu_time_us'] - last_ok_us[i]} us after its last valid frame, "
                         f"before 20 ms (mask {r['timeout_mask']:#x})")
            return fails
    tol_kPa_N = g_front + g_rear
    for r in timed:
        t = r["ecu_time_us"] - t_any
        if r["timeout_mask"] != all_rx:
            fails.append(f"+{t} us: timeout mask {r['timeout_mask']:#x}, expected {all_rx:#x}")
        if r["timeouts"] != rows[last_any]["timeouts"] + n_rx:
            fails.append(f"+{t} us: {r['timeouts'] - rows[last_any]['timeouts']} timeouts counted, "
                         f"expected {n_rx} (one per message)")
        if r["motor_torque_front_mNm"] > 0 or r["motor_torque_rear_mNm"] > 0:
            fails.append(f"+{t} us: traction commanded ({r['motor_torque_front_mNm']}, "
                         f"{r['motor_torque_rear_mNm']} mNm)")
        if r["motor_torque_front_mNm"] != 0 or r["motor_torque_rear_mNm"] != 0 or \
                r["force_regen_front_N"] != 0 or r["force_regen_rear_N"] != 0:
            fails.append(f"+{t} us: regen still commanded ({r['motor_torque_front_mNm']}, "
                         f"{r['motor_torque_rear_mNm']} mNm)")
        hyd_N = r["hyd_pressure_front_kPa"] * g_front + r["hyd_pressure_rear_kPa"] * g_rear
        if not r["hyd_push_through"] and hyd_N < demand - tol_kPa_N:
            fails.append(f"+{t} us: pressure requests give {hyd_N:.0f} N, below the held demand {demand} N")
        if fails:
            return fails[:3]
    return fails
