"""Fault matrix of the safety concept: every failure mode of
docs/safety/failure_modes.toml that the SIL can inject, at z = 0.1 and
z = 0.35 (from 80 km/h), during UDDS and in an ABS stop on mu 0.3 (full pedal
from 80 km/h), each judged against what the driver demands and what the
diagnostics table (firmware/diag.c) promises; the rows whose reaction takes
the drive away also while accelerating in UDDS.

  tools/fault_matrix.py [--sil build/host/sil] [--out build/fault_matrix] [--doc docs/FAULT_MATRIX.md]
                        [--table-only] [--jobs 2]

A row (one injection on one scenario) passes when every check below holds.

Detection. The row's diagnostic (INJECTIONS) is reported: its DIAG_ID bit is
set in diag_active_mask (the trace's diag_active column, VCU_DIAG_FAULTS on
CAN), and the time from the injection to the first tick it is active is
within the fault-tolerant time interval the safety concept sets for the
failure mode (the smallest ftti_ms of the mode's hazards in
failure_modes.toml). A row without a diagnostic (a gap of the concept, or a
frame the E2E check simply drops) has no detection to judge.

Reaction: what the table promises, each bit of the row's reaction
(diag_table, read with brakeutil.firmware), on every tick from one tick after
detection while the fault is active:
- REGEN_OFF_FRONT / _REAR: a motor that cannot be trusted (inverter fault,
  torque monitor) has commanded regen force 0 and asks no regen (torque
  request >= 0) at once; a healthy one (battery, demand or speed information
  lost) hands over through the bridge (firmware/bridge.h): its regen never
  rises, and it is 0 once the hydraulics, asked for the whole demand at
  detection, have physically built it to within 1 N (their step response
  from 0: the circuit's lag and rate limit, then the valves', as below);
- SAFE_STATE: both of them, and the hydraulic requests split at beta_b
  (rear x beta_b = front x (1 - beta_b) within the 1 N rounding of each);
- TRACTION_OFF: neither motor is asked for drive torque (request <= 0);
- PUSH_THROUGH: hyd_push_through rises controller.demand_hold_s after the
  detection (within one tick) and then stays with no pressure request;
- SPEED_FALLBACK: a faulted wheel whose axle partner still has its speed
  follows the partner's channel (abs.h: select-low, the partner's cap): it is
  under slip control (abs_active bit) whenever the partner is; a wheel
  without a speed and without a cap would get the whole circuit pressure.

Braking against the driver (scenarios z = 0.10, z = 0.35, UDDS). The
independent expectation is the driver's own braking strength (the trace's
z_driver, from the driver model, not the controller) times m g
(mass_test_kg, gravity of the vehicle table). From 100 ms after detection
for 1 s, at every tick above 1 m/s, the force the wheels apply (brakes and
drivetrain) is within
    5 % of the demand + |demand - demand_h| + 1 N
where demand_h is the driver's demand through the hydraulics (the slowest
actuator): a first-order lag of hydraulic.tau_s behind a pressure rate limit
of hydraulic.rate_kPa_per_s (as a force: times the calipers' N/kPa of both
circuits). No actuator set whose fastest part is a motor (motor.tau_s, 10 ms)
and slowest a hydraulic unit can follow a changing demand closer than that;
in a steady demand the term is 0 and the 5 % is the whole band. 5 % and
100 ms are the requirement (hazards H2, H3, H6: 100 ms). Every judged window
ends above the regen cut-off (500 rpm at the motor, 9.7 km/h), so no regen
fade-out is in it; below 1 m/s the brakes only hold. Road load acts outside
the applied brake force and is not in it; the drivetrain's own drag is (under 0.5 %
at z 0.35 in the clean run, inside the 5 %).
A row that pushes the hydraulics through promises the driver's own brakes
instead: from 100 ms after the push-through the applied force is judged
against the driver's master-cylinder pressure through the same lag and rate
limit, times the calipers' gains, within 5 % + 1 N.

ABS stop on mu 0.3. The demand exceeds adhesion, so the promise is the
ABS's (tests/sim/test_abs.py): the stop within 110 % of v0^2 / (2 mu g), no
wheel locked (turning below 10 % of the car's speed above 1 m/s) for more than
100 ms, the reaction bits above (a faulted wheel's channel leaves the slip
control).

Stop distance (constant-z and ABS scenarios) against the same run without the
fault, the only use of that run. A fault at t_f, with the car at v_f,
removes at most the whole braking force F (z m g, or mu m g where the road
limits it) until detected, at most the fault-tolerant interval t_d; then the
hydraulics, asked for the whole demand, build its pressure P = F / gain at
the circuit's rate r, behind the circuit's lag tau and the valves' lag
tau_v. A first-order lag behind a step of F misses F x its time constant
of impulse, a ramp up to F over P / r at most F P / r, so the braking
impulse missing is at most
F (t_d + tau + tau_v + P / r): equivalent to no braking at all for
    t_r = t_d + tau + tau_v + P / r.
The plant does not depend on time, only on its state, so a run with a hole
of t_r at t_f is the no-fault run with the rest of its stop delayed by t_r:
the car covers v_f t_r more (road load during the hole only shortens it, a
missing impulse spread later costs less). Bound:
    stop(fault) <= stop(no fault) + v_f t_r.
A row whose mode has no hazard (the E2E check only drops its frames) may not
change the braking at all: t_d is one tick there.
Over-braking shortens the stop: not bounded here (the 5 % band judges it).

Curve I. The commanded distribution is never above curve I
(curve_i_violation_s 0; ticks under ABS are the road's split).

Writes OUT/results.json and OUT/fault_matrix.md, replaces the block between
`<!-- fault-matrix:begin -->` and `<!-- fault-matrix:end -->` of DOC with the
runs and the one between `<!-- diag-table:begin -->` and
`<!-- diag-table:end -->` with the diagnostics table read from the firmware
(`--table-only` rewrites that block alone, without a run), and exits 1 if a
row fails, 2 (one line on stderr) if the SIL or a cycle is missing, a run
fails, or a failure mode of the safety concept is neither injected nor
explained.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from brakeutil import firmware, paths, secoc_keys
from brakeutil.files import replace_block, write_atomic

ROOT = paths.ROOT
CYCLES_DIR = paths.CYCLES
DIAG_C = ROOT / "firmware" / "diag.c"
MODES_TOML = ROOT / "docs" / "safety" / "failure_modes.toml"
BEGIN, END = "<!-- fault-matrix:begin -->", "<!-- fault-matrix:end -->"
# The diagnostics table alone, written from the firmware without a run (--table-only).
TABLE_BEGIN, TABLE_END = "<!-- diag-table:begin -->", "<!-- diag-table:end -->"
VEHICLE = "ma2020"
TICK_S = 0.005
RECOVERY_S = 0.100           # required: back within 5 % of demand within 100 ms of detection
WINDOW_S = 1.0               # judged for this long after that
TOL_FRAC = 0.05              # required: within 5 % of demand
TOL_ABS_N = 1.0              # quantisation of the integer forces
TOL_SPLIT_N = 2.0            # beta_b split of two integer forces, each rounded to 1 N
V_MIN_MPS = 1.0              # below it the car is stopping: regen is out anyway, brakes only hold
ABS_DIST_LIMIT = 1.10        # required (tests/sim/test_abs.py): within 110 % of v0^2 / (2 mu g)
ABS_LOCK_LIMIT_S = 0.100     # required (tests/sim/test_abs.py): no wheel locked for more than 100 ms
ABS_MU = 0.3
V0_KMH = 80.0

# name -> (sil options, kind): "demand" judges the force against the driver,
# "abs" the ABS's promises; "cycle" has no stop distance; "drive" (UDDS while
# accelerating) only the detection and the reaction, for the rows whose
# reaction is about the drive (TRACTION_OFF): in the braking scenarios there
# is no drive to take away.
SCENARIOS = {
    "z=0.10": (["--brake-z", "0.1", "--v0-kmh", "80"], "demand"),
    "z=0.35": (["--brake-z", "0.35", "--v0-kmh", "80"], "demand"),
    "UDDS": (["--cycle", str(CYCLES_DIR / "udds.csv")], "cycle"),
    "ABS mu=0.3": (["--brake-z", "1.0", "--mu", str(ABS_MU), "--v0-kmh", "80", "--ramp-s", "0"], "abs"),
    "UDDS accelerating": (["--cycle", str(CYCLES_DIR / "udds.csv")], "drive"),
}
BRAKING = ("z=0.10", "z=0.35", "UDDS", "ABS mu=0.3")   # a row's scenarios unless it names its own
PARTIAL = ("z=0.10", "z=0.35", "UDDS")   # scenarios below full pedal
REGEN = PARTIAL                          # scenarios that ask the motors for regen (the ABS stop does not)
Z_INJECT_S = 3.0             # constant-z runs: well inside the stop, pedal settled (ABS: 13 m/s, under control)

# How each failure mode is injected: (DIAG_ID_* name the table should report, or None when the safety
# concept has no diagnostic for it; label; sil options with {t}) and optionally the scenarios it runs
# on (default: all). A mode of failure_modes.toml is covered by the row whose options carry its
# `fault` / `link_fault` kind, or by INJECTED_AS. Keep this a plain list of tuples, one entry per row.
INJECTIONS = [
    ("DIAG_ID_DEMAND_LOST", "DRIVER_DEMAND frames stop",
     ["--link", "inproc", "--link-fault", "demand-stop@{t}:100000"], BRAKING + ("UDDS accelerating",)),
    ("DIAG_ID_DEMAND_SENSOR", "master-cylinder pressure sensor reads 0", ["--fault", "mcp-zero@{t}"]),
    ("DIAG_ID_DEMAND_SENSOR", "master-cylinder pressure reads 25 % high", ["--fault", "mcp-gain=1.25@{t}"], PARTIAL),
    ("DIAG_ID_DEMAND_SENSOR", "master-cylinder pressure reads 1000 kPa high", ["--fault", "mcp-offset=1000@{t}"],
     PARTIAL),
    ("DIAG_ID_DEMAND_SENSOR", "pedal-travel sensor A stuck at full travel", ["--fault", "pedal-a-high@{t}"], PARTIAL),
    ("DIAG_ID_DEMAND_SENSOR", "pedal-travel sensor A reads 0", ["--fault", "pedal-a-zero@{t}"]),
    ("DIAG_ID_DEMAND_SENSOR", "pedal-travel sensor B stuck at full travel", ["--fault", "pedal-b-high@{t}"], PARTIAL),
    ("DIAG_ID_DEMAND_SENSOR", "pedal-travel sensor B reads 0", ["--fault", "pedal-b-zero@{t}"]),
    ("DIAG_ID_DEMAND_SENSOR", "pedal-travel sensor A wire open (no reading)", ["--fault", "pedal-a-open@{t}"]),
    ("DIAG_ID_DEMAND_SENSOR", "pedal-travel sensor B wire open (no reading)", ["--fault", "pedal-b-open@{t}"]),
    ("DIAG_ID_DEMAND_SENSOR", "master-cylinder pressure sensor wire open (no reading)", ["--fault", "mcp-open@{t}"]),
    ("DIAG_ID_DEMAND_IMPLAUSIBLE", "pedal A at full travel and MCP at 0 (no two agree)",
     ["--fault", "pedal-a-high@{t}", "--fault", "mcp-zero@{t}"], PARTIAL),
    ("DIAG_ID_DEMAND_IMPLAUSIBLE", "pedal A at 0 and MCP at half (no two agree at full pedal)",
     ["--fault", "pedal-a-zero@{t}", "--fault", "mcp-gain=0.5@{t}"], ("ABS mu=0.3",)),
    (None, "both pedal-travel sensors stuck at full travel",
     ["--fault", "pedal-a-high@{t}", "--fault", "pedal-b-high@{t}"], PARTIAL),
    ("DIAG_ID_WHEEL_SPEED_LOST", "FL wheel speed sensor drops out", ["--fault", "wheel-fl-zero@{t}"]),
    ("DIAG_ID_WHEEL_SPEED_LOST", "WHEEL_SPEEDS_F frames stop",
     ["--link", "inproc", "--link-fault", "wheels-front-stop@{t}:100000"]),
    ("DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE", "FL wheel speed sensor freezes", ["--fault", "wheel-fl-stuck@{t}"]),
    ("DIAG_ID_WHEEL_SPEED_LOST", "RR wheel speed sensor drops out", ["--fault", "wheel-rr-zero@{t}"]),
    ("DIAG_ID_WHEEL_SPEED_IMPLAUSIBLE", "RR wheel speed sensor freezes", ["--fault", "wheel-rr-stuck@{t}"]),
    ("DIAG_ID_INV_FRONT", "front inverter faults (no torque)", ["--fault", "inv-front@{t}"]),
    ("DIAG_ID_INV_FRONT", "INV_FRONT_STATUS frames stop",
     ["--link", "inproc", "--link-fault", "inv-front-stop@{t}:100000"]),
    ("DIAG_ID_INV_REAR", "rear inverter faults (no torque)", ["--fault", "inv-rear@{t}"]),
    ("DIAG_ID_INV_REAR", "INV_REAR_STATUS frames stop",
     ["--link", "inproc", "--link-fault", "inv-rear-stop@{t}:100000"]),
    ("DIAG_ID_TORQUE_FRONT", "front motor delivers 50 % of its request",
     ["--fault", "motor-front-gain=0.5@{t}"], REGEN),
    ("DIAG_ID_TORQUE_REAR", "rear motor delivers no torque", ["--fault", "motor-rear-gain=0@{t}"], REGEN),
    ("DIAG_ID_TORQUE_REAR", "rear motor delivers 150 % of its request", ["--fault", "motor-rear-gain=1.5@{t}"], REGEN),
    ("DIAG_ID_BMS_LOST", "BMS frames stop", ["--link", "inproc", "--link-fault", "bms-stop@{t}:100000"]),
    ("DIAG_ID_BMS_LOST", "BMS frames with a bad CRC from then on",
     ["--link", "inproc", "--link-fault", "bms-crc@{t}:100000"]),
    ("DIAG_ID_BMS_LOST", "BMS frames of a wrong length from then on",
     ["--link", "inproc", "--link-fault", "bms-dlc@{t}:100000"]),
    ("DIAG_ID_BMS_LOST", "BMS frames repeated (stale counter) from then on",
     ["--link", "inproc", "--link-fault", "bms-stale@{t}:100000"]),
    ("DIAG_ID_ACCEL_LOST", "ESC_ACCEL frames stop", ["--link", "inproc", "--link-fault", "accel-stop@{t}:100000"]),
    ("DIAG_ID_HYD_PRESSURE", "front circuit builds 50 % of its request", ["--fault", "hyd-front-gain=0.5@{t}"]),
    ("DIAG_ID_HYD_PRESSURE", "front circuit builds 150 % of its request", ["--fault", "hyd-front-gain=1.5@{t}"]),
    ("DIAG_ID_HYD_PRESSURE", "rear circuit builds 50 % of its request", ["--fault", "hyd-rear-gain=0.5@{t}"]),
    ("DIAG_ID_HYD_PRESSURE", "rear circuit builds 150 % of its request", ["--fault", "hyd-rear-gain=1.5@{t}"]),
    ("DIAG_ID_DECEL", "rear motor gives nothing, both hydraulic circuits no pressure (nothing makes up)",
     ["--fault", "motor-rear-gain=0@{t}", "--fault", "hyd-front-gain=0@{t}", "--fault", "hyd-rear-gain=0@{t}"]),
    (None, "ESC_HYD_PRESSURE frames stop", ["--link", "inproc", "--link-fault", "hyd-pressure-stop@{t}:100000"]),
    # Attacks on the bus, with authentication on ({keys}: the matrix's own key file).
    ("DIAG_ID_AUTH", "forged frames of every received message (another key)",
     ["--link", "inproc", "--key-file", "{keys}", "--link-fault", "forge-wrongkey@{t}:100000"]),
    ("DIAG_ID_AUTH", "replays of every received message's genuine frames",
     ["--link", "inproc", "--key-file", "{keys}", "--link-fault", "replay@{t}:100000"]),
    # ... and on the VCU's own frames on their way to the nodes (full drive torque, no pressure): the
    # nodes drop them (their report is the SIL's line, not a VCU diagnostic).
    (None, "forged frames of every message the VCU sends (another key), at the nodes",
     ["--link", "inproc", "--key-file", "{keys}", "--link-fault", "forge-vcu-wrongkey@{t}:100000"]),
    (None, "replays of every message the VCU sends, at the nodes",
     ["--link", "inproc", "--key-file", "{keys}", "--link-fault", "replay-vcu@{t}:100000"]),
    (None, "frames with identifiers the VCU does not receive",
     ["--link", "inproc", "--link-fault", "unknown-ids@{t}:100000"]),
]
# Why a row does not run on every scenario: row label -> why. SAME_AT_FULL_PEDAL and DORMANT rows injected
# into the ABS stop change nothing there (tests/sim/test_fault_matrix.py checks it).
SAME_AT_FULL_PEDAL = ("at full pedal the stuck or scaled reading is the true one or saturates at the full-pedal "
                      "end of its map: no fault to find")
DORMANT = ("the ABS stop brakes in emergency mode with the hydraulics alone: no motor torque is asked, so a motor's "
           "gain error delivers the 0 it is asked and stays dormant")
NOT_ON = {
    "master-cylinder pressure reads 25 % high": SAME_AT_FULL_PEDAL,
    "master-cylinder pressure reads 1000 kPa high": SAME_AT_FULL_PEDAL,
    "pedal-travel sensor A stuck at full travel": SAME_AT_FULL_PEDAL,
    "pedal-travel sensor B stuck at full travel": SAME_AT_FULL_PEDAL,
    "both pedal-travel sensors stuck at full travel": SAME_AT_FULL_PEDAL,
    "pedal A at full travel and MCP at 0 (no two agree)":
        "at full pedal pedal A at full travel is the true reading: what is left is the single fault MCP at 0 "
        "(its own row); the next row is the double fault there",
    "pedal A at 0 and MCP at half (no two agree at full pedal)":
        "below full pedal pedal A at 0 and MCP at half can agree within 0.05 in z and outvote pedal B (the gap of "
        "two sources wrong the same way); the row above is the double fault there",
    "front motor delivers 50 % of its request": DORMANT,
    "rear motor delivers no torque": DORMANT,
    "rear motor delivers 150 % of its request": DORMANT,
}
# Rows that run on every braking scenario and also while accelerating need no reason.
# Failure modes without a `fault` / `link_fault` kind that rows inject: (item, what) -> row labels.
INJECTED_AS = {
    ("Brake demand (all sources)", "no two sources agree"):
        ("pedal A at full travel and MCP at 0 (no two agree)",
         "pedal A at 0 and MCP at half (no two agree at full pedal)"),
    ("Brake demand (all sources)", "two sources wrong the same way (both pedal sensors at full travel)"):
        ("both pedal-travel sensors stuck at full travel",),
    ("Delivered torque (rear)", "the motor delivers another torque than commanded (150 %)"):
        ("rear motor delivers 150 % of its request",),
    # One wheel of each axle.
    ("Wheel speed (each of FL, FR, RL, RR)", "drops to 0 (sensor or wire lost)"):
        ("FL wheel speed sensor drops out", "RR wheel speed sensor drops out"),
    ("Wheel speed (each of FL, FR, RL, RR)", "frozen at a non-zero value"):
        ("FL wheel speed sensor freezes", "RR wheel speed sensor freezes"),
    ("Applied braking force (hydraulics and motors together)",
     "the wheels brake much less or much more than the controller's applied-force observer says, unseen by the "
     "actuators' own reports"):
        ("rear motor gives nothing, both hydraulic circuits no pressure (nothing makes up)",),
}
# Failure modes the SIL cannot inject: (item, what) -> why, and the test that covers it instead.
NOT_INJECTABLE = {
    ("Pedal travel A", "drift or offset upward beyond 0.05 in z"):
        "no SIL fault kind drifts a pedal sensor; tests/firmware/test_vote.c "
        "(test_vote_step_band_boundary_agree_at_band_outvoted_one_above) outvotes a source just beyond the band",
    ("Pedal travel A", "spikes or noise"):
        "no SIL fault kind adds noise; tests/firmware/test_vote.c: a source off for fewer ticks than the debounce "
        "is not excluded (test_vote_step_odd_for_one_tick_less_than_debounce_not_excluded), one off is outvoted at "
        "once (test_vote_step_pedal_a_high_outvoted_at_once_excluded_after_debounce_latched)",
    ("Master-cylinder pressure", "frozen at a braking value"):
        "no SIL fault kind freezes the pressure at its value; tests/firmware/test_vote.c outvotes the pressure "
        "off two agreeing pedal sensors (test_vote_step_mcp_outvoted_mean_of_pedals)",
    ("Accelerator pedal", "stuck or reading high"):
        "external: the pedal node's own dual-track check; no SIL fault kind for the accelerator",
    ("Wheel speed (each of FL, FR, RL, RR)", "reads plausibly but wrong (offset, wrong tone wheel)"):
        "no SIL fault kind offsets a wheel speed; tests/firmware/test_monitor.c "
        "(test_monitor_step_offset_wheel_flagged_after_long_debounce)",
    ("Wheel speed (each of FL, FR, RL, RR)", "noisy reading"):
        "no SIL fault kind adds noise, and no test injects noise (a gap of the concept: not detected)",
    ("Motor speed (front, rear)", "frozen or wrong"):
        "no SIL fault kind freezes a motor speed, and no test freezes one: tests/firmware/test_monitor.c only "
        "checks that an untrusted motor speed blames no wheel (test_monitor_step_untrusted_or_common_motor_speed_"
        "blames_no_wheel)",
    ("Delivered torque signal (front, rear)", "the report itself stuck at the command (hides a motor fault)"):
        "no SIL fault kind makes the report copy the command; the deceleration monitor sees what such a motor "
        "does to the car (the applied-force row: rear motor and both circuits giving nothing)",
    ("BMS limits and state", "charge limits too high"):
        "external: the BMS's own cell protection; no SIL fault kind",
    ("Accelerometer", "offset or drift"):
        "no SIL fault kind offsets the accelerometer (a gap below the grade bound; the row is planned)",
    ("Accelerometer", "frozen at its reading"):
        "frozen 3 s into a stop it reads the true deceleration and stays harmless until the two differ, which "
        "these scenarios never show; tests/sim/test_decel_monitor.py freezes it before the braking (a launch "
        "stop) and checks DIAG_ID_ACCEL_LOST within 90 ms of the brake demand and the clean stop",
    ("Every received message", "frames delayed or out of order"):
        "the in-process link delivers every frame in its tick; tests/firmware/test_e2e.c "
        "(test_e2e_rx_check_stale_counter_rejected_then_resyncs) checks the sequence errors",
    ("VCU_MOTOR_REQ, VCU_HYD_REQ, VCU_ABS_REQ", "requests lost or corrupted on the way"):
        "external: the inverters' and the ESC's own E2E checks; the plant takes the requests unchecked",
    ("CAN bus", "bus-off"): "a HAL flag, not a SIL fault: tests/firmware/test_app.c "
                           "(test_app_tick_bus_off_regen_off_kicks_heals_after_clean_bus)",
    ("CAN bus", "receive overflow (frames dropped by the driver or ring)"):
        "a HAL count: tests/firmware/test_app.c (test_app_tick_each_bus_fault_raises_can_bus)",
    ("CAN bus", "transmit errors (a frame not sent)"):
        "a HAL error: tests/firmware/test_app.c (test_app_tick_frame_not_sent_tx_error_next_tick), "
        "tests/sim/test_can_raw.c",
    ("Control tick", "tick overrun, missed ticks"):
        "the application loop's tick timer, not the SIL: tests/firmware/test_app.c "
        "(test_app_tick_overrun_before_step_no_kick_exec_latched_safe_state)",
    ("Calibration", "calibration in flash corrupted while running"):
        "the application loop's CRC scan: tests/firmware/test_app.c "
        "(test_app_tick_calib_changed_in_flash_exec_latched_within_one_scan_no_kick), test_calib_check.c",
    ("Watchdog", "serviced although the step failed"):
        "tests/firmware/test_app.c (test_app_tick_step_failed_not_kicked)",
    ("Sensor supplies (VCU image)", "supply or sensor voltage out of range"):
        "the board's range check (hal_stm32f4.c), not the SIL: tests/firmware/test_app.c "
        "(test_app_tick_demand_sensor_out_of_range_demand_times_out_after_timeout_periods)",
    ("Controller output (distribution)", "commanded rear share above curve I"):
        "self-check of the firmware's own output, no outside fault makes it: tests/firmware/test_brake_ctrl.c "
        "(test_brake_ctrl_step_curve_i_self_check_latches_safe_state) and test_diag.c",
}
# Diagnostics no row can raise in the SIL (as the modes above), with the test that covers each.
NOT_INJECTABLE_DIAG = {"DIAG_ID_CURVE_I": "self-check of the firmware's own output: no outside fault makes it; "
                                          "tests/firmware/test_brake_ctrl.c and test_diag.c force it and check the "
                                          "latched safe state",
                       "DIAG_ID_EXEC": "a VCU execution fault (tick overrun, calibration CRC), raised by the "
                                       "application loop, not the SIL: tests/firmware/test_app.c and test_monitor.c "
                                       "check the latched safe state and the stopped watchdog kicks",
                       "DIAG_ID_CAN_BUS": "a VCU bus fault (receive overflow, bus-off, transmit errors) from the HAL, "
                                          "not the SIL: tests/firmware/test_app.c and test_monitor.c check regen off "
                                          "while present and the heal"}
# Faults whose motor is not trusted: regen out at once, no bridge (firmware/bridge.h).
NO_BRIDGE = {"DIAG_ID_INV_FRONT", "DIAG_ID_INV_REAR", "DIAG_ID_TORQUE_FRONT", "DIAG_ID_TORQUE_REAR"}
# The label of each scenario's clean run, judged as a row from its braking onset.
NO_FAULT = "no fault (from the braking onset)"
# Wheels a row's fault takes out of the speed reference (bit BRAKE_WHEEL_*: FL 0, FR 1, RL 2, RR 3).
WHEEL_NAMES = ("FL", "FR", "RL", "RR")
FAULT_WHEELS = {"wheel-fl-": (0,), "wheel-fr-": (1,), "wheel-rl-": (2,), "wheel-rr-": (3,), "wheels-front-": (0, 1)}


class Failure(Exception):
    pass


def diag_table() -> list[dict]:
    """The faults of firmware/diag.h / diag.c (brakeutil.firmware, the parser
    docs/SAFETY.md is generated with): id, name, severity, reaction, latched,
    debounce, heal."""
    try:
        return firmware.diag_table(ROOT)
    except firmware.FirmwareError as exc:
        raise Failure(str(exc)) from None


def safety_concept() -> tuple[dict, list[dict]]:
    """(hazard id -> ftti_ms, failure modes) of docs/safety/failure_modes.toml."""
    with open(MODES_TOML, "rb") as f:
        src = tomllib.load(f)
    return {h["id"]: h["ftti_ms"] for h in src["hazard"]}, src["mode"]


def row_scenarios(inj: tuple) -> tuple:
    return tuple(inj[3]) if len(inj) > 3 else BRAKING


def fault_kinds(args: list[str]) -> set[str]:
    """The fault kinds (with their value, without @T) a row's sil options inject."""
    return {a.split("@")[0] for k, a in zip(args, args[1:]) if k in ("--fault", "--link-fault")}


