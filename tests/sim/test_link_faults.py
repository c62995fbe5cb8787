# SPDX-License-Identifier: MIT
"""Faults over the LCM link, with the case table and checks of
tests/sim/link_fault_cases.py (tools/vcan_vm.py runs the same over vcan).

Injected faults: the plant side injects bad frames into what it sends to the
separate build/host/brake_ecu process (sil --link-fault). The ECU keeps
running, counts each error in VCU_E2E_COUNTERS, and reacts as documented
(firmware/ecu.h): frames below the 4-period timeout are dropped and the last
values held; a timeout turns regen off and the hydraulic make-up takes over.
Braking never falls below what the no-fault run applies by more than the regen
lost, that deficit decays with the hydraulic lag (impulse <= lost force x
60 ms, 1.5 x the plant's 40 ms hydraulic lag), and 5 hydraulic lags (200 ms)
after the timeout the applied braking is within 1 % of the demand.

Plant killed mid-brake (--timing realtime): judged from the ECU's own record,
the ECU keeps stepping, every message times out after 4 periods and is counted
once, regen is off, no traction is commanded and the hydraulic requests hold
the last braking demand.

Driver demand lost while accelerating: from the DRIVER_DEMAND timeout on, no
traction torque and the speed stops rising (tests/sim/test_demand_loss.py has
the UDDS case over the in-process link)."""
import os

import pytest

import link_fault_cases as cases

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIL = os.path.join(ROOT, "build", "host", "sil")
LINK = ["--link", "lcm"]


def run(tmp_path, fault):
    try:
        return cases.run_fault(SIL, LINK, str(tmp_path), fault, timeout_s=120)
    except cases.RunError as e:
        pytest.fail(str(e))


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    return run(tmp_path_factory.mktemp("none"), None)


@pytest.mark.parametrize("fault,want", cases.COUNT_CASES)
def test_link_fault_counted_by_ecu(tmp_path, baseline, fault, want):
    counts, rows = run(tmp_path, fault)
    assert cases.count_failures(counts, rows, want, baseline[1]) == []


@pytest.mark.parametrize("fault,lost_cols", cases.TAKEOVER_CASES)
def test_link_fault_timeout_hydraulic_takes_over_within_transient(tmp_path, baseline, fault, lost_cols):
    _, rows = run(tmp_path, fault)
    assert cases.takeover_failures(baseline[1], rows, lost_cols) == []


@pytest.mark.parametrize("args,t_stop_s", cases.DEMAND_CASES)
def test_link_demand_stop_accelerating_traction_zero_from_timeout(tmp_path, args, t_stop_s):
    try:
        ctrl, trace = cases.run_demand_stop(SIL, LINK, str(tmp_path), args, t_stop_s, timeout_s=120)
    except cases.RunError as e:
        pytest.fail(str(e))
    fig = {}
    assert cases.demand_loss_failures(ctrl, trace, t_stop_s, float("inf"), fig) == [], fig


def test_link_plant_killed_mid_brake_ecu_times_out_regen_off_holds_demand_then_push_through(tmp_path):
    fails, fig = cases.plant_kill(SIL, LINK, str(tmp_path))
    assert fails == [], f"{fails} (figures {fig})"
    assert fig["regen_at_kill_N"] >= cases.KILL_MIN_REGEN_N


def test_plant_kill_failures_detect_regen_left_on():
    """The plant-kill checks can fail: a record whose regen stays on after the timeout is rejected."""
    head = {"plant_tick": 0, "plant_ticks_new": 1, "rx_frames": 7, "rx_ok_mask": (1 << cases.rx_messages()) - 1,
            "timeout_mask": 0, "crc_errors": 0,
            "counter_errors": 0, "dlc_errors": 0, "timeouts": 0, "unknown_ids": 0, "mode": 1,
            "force_demand_N": 3000, "force_regen_front_N": 1000, "force_regen_rear_N": 0,
            "force_hyd_front_N": 1500, "force_hyd_rear_N": 500, "motor_torque_front_mNm": -20000,
            "motor_torque_rear_mNm": 0, "hyd_pressure_front_kPa": 1150, "hyd_pressure_rear_kPa": 1150,
            "hyd_push_through": 0}
    rows = [dict(head, ecu_time_us=0)]
    for k in range(1, cases.OBSERVE_PERIODS + 2):
        timed = k * 5000 >= cases.TIMEOUT_US
        n_rx = cases.rx_messages()
        r = dict(head, ecu_time_us=k * 5000, plant_ticks_new=0, rx_frames=0, rx_ok_mask=0,
                 timeout_mask=(1 << n_rx) - 1 if timed else 0, timeouts=n_rx if timed else 0)
        if k * 5000 >= cases.TIMEOUT_US + cases.demand_hold_us():
            r.update(hyd_push_through=1, force_hyd_front_N=0, force_hyd_rear_N=0, hyd_pressure_front_kPa=0,
                     hyd_pressure_rear_kPa=0)
        rows.append(r)
    fails = cases.plant_kill_failures(rows, {})
    assert fails and "regen still commanded" in fails[0]