def mode_kind(m: dict) -> str | None:
    return m.get("fault") or m.get("link_fault")


def row_modes(inj: tuple, modes: list[dict]) -> list[dict]:
    """The failure modes a row covers: those its one fault kind injects, and those INJECTED_AS gives it."""
    kinds = fault_kinds(inj[2])
    out = []
    for m in modes:
        if inj[1] in INJECTED_AS.get((m["item"], m["what"]), ()):
            out.append(m)
        elif (m["item"], m["what"]) not in INJECTED_AS and mode_kind(m) and kinds == {mode_kind(m)}:
            out.append(m)
    return out


def coverage(modes: list[dict]) -> tuple[dict, list[dict], list[str]]:
    """(mode key -> row labels, planned modes left for their diagnostic's row, problems): every
    failure mode is a row, explained in NOT_INJECTABLE, or planned (its mechanism and row to come)."""
    covered: dict = {}
    for inj in INJECTIONS:
        for m in row_modes(inj, modes):
            covered.setdefault((m["item"], m["what"]), []).append(inj[1])
    planned, problems = [], []
    for m in modes:
        key = (m["item"], m["what"])
        if key in covered:
            continue
        if key in NOT_INJECTABLE:
            continue
        if m["status"] == "planned" and mode_kind(m):
            planned.append(m)
            continue
        problems.append(f"{m['item']}: {m['what']}")
    for key in NOT_INJECTABLE:
        if key in covered:
            problems.append(f"{key[0]}: {key[1]}: injected, but also listed as not injectable")
        if not any((m["item"], m["what"]) == key for m in modes):
            problems.append(f"{key[0]}: {key[1]}: not a failure mode of {MODES_TOML.name}")
    return covered, planned, problems


def row_ftti_ms(inj: tuple, modes: list[dict], ftti: dict) -> int | None:
    """The smallest fault-tolerant time interval of the hazards of the modes a row covers (None: no hazard)."""
    vals = [ftti[h] for m in row_modes(inj, modes) for h in m["hazards"]]
    return min(vals) if vals else None


def vehicle_params(vehicle: str = VEHICLE) -> dict:
    """The vehicle table's mass (kg), gravity (m/s^2), demand hold (s), tyre force per kPa of both
    circuits (N/kPa), beta_b, the hydraulics' first-order lag (s) and rate limit (kPa/s) and the
    wheel valves' lag (s) and rate limit (kPa/s) in series with them."""
    with open(ROOT / "tables" / f"{vehicle}.toml", "rb") as f:
        src = tomllib.load(f)

    def find(key: str):
        for sec in src.values():
            if isinstance(sec, dict) and key in sec:
                return sec[key]["value"]
        raise Failure(f"tables/{vehicle}.toml: no {key}")

    hyd = src["hydraulic"]
    front = hyd["gain_front_N_per_kPa"]["value"]
    beta = hyd["beta_b"]["value"]
    return {"mass_kg": find("mass_test_kg"), "g_mps2": find("gravity_mps2"),
            "hold_s": src["controller"]["demand_hold_s"]["value"], "beta_b": beta,
            "gain_N_per_kPa": front + front * (1.0 - beta) / beta,
            "tau_s": hyd["tau_s"]["value"], "rate_kPa_per_s": hyd["rate_kPa_per_s"]["value"],
            "valve_tau_s": src["abs"]["valve_tau_s"]["value"],
            "valve_apply_rate_kPa_per_s": hyd["abs_valve_apply_rate_kPa_per_s"]["value"],
            "valve_release_rate_kPa_per_s": hyd["abs_valve_release_rate_kPa_per_s"]["value"]}