def _kill_record(t_first_us, t_all_us, early_us=0):
    """A plant-kill ECU record: the last tick's first message (bit 0) arrives at t_first_us, the others
    and the tick frame at t_all_us; each message times out TIMEOUT_US after its own frame (early_us
    sooner), from then regen is off and the hydraulics hold the demand."""
    n_rx = cases.rx_messages()
    all_rx = (1 << n_rx) - 1
    g_front, g_rear = cases.hyd_gains_N_per_kPa()
    demand = 3000
    kPa = int(demand / (g_front + g_rear)) + 1
    base = {"plant_tick": 0, "plant_ticks_new": 0, "rx_frames": 0, "rx_ok_mask": 0, "timeout_mask": 0,
            "crc_errors": 0, "counter_errors": 0, "dlc_errors": 0, "timeouts": 0, "unknown_ids": 0, "mode": 1,
            "force_demand_N": demand, "force_regen_front_N": 1000, "force_regen_rear_N": 0,
            "force_hyd_front_N": 1500, "force_hyd_rear_N": 500, "motor_torque_front_mNm": -20000,
            "motor_torque_rear_mNm": 0, "hyd_pressure_front_kPa": 1150, "hyd_pressure_rear_kPa": 1150,
            "hyd_push_through": 0}
    hold_us = cases.demand_hold_us()
    rows = [dict(base, ecu_time_us=-5000, plant_ticks_new=1, rx_frames=n_rx + 1, rx_ok_mask=all_rx)]
    t = 0
    t_timeout = None
    while t_timeout is None or t < t_timeout + hold_us + 2 * cases.TIMEOUT_US:
        r = dict(base, ecu_time_us=t)
        if t == t_first_us:
            r.update(rx_frames=1, rx_ok_mask=1)
        if t == t_all_us:
            r.update(rx_frames=n_rx, rx_ok_mask=all_rx & ~1, plant_ticks_new=1)
        mask = (1 if t >= t_first_us + cases.TIMEOUT_US - early_us else 0) | \
               (all_rx & ~1 if t >= t_all_us + cases.TIMEOUT_US - early_us else 0)
        r.update(timeout_mask=mask, timeouts=bin(mask).count("1"))
        if mask and t_timeout is None:
            t_timeout = t
        if t_timeout is not None and t - t_timeout >= hold_us:
            r.update(hyd_push_through=1, force_hyd_front_N=0, force_hyd_rear_N=0, hyd_pressure_front_kPa=0,
                     hyd_pressure_rear_kPa=0, force_regen_front_N=0, motor_torque_front_mNm=0)
        elif mask == all_rx:
            r.update(force_regen_front_N=0, motor_torque_front_mNm=0, force_hyd_front_N=2500,
                     hyd_pressure_front_kPa=kPa, hyd_pressure_rear_kPa=kPa)
        rows.append(r)
        t += 1000
    return rows


def test_plant_kill_failures_last_tick_straddling_periods_passes():
    """A loaded plant whose last tick's frames straddle 7 ms: the first message times out 20 ms after
    its own frame, 13 ms after the tick frame; that is the ECU doing its job, not an early timeout."""
    fig = {}
    assert cases.plant_kill_failures(_kill_record(0, 7000), fig) == []
    assert fig["last_frames_spread_us"] == 7000


def test_plant_kill_failures_timeout_before_20ms_rejected():
    """A message that times out 19 ms after its own last valid frame is rejected."""
    fails = cases.plant_kill_failures(_kill_record(0, 7000, early_us=1000), {})
    assert fails and "before 20 ms" in fails[0]