# The name the push-through tests know these parameters by.
push_through_params = vehicle_params


def lagged(values: list[float], start: float, pt: dict) -> list[float]:
    """values (N) through the hydraulics, one value per tick, from start: the circuit's first-order
    lag of tau_s behind its pressure rate limit, then the wheel valves' lag of valve_tau_s behind
    theirs, apply rate up and release rate down (the plant's two stages; rates as forces: times the
    calipers' gain)."""
    g = pt["gain_N_per_kPa"] * TICK_S
    stages = [(1.0 - math.exp(-TICK_S / pt[tau]), pt[up] * g, pt[down] * g)
              for tau, up, down in (("tau_s", "rate_kPa_per_s", "rate_kPa_per_s"),
                                    ("valve_tau_s", "valve_apply_rate_kPa_per_s", "valve_release_rate_kPa_per_s"))]
    out, ys = [], [start, start]
    for v in values:
        x = v
        for k, (alpha, up_max, down_max) in enumerate(stages):
            ys[k] += max(min((x - ys[k]) * alpha, up_max), -down_max)
            x = ys[k]
        out.append(x)
    return out


def run(sil: str, out: Path, tag: str, args: list[str]) -> tuple[dict, list[dict], list[dict]]:
    """(summary, plant trace rows, controller trace rows) of one run."""
    summary, trace, ctrl = out / f"{tag}.json", out / f"{tag}.csv", out / f"{tag}_ctrl.csv"
    r = subprocess.run([sil, "--vehicle", VEHICLE, *args, "--summary-json", str(summary), "--trace-csv", str(trace),
                        "--ctrl-trace-csv", str(ctrl)], capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise Failure(f"{tag}: sil failed: {(r.stderr.strip().splitlines() or ['exit %d' % r.returncode])[-1]}")
    with open(trace, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    with open(ctrl, encoding="utf-8") as f:
        ctrl_rows = list(csv.DictReader(f))
    if len(rows) != len(ctrl_rows):
        raise Failure(f"{tag}: the trace and the controller trace have different ticks")
    return json.loads(summary.read_text()), rows, ctrl_rows


UDDS_SETTLE_S = 0.5          # after the braking onset: 12 hydraulic lags, the onset's own transient over


def udds_onset(rows: list[dict]) -> float:
    """The onset of the first braking after 100 s of the baseline UDDS run with the driver asking
    z >= 0.08 above 8 m/s that goes on for UDDS_SETTLE_S and the judged window; the faults are injected
    UDDS_SETTLE_S later (the onset's transient is the clean run's, judged in its own row)."""
    need = UDDS_SETTLE_S + RECOVERY_S * 2 + WINDOW_S
    onset = None
    for r in rows:
        t = float(r["time_s"])
        if t <= 100.0:
            continue
        if float(r["z_driver"]) >= 0.08 and float(r["speed_mps"]) > 8.0:
            if onset is None:
                onset = t
            if t - onset >= need:
                return round(onset - TICK_S, 3)
        elif float(r["z_driver"]) <= 0.0:
            onset = None
    raise Failure("UDDS: no braking with z >= 0.08 above 8 m/s after 100 s long enough to judge")


DRIVE_ACCEL_PERMILLE = 300   # a real drive request: 30 % accelerator
DRIVE_V_MIN_MPS = 5.0


def udds_drive_time(rows: list[dict], crows: list[dict]) -> float:
    """The first tick after 20 s of the baseline UDDS run with the driver at >= 30 % accelerator above
    5 m/s and the motors asked for drive torque (the first acceleration of the cycle)."""
    for r, c in zip(rows, crows):
        if float(r["time_s"]) > 20.0 and int(c["accel_pedal_permille"]) >= DRIVE_ACCEL_PERMILLE and \
                float(r["speed_mps"]) > DRIVE_V_MIN_MPS and float(c["motor_torque_front_cmd_Nm"]) > 0.0:
            return round(float(r["time_s"]) - TICK_S, 3)
    raise Failure("UDDS: no acceleration with >= 30 % accelerator above 5 m/s after 20 s")


def distance_bound(t_inj: float, rows: list[dict], ftti_ms: int | None, z: float, pt: dict) -> tuple[float, float]:
    """(v_f m/s, allowed extra stop distance m): v_f t_r, t_r = t_d + tau + tau_v + P / rate (module docstring)."""
    v_f = next(float(r["speed_mps"]) for r in rows if float(r["time_s"]) >= t_inj - 1e-9)
    force_N = z * pt["mass_kg"] * pt["g_mps2"]
    t_d = (ftti_ms / 1000.0) if ftti_ms is not None else TICK_S
    t_r = t_d + pt["tau_s"] + pt["valve_tau_s"] + force_N / pt["gain_N_per_kPa"] / pt["rate_kPa_per_s"]
    return v_f, v_f * t_r


def check_reaction(reaction: list[str], bit: int, det_i: int, rows: list[dict], crows: list[dict], wheels: tuple,
                   pt: dict, bridged: bool) -> list[str]:
    """The table's reaction on every tick from one after detection while the fault is active:
    a list of what was broken (empty: all held)."""
    bad: list[str] = []
    # The bridge's end: the hydraulics' step response from 0 to the whole demand within 1 N.
    demand_N = float(rows[det_i]["force_demand_N"])
    built = lagged([demand_N] * (len(rows) - det_i), 0.0, pt)
    bridge_i = det_i + next((k + 1 for k, y in enumerate(built) if demand_N - y <= TOL_ABS_N), len(built))
    prev = {a: int(rows[det_i - 1][f"force_regen_{a}_N"]) for a in ("front", "rear")}
    # push_through_now (a fault of the modulator while the demand is valid): at once, no hold
    pushes = "push_through" in reaction or "push_through_now" in reaction
    hold_ticks = 0 if "push_through_now" in reaction else round(pt["hold_s"] / TICK_S)
    push_i = None
    for i in range(det_i + 1, len(rows)):
        r, c = rows[i], crows[i]
        if not int(r["diag_active"]) & (1 << bit):
            break
        regen_off = []
        if "regen_off_front" in reaction or "safe_state" in reaction:
            regen_off.append("front")
        if "regen_off_rear" in reaction or "safe_state" in reaction:
            regen_off.append("rear")
        for axle in regen_off:
            reg = int(r[f"force_regen_{axle}_N"])
            if bridged:
                if reg > prev[axle] or (i >= bridge_i and reg != 0):
                    bad.append(f"{axle} regen {reg} N at {r['time_s']} s (bridge ends "
                               f"{(bridge_i - det_i) * TICK_S * 1000:.0f} ms after detection)")
            elif reg != 0 or float(c[f"motor_torque_{axle}_cmd_Nm"]) < 0.0:
                bad.append(f"{axle} regen at {r['time_s']} s")
            prev[axle] = reg
        if "safe_state" in reaction:
            f, rr = int(r["force_hyd_front_N"]), int(r["force_hyd_rear_N"])
            if abs(rr * pt["beta_b"] - f * (1.0 - pt["beta_b"])) > TOL_SPLIT_N:
                bad.append(f"hydraulics {f} / {rr} N not at beta_b at {r['time_s']} s")
        if "traction_off" in reaction:
            if float(c["motor_torque_front_cmd_Nm"]) > 0.0 or float(c["motor_torque_rear_cmd_Nm"]) > 0.0:
                bad.append(f"traction at {r['time_s']} s")
        if "speed_fallback" in reaction:
            act = int(r["abs_active"])
            for w in wheels:
                partner = w ^ 1
                if partner not in wheels and act & (1 << partner) and not act & (1 << w):
                    bad.append(f"wheel {WHEEL_NAMES[w]} not following {WHEEL_NAMES[partner]}'s slip control at "
                               f"{r['time_s']} s")
        if pushes:
            on = int(c["hyd_push_through"]) != 0
            if on and push_i is None:
                push_i = i
            if push_i is not None and (not on or int(c["hyd_pressure_front_cmd_kPa"]) != 0 or
                                       int(c["hyd_pressure_rear_cmd_kPa"]) != 0):
                bad.append(f"push-through left or a pressure requested at {r['time_s']} s")
        if len(bad) > 3:
            break
    if pushes:
        if push_i is None:
            bad.append("no push-through")
        elif abs((push_i - det_i) - hold_ticks) > 1:
            bad.append(f"push-through {(push_i - det_i) * TICK_S * 1000:.0f} ms after detection "
                       f"(hold {pt['hold_s'] * 1000:.0f} ms)")
    return bad[:4]


def judge(job: dict, fault: tuple, base: tuple) -> dict:
    """One row on one scenario against the table, the driver and the no-fault run (module docstring)."""
    s, rows, crows = fault
    bs = base[0]
    pt = vehicle_params()
    kind, t_inj, bit, reaction = job["kind"], job["t_inject_s"], job["bit"], job["reaction"]
    res = {"t_inject_s": t_inj, "curve_i_violation_s": s["curve_i_violation_s"], "ftti_ms": job["ftti_ms"],
           "detect_ms": None, "excess_pct": None, "judged_ticks": 0, "reaction_broken": [],
           "stop_m": None, "stop_base_m": None, "stop_allowed_m": None, "wheel_lock_max_s": s["wheel_lock_max_s"],
           "abs_limit_m": None, "raised": sorted(d["name"] for d in job["table"] if
                                                 s["diag_faults_seen"] & (1 << d["id"]))}
    checks = {"curve_i": s["curve_i_violation_s"] == 0}
    det_i = None
    if bit is not None:
        det_i = next((i for i, r in enumerate(rows)
                      if float(r["time_s"]) >= t_inj and int(r["diag_active"]) & (1 << bit)), None)
        checks["reported"] = det_i is not None
        if det_i is not None:
            res["detect_ms"] = round((float(rows[det_i]["time_s"]) - t_inj) * 1000.0 + TICK_S * 1000.0, 1)
            if job["ftti_ms"] is not None:
                checks["within_ftti"] = res["detect_ms"] <= job["ftti_ms"]
            res["reaction_broken"] = check_reaction(reaction, bit, det_i, rows, crows, job["wheels"], pt,
                                                   job["name"] not in NO_BRIDGE)
            checks["reaction"] = not res["reaction_broken"]
    # Judged from 100 ms after detection; a row with no diagnostic, or not reported, from 100 ms after the
    # injection.
    t_det = float(rows[det_i]["time_s"]) if det_i is not None else t_inj
    if kind in ("demand", "cycle"):
        push = ("push_through" in reaction or "push_through_now" in reaction) and det_i is not None
        demand = [float(r["z_driver"]) * pt["mass_kg"] * pt["g_mps2"] for r in rows]
        if push:
            push_i = next((i for i in range(det_i, len(rows)) if int(crows[i]["hyd_push_through"])), None)
            t_from = (float(rows[push_i]["time_s"]) if push_i is not None else math.inf) + RECOVERY_S
            start = push_i if push_i is not None else len(rows)
            p0 = float(rows[start - 1]["hyd_pressure_front_kPa"]) * pt["gain_N_per_kPa"] if start < len(rows) else 0.0
            expect = [math.nan] * start + lagged([float(c["master_cyl_pressure_kPa"]) * pt["gain_N_per_kPa"]
                                                  for c in crows[start:]], p0, pt)
            band = [0.0] * len(rows)
        else:
            t_from = t_det + RECOVERY_S
            expect = demand
            band = [abs(d - h) for d, h in zip(demand, lagged(demand, 0.0, pt))]
        worst, n = -math.inf, 0
        for r, e, b in zip(rows, expect, band):
            t = float(r["time_s"])
            if t < t_from - 1e-9 or t > t_from + WINDOW_S or float(r["speed_mps"]) < V_MIN_MPS or not e > 0.0:
                continue
            err = abs(float(r["brake_force_front_N"]) + float(r["brake_force_rear_N"]) - e)
            worst = max(worst, (err - b - TOL_ABS_N) / e)
            n += 1
        res["judged_ticks"] = n
        res["excess_pct"] = round(100.0 * max(worst, 0.0), 2) if n else None
        checks["force"] = n > 0 and worst <= TOL_FRAC
    if kind in ("demand", "abs") and not job.get("baseline"):
        z = float(job["z"]) if kind == "demand" else ABS_MU
        v_f, allowed = distance_bound(t_inj, rows, job["ftti_ms"], z, pt)
        res.update(stop_m=round(s["stop_distance_m"], 2), stop_base_m=round(bs["stop_distance_m"], 2),
                   stop_allowed_m=round(bs["stop_distance_m"] + allowed, 2), v_fault_mps=round(v_f, 2))
        checks["stop"] = bool(s["stopped"]) and s["stop_distance_m"] <= bs["stop_distance_m"] + allowed
    if kind == "abs":
        v0 = V0_KMH / 3.6
        res["abs_limit_m"] = round(ABS_DIST_LIMIT * v0 * v0 / (2.0 * ABS_MU * pt["g_mps2"]), 2)
        checks["abs_stop"] = s["stop_distance_m"] <= res["abs_limit_m"]
        checks["no_lock"] = s["wheel_lock_max_s"] <= ABS_LOCK_LIMIT_S
    res["checks"] = checks
    res["ok"] = all(checks.values())
    return res


def _job(job: dict) -> dict:
    """Worker: one faulted run, judged (runs in a pool process)."""
    fault = run(job["sil"], Path(job["out"]), job["tag"], job["args"])
    base = (json.loads(Path(job["base_summary"]).read_text()), None, None)
    res = judge(job, fault, base)
    res.update(fault=job["name"] or "-", label=job["label"], scenario=job["scenario"])
    for p in (f"{job['tag']}.csv", f"{job['tag']}_ctrl.csv"):
        (Path(job["out"]) / p).unlink(missing_ok=True)
    return res


def _tag(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def matrix(sil: str, out: Path, progress=None, jobs: int = 2) -> tuple[list[dict], list[dict]]:
    table = diag_table()
    bits = {d["name"]: d["id"] for d in table}
    reactions = {d["name"]: d["reaction"].split(" + ") for d in table}
    injected = {inj[0] for inj in INJECTIONS} | set(NOT_INJECTABLE_DIAG)
    missing = set(bits) - injected
    if missing:
        raise Failure(f"{DIAG_C}: faults without an injection in tools/fault_matrix.py: {', '.join(sorted(missing))}")
    unknown = {inj[0] for inj in INJECTIONS if inj[0] is not None} - set(bits)
    if unknown:
        raise Failure(f"tools/fault_matrix.py: rows name faults the table does not have: {', '.join(sorted(unknown))}")
    why_not = [inj[1] for inj in INJECTIONS if not set(BRAKING) <= set(row_scenarios(inj)) and inj[1] not in NOT_ON]
    if why_not:
        raise Failure(f"tools/fault_matrix.py: rows left out of a scenario without a reason in NOT_ON: "
                      f"{', '.join(why_not)}")
    ftti, modes = safety_concept()
    _, _, problems = coverage(modes)
    if problems:
        raise Failure(f"{MODES_TOML}: failure modes neither injected nor explained: {'; '.join(problems)}")
    out.mkdir(parents=True, exist_ok=True)
    keys = out / "matrix.keys.toml"
    secoc_keys.generate(keys, overwrite=True)
    work = []
    for sc, (sc_args, kind) in SCENARIOS.items():
        tag = _tag(sc)
        if kind == "cycle":
            # Find the braking phase, then run only up to the end of the judged window.
            onset = udds_onset(run(sil, out, f"find_{tag}", sc_args + ["--max-time", "400"])[1])
            t = round(onset + UDDS_SETTLE_S, 3)
            sc_args = sc_args + ["--max-time", f"{t + RECOVERY_S + WINDOW_S + 1.0:g}"]
        elif kind == "drive":
            onset = t = udds_drive_time(*run(sil, out, f"find_{tag}", sc_args + ["--max-time", "60"])[1:])
            sc_args = sc_args + ["--max-time", f"{t + RECOVERY_S + WINDOW_S + 1.0:g}"]
        else:
            onset, t = 0.0, Z_INJECT_S
        run(sil, out, f"base_{tag}", sc_args)
        run(sil, out, f"base_{tag}_inproc", sc_args + ["--link", "inproc"])
        z = sc_args[sc_args.index("--brake-z") + 1] if "--brake-z" in sc_args else None
        # The clean run itself, judged from its braking onset against the driver (no distance: it is
        # the reference); while accelerating there is no braking to judge.
        if kind != "drive":
            work.append({"sil": sil, "out": str(out), "tag": f"{tag}_no_fault", "args": sc_args, "baseline": True,
                         "base_summary": str(out / f"base_{tag}.json"), "name": None, "label": NO_FAULT,
                         "scenario": sc, "kind": kind, "t_inject_s": onset, "z": z, "bit": None, "reaction": [],
                         "wheels": (), "ftti_ms": None, "table": table})
        for inj in INJECTIONS:
            if sc not in row_scenarios(inj):
                continue
            name, label, inj_args = inj[0], inj[1], inj[2]
            args = [a.replace("{t}", f"{t:g}").replace("{keys}", str(keys)) for a in inj_args]
            if "--key-file" in args:
                # Runs go in parallel: each keeps its senders' freshness in its own folder.
                args += ["--freshness-dir", str(out / f"freshness_{tag}_{_tag(label)}")]
            wheels = tuple(w for a in args for p, ws in FAULT_WHEELS.items() if a.startswith(p) for w in ws)
            work.append({"sil": sil, "out": str(out), "tag": f"{tag}_{_tag(label)}", "args": sc_args + args,
                         "base_summary": str(out / f"base_{tag}{'_inproc' if '--link' in args else ''}.json"),
                         "name": name, "label": label, "scenario": sc, "kind": kind, "t_inject_s": t, "z": z,
                         "bit": bits.get(name), "reaction": reactions.get(name, []), "wheels": wheels,
                         "ftti_ms": row_ftti_ms(inj, modes, ftti), "table": table})
    results: list[dict] = [None] * len(work)  # type: ignore[list-item]
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        futs = {pool.submit(_job, w): i for i, w in enumerate(work)}
        done = 0
        for fut, i in futs.items():
            results[i] = fut.result()  # a run's Failure ends the matrix (exit 2)
            done += 1
            if progress:
                r = results[i]
                progress(f"fault-matrix: {done}/{len(work)} {r['scenario']} {r['label']}: "
                         f"{'pass' if r['ok'] else 'FAIL'}")
    return table, results


def render_table(table: list[dict], tick_us: int) -> str:
    """The diagnostics table of firmware/diag.c as markdown (the TABLE_BEGIN block);
    tick_us: the calibrations' controller period the tick counts are in."""
    lines = ["### Diagnostics table (`firmware/diag.c`)", "",
             f"| id | fault | severity | reaction | latched | debounce / heal ({tick_us / 1000:g} ms ticks) |",
             "|---|---|---|---|---|---|"]
    for d in table:
        lines.append(f"| {d['id']} | `{d['name']}`: {d['what']} | {d['severity']} | {d['reaction']} | "
                     f"{'yes' if d['latched'] else 'no'} | {d['debounce']} / {d['heal'] if not d['latched'] else '-'} |")
    return "\n".join(lines) + "\n"


CHECK_TEXT = {"reported": "not reported", "within_ftti": "detected after the FTTI", "reaction": "reaction broken",
              "force": "force outside the band", "stop": "stop beyond the bound", "abs_stop": "stop over 110 %",
              "no_lock": "wheel locked", "curve_i": "above curve I"}


def render(results: list[dict]) -> str:
    """The injected runs as markdown (the BEGIN block)."""
    _, modes = safety_concept()
    _, planned, _ = coverage(modes)
    n_ok = sum(r["ok"] for r in results)
    lines = ["### Injected (`make fault-matrix`)", "",
             f"{len(results)} rows, {n_ok} pass, {len(results) - n_ok} fail.", "",
             "Detected: from injection to the first tick the fault is active, against the FTTI of the mode's "
             "hazards. Excess: the largest deviation of the applied braking force from the driver's demand "
             "(z_driver m g; for a push-through, the driver's pressure through the hydraulics times the "
             "calipers' gains) beyond the hydraulics' lag and rate limit, from 100 ms after detection for 1 s, "
             "in % of the demand (limit 5 %). Stop: the faulted stop, the no-fault stop + v_f t_r it may reach "
             "(ABS: and 110 % of v0^2 / (2 mu g)). Reaction: the table's reaction bits on every tick from one "
             "after detection.", "",
             "| fault | injected as | scenario | detected (FTTI) | excess | stop / allowed | reaction | result |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        det = (f"{r['detect_ms']:.0f} ms" if r["detect_ms"] is not None else
               ("not reported" if r["fault"] != "-" else ("-" if r["label"] == NO_FAULT else "no diagnostic")))
        det += f" ({r['ftti_ms']} ms)" if r["ftti_ms"] is not None else ""
        exc = f"{r['excess_pct']:.2f} %" if r["excess_pct"] is not None else "-"
        stop = "-"
        if r["stop_m"] is not None:
            stop = f"{r['stop_m']:.1f} / {r['stop_allowed_m']:.1f} m"
            if r["abs_limit_m"] is not None:
                stop += f", {r['abs_limit_m']:.1f} m; lock {1000 * r['wheel_lock_max_s']:.0f} ms"
        react = "held" if r["checks"].get("reaction") else ("-" if "reaction" not in r["checks"] else
                                                            "**" + r["reaction_broken"][0] + "**")
        why = ", ".join(CHECK_TEXT[k] for k, v in r["checks"].items() if not v)
        lines.append(f"| `{r['fault']}` | {r['label']} | {r['scenario']} | {det} | {exc} | {stop} | {react} | "
                     f"{'pass' if r['ok'] else '**FAIL**: ' + why} |")
    lines += ["", "#### Rows left out of a scenario", "", "| injected as | runs on | why not the others |",
              "|---|---|---|"]
    for inj in INJECTIONS:
        if not set(BRAKING) <= set(row_scenarios(inj)):
            why = NOT_ON.get(inj[1], "**no reason given**")
            lines.append(f"| {inj[1]} | {', '.join(row_scenarios(inj))} | {why} |")
    lines.append("")
    lines += ["#### Diagnostics no SIL fault raises", "", "| fault | why, and what covers it |", "|---|---|"]
    for name, why in NOT_INJECTABLE_DIAG.items():
        lines.append(f"| `{name}` | {why} |")
    lines += ["", "#### Failure modes not injected", "", "| item | failure mode | why, and what covers it |",
              "|---|---|---|"]
    for (item, what), why in NOT_INJECTABLE.items():
        lines.append(f"| {item} | {what} | {why} |")
    for m in planned:
        lines.append(f"| {m['item']} | {m['what']} | planned mechanism ({m['mechanism']}): its row comes with its "
                     f"diagnostic; `{mode_kind(m)}` injects it |")
    return "\n".join(lines) + "\n"


def write_table(doc: Path) -> bool:
    """Rewrite only the diagnostics-table block of doc from the firmware (no SIL run)."""
    try:
        text = render_table(diag_table(), firmware.tick_us(ROOT))
    except firmware.FirmwareError as exc:
        raise Failure(str(exc)) from None
    return replace_block(doc, TABLE_BEGIN, TABLE_END, text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sil", default=str(ROOT / "build" / "host" / "sil"))
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "fault_matrix")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "FAULT_MATRIX.md",
                    help="document whose marked blocks are replaced ('' for none)")
    ap.add_argument("--table-only", action="store_true",
                    help="rewrite only the diagnostics-table block of --doc from the firmware, no SIL run")
    ap.add_argument("--jobs", type=int, default=2, help="runs in parallel (default 2)")
    args = ap.parse_args(argv)
    if args.table_only:
        try:
            if not (str(args.doc) and args.doc.is_file() and write_table(args.doc)):
                print(f"fault-matrix: {args.doc}: no document with {TABLE_BEGIN} ... {TABLE_END}", file=sys.stderr)
                return 2
        except Failure as exc:
            print(f"fault-matrix: {exc}", file=sys.stderr)
            return 2
        print(f"{args.doc}: diagnostics table rewritten")
        return 0
    if not os.access(args.sil, os.X_OK):
        print(f"fault-matrix: {args.sil}: not built (run make)", file=sys.stderr)
        return 2
    if not (CYCLES_DIR / "udds.csv").is_file():
        print(f"fault-matrix: {CYCLES_DIR / 'udds.csv'}: missing cycle", file=sys.stderr)
        return 2
    try:
        table, results = matrix(args.sil, args.out, progress=lambda m: print(m, file=sys.stderr, flush=True),
                                jobs=args.jobs)
        table_text = render_table(table, firmware.tick_us(ROOT))
    except (Failure, firmware.FirmwareError) as exc:
        print(f"fault-matrix: {exc}", file=sys.stderr)
        return 2
    text = render(results)
    write_atomic(args.out / "fault_matrix.md", table_text + "\n" + text)
    write_atomic(args.out / "results.json", json.dumps({"table": table, "results": results}, indent=1) + "\n")
    if str(args.doc) and args.doc.is_file():
        replace_block(args.doc, TABLE_BEGIN, TABLE_END, table_text)
        replace_block(args.doc, BEGIN, END, text)
    bad = [r for r in results if not r["ok"]]
    print(f"{args.out}/fault_matrix.md: {len(results)} runs, {len(bad)} failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
