/* SPDX-License-Identifier: MIT */
#include <stddef.h>
#include <string.h>

#include "../fakes/calib_fixture.h"
#include "../fakes/fake_car.h"
#include "../fakes/fake_hal.h"
#include "app.h"
#include "calib_check.h"
#include "can_msgs.h"
#include "diag.h"
#include "e2e.h"
#include "fxp.h"
#include "unity.h"

#define TICK_US 5000u
#define DEMAND_BIT (1u << CAN_MSGS_RX_DRIVER_DEMAND)

static brake_calib_t cal;
static app_t app;
static brake_inputs_t bus;                  /* the signals every queued bus frame carries */
static uint8_t counter[CAN_MSGS_RX_COUNT];  /* alive counters of the queued bus frames */

void setUp(void)
{
    fake_hal_reset();
    cal = calib_fixture_ma2020();
    cal.crc32 = calib_check_crc32(&cal); /* over this copy's bytes */
    (void)memset(&app, 0xA5, sizeof app); /* app_init must not rely on a zeroed record */
    (void)memset(counter, 0, sizeof counter);
    bus = fake_car_braking_60kmh(); /* 60 km/h, z about 0.2, healthy motors and battery */
}
void tearDown(void) {}

/* Queue one bus frame of received message idx carrying bus's signals. */
static void queue_rx(unsigned idx)
{
    hal_can_frame_t f;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_rx(idx, &bus, counter[idx], &f));
    counter[idx] = e2e_counter_next(counter[idx]);
    TEST_ASSERT_EQUAL_INT(HAL_OK, fake_hal_rx_push(&f));
}

/* Queue every received message except those in skip_mask (bit CAN_MSGS_RX_*). */
static void queue_all_rx(uint32_t skip_mask)
{
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        if ((skip_mask & (1u << i)) == 0u) {
            queue_rx(i);
        }
    }
}

static void init_ok(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_init(&app, &cal));
    fake_hal_reset(); /* the record then holds the ticks only */
}

/* ---------------------------------------------------------------- app_init */

static void test_app_init_null_returns_err_null(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, app_init(NULL, &cal));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, app_init(&app, NULL));
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.log_count); /* the board is not touched */
}

static void test_app_init_tick_refused_returns_err_tick_nothing_started(void)
{
    fake_hal.tick_start_rc = HAL_ERR_RANGE;
    app_t before;
    (void)memcpy(&before, &app, sizeof before);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_TICK, app_init(&app, &cal));
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.tick_start_calls);
    TEST_ASSERT_EQUAL_UINT32(cal.tick_us, fake_hal.tick_start_us);
    /* hal_tick_start was the only call: no frame, lamp, kick or tick */
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.log_count);
    /* the ECU was not reset either */
    TEST_ASSERT_EQUAL_MEMORY(&before.ecu, &app.ecu, sizeof app.ecu);
}

static void test_app_init_bad_calib_returns_err_calib(void)
{
    cal.beta_b_q15 = 40000; /* above 1.0: rejected by the calibration check */
    cal.crc32 = calib_check_crc32(&cal); /* a good CRC: the content check must reject it */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, app_init(&app, &cal));
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.kicks);
}

static void test_app_init_good_calib_starts_tick_at_calib_period_returns_ok(void)
{
    cal.tick_us = 10000u;
    cal.crc32 = calib_check_crc32(&cal);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_init(&app, &cal));
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.tick_start_calls);
    TEST_ASSERT_EQUAL_UINT32(10000u, fake_hal.tick_start_us);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.log_count); /* ticks come from app_run, not init */
    TEST_ASSERT_EQUAL_UINT32(0u, app.now_us);
    TEST_ASSERT_EQUAL_UINT32(0u, app.rx_frames);
    TEST_ASSERT_EQUAL_UINT8(0u, app.demand_counter);
    TEST_ASSERT_EQUAL_HEX8(0u, app.ecu.received_mask); /* the ECU was reset over the 0xA5 fill */
}

/* ---------------------------------------------------------------- app_tick */

static void test_app_tick_null_returns_err_null(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, app_tick(NULL, 0u));
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.log_count);
}

static void test_app_tick_every_received_frame_reaches_ecu(void)
{
    init_ok();
    queue_all_rx(0u);
    hal_can_frame_t unknown = {.id = 0x7FFu, .dlc = 8u};
    TEST_ASSERT_EQUAL_INT(HAL_OK, fake_hal_rx_push(&unknown));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, 0u));
    TEST_ASSERT_EQUAL_size_t(fake_hal.rx_count, fake_hal.rx_next); /* the queue was drained */
    TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_RX_COUNT + 1u, app.rx_frames);
    TEST_ASSERT_EQUAL_UINT32(1u, app.ecu.unknown_ids);
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        TEST_ASSERT_EQUAL_UINT32(1u, app.ecu.rx[i].ok_frames);
    }
    TEST_ASSERT_EQUAL_HEX8(0xFFu, app.ecu.received_mask);
    TEST_ASSERT_EQUAL_HEX16(0u, app.ecu.timeout_mask);
    TEST_ASSERT_EQUAL_INT32(bus.bms_soc_permille, app.ecu.last.bms_soc_permille);
    TEST_ASSERT_EQUAL_UINT32(0u, app.now_us);
}

static void test_app_tick_local_demand_packed_and_accepted_counter_advances(void)
{
    init_ok();
    fake_hal.demand_rc = HAL_OK;
    fake_hal.demand_pedal_permille = 420;
    fake_hal.demand_pedal_b_permille = 417;
    fake_hal.demand_mcp_kPa = 1234;
    /* 20 ticks: past the counter's wrap at E2E_COUNTER_MOD, every frame in sequence */
    for (uint32_t k = 0u; k < 20u; k++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, k * TICK_US));
    }
    const e2e_rx_t *rx = &app.ecu.rx[CAN_MSGS_RX_DRIVER_DEMAND];
    TEST_ASSERT_EQUAL_UINT32(20u, rx->ok_frames);
    TEST_ASSERT_EQUAL_UINT32(0u, rx->crc_errors + rx->dlc_errors + rx->repeated_errors + rx->sequence_errors);
    TEST_ASSERT_EQUAL_UINT32(19u * TICK_US, rx->last_ok_us);
    TEST_ASSERT_EQUAL_UINT8(20u % E2E_COUNTER_MOD, app.demand_counter);
    TEST_ASSERT_EQUAL_INT32(420, app.ecu.last.brake_pedal_permille);
    TEST_ASSERT_EQUAL_INT32(417, app.ecu.last.brake_pedal_b_permille);
    TEST_ASSERT_EQUAL_INT32(1234, app.ecu.last.master_cyl_pressure_kPa);
    TEST_ASSERT_EQUAL_UINT32(0u, app.rx_frames); /* the local frame is not a received one */
    TEST_ASSERT_EQUAL_UINT32(20u, fake_hal.demand_calls);
    TEST_ASSERT_EQUAL_HEX16(0u, app.ecu.timeout_mask & DEMAND_BIT);
}

/* One accepted local demand frame at 0, then the board's answer is rc: the
 * DRIVER_DEMAND message must time out exactly E2E_TIMEOUT_PERIODS ticks later. */
static void demand_absent_times_out(int rc)
{
    init_ok();
    fake_hal.demand_rc = HAL_OK;
    fake_hal.demand_pedal_permille = 300;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, 0u));
    TEST_ASSERT_EQUAL_HEX16(0u, app.ecu.timeout_mask & DEMAND_BIT);
    fake_hal.demand_rc = rc;
    for (uint32_t k = 1u; k < E2E_TIMEOUT_PERIODS; k++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, k * TICK_US));
        TEST_ASSERT_EQUAL_HEX16(0u, app.ecu.timeout_mask & DEMAND_BIT);
    }
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, E2E_TIMEOUT_PERIODS * TICK_US));
    TEST_ASSERT_EQUAL_HEX16(DEMAND_BIT, app.ecu.timeout_mask & DEMAND_BIT);
    TEST_ASSERT_EQUAL_UINT32(1u, app.ecu.rx[CAN_MSGS_RX_DRIVER_DEMAND].ok_frames);
    TEST_ASSERT_EQUAL_UINT32(1u, app.ecu.rx[CAN_MSGS_RX_DRIVER_DEMAND].timeouts);
    TEST_ASSERT_EQUAL_UINT8(1u, app.demand_counter); /* no frame was built after the first */
    TEST_ASSERT_EQUAL_UINT32(E2E_TIMEOUT_PERIODS + 1u, fake_hal.kicks); /* the loop kept ticking */
}

static void test_app_tick_board_without_demand_sensors_demand_times_out_after_timeout_periods(void)
{
    demand_absent_times_out(HAL_ERR_CHANNEL);
}

static void test_app_tick_demand_conversion_failed_demand_times_out_after_timeout_periods(void)
{
    demand_absent_times_out(HAL_ERR_IO);
}

static void test_app_tick_all_frames_received_every_tx_frame_sent_once_in_tx_order(void)
{
    init_ok();
    /* The reference: a second ECU fed the same frames and stepped at the same times. */
    ecu_t ref;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_init(&ref, &cal));
    hal_can_frame_t ref_tx[CAN_MSGS_TX_COUNT];
    for (uint32_t k = 0u; k < 3u; k++) {
        fake_hal_reset();
        queue_all_rx(0u);
        const uint32_t now = k * TICK_US;
        for (size_t j = 0u; j < fake_hal.rx_count; j++) {
            TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&ref, &fake_hal.rx[j], now));
        }
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&ref, now, NULL, ref_tx));
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, now));
        /* Every frame due this tick (VCU_CALIB_ID only at the first: once a second). */
        uint32_t sent = 0u;
        for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
            if (!ecu_tx_due(&ref_tx[i])) {
                TEST_ASSERT_EQUAL_UINT(CAN_MSGS_TX_VCU_CALIB_ID, i);
                continue;
            }
            TEST_ASSERT_EQUAL_INT(i, can_msgs_tx_index(fake_hal.sent[sent].id));
            TEST_ASSERT_EQUAL_MEMORY(&ref_tx[i], &fake_hal.sent[sent], sizeof ref_tx[i]);
            sent++;
        }
        TEST_ASSERT_EQUAL_UINT32(k == 0u ? CAN_MSGS_TX_COUNT : CAN_MSGS_TX_COUNT - 1u, sent);
        TEST_ASSERT_EQUAL_UINT32(sent, fake_hal.send_calls);
    }
}

static void test_app_tick_mailbox_full_still_offers_every_frame_returns_ok(void)
{
    init_ok();
    fake_hal.send_rc = HAL_ERR_BUSY;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, 0u));
    TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_TX_COUNT, fake_hal.send_calls);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.kicks);
}

static void test_app_tick_pedal_pressed_then_released_lamp_follows_outputs(void)
{
    init_ok();
    /* pedal pressed: lit */
    uint32_t now = 0u;
    for (uint32_t k = 0u; k < 5u; k++) {
        queue_all_rx(0u);
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, now));
        now += TICK_US;
    }
    TEST_ASSERT_TRUE(app.out.brake_lamp_on);
    TEST_ASSERT_TRUE(fake_hal.lamp_on);
    /* pedal released, no regen left: off within a few ticks, and the lamp with it */
    bus.brake_pedal_permille = 0;
    bus.brake_pedal_b_permille = 0;
    bus.master_cyl_pressure_kPa = 0;
    bus.motor_regen_avail_front_mNm = 0;
    bus.motor_regen_avail_rear_mNm = 0;
    for (uint32_t k = 0u; k < 50u; k++) {
        queue_all_rx(0u);
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, now));
        now += TICK_US;
        TEST_ASSERT_EQUAL(app.out.brake_lamp_on, fake_hal.lamp_on);
    }
    TEST_ASSERT_FALSE(app.out.brake_lamp_on);
    TEST_ASSERT_FALSE(fake_hal.lamp_on);
    TEST_ASSERT_EQUAL_UINT32(55u, fake_hal.lamp_calls); /* once per tick */
}

static void test_app_tick_with_or_without_frames_one_watchdog_kick_per_tick(void)
{
    init_ok();
    for (uint32_t k = 0u; k < 7u; k++) {
        /* with and without bus traffic: the kick does not depend on the inputs */
        if ((k % 2u) == 0u) {
            queue_all_rx(0u);
        }
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, k * TICK_US));
        TEST_ASSERT_EQUAL_UINT32(k + 1u, fake_hal.kicks);
    }
}

static void test_app_tick_frames_and_local_demand_calls_hal_in_loop_order(void)
{
    init_ok();
    queue_rx(CAN_MSGS_RX_BMS_STATE);
    fake_hal.demand_rc = HAL_OK;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, 0u));
    /* frames in until the queue is empty, local demand, execution faults,
     * frames out, lamp, execution faults after the step, kick, done */
    fake_hal_call_t want[2u + 2u + CAN_MSGS_TX_COUNT + 4u];
    size_t n = 0u;
    want[n++] = FAKE_HAL_CALL_CAN_RECEIVE;
    want[n++] = FAKE_HAL_CALL_CAN_RECEIVE;
    want[n++] = FAKE_HAL_CALL_DEMAND_READ;
    want[n++] = FAKE_HAL_CALL_EXEC_FAULTS;
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        want[n++] = FAKE_HAL_CALL_CAN_SEND;
    }
    want[n++] = FAKE_HAL_CALL_LAMP_SET;
    want[n++] = FAKE_HAL_CALL_EXEC_FAULTS;
    want[n++] = FAKE_HAL_CALL_WATCHDOG_KICK;
    want[n++] = FAKE_HAL_CALL_TICK_DONE;
    TEST_ASSERT_EQUAL_UINT32(n, fake_hal.log_count);
    TEST_ASSERT_EQUAL_INT_ARRAY(want, fake_hal.log, n);
}

static void test_app_tick_tick_done_failed_returns_err_io(void)
{
    init_ok();
    fake_hal.tick_done_rc = HAL_ERR_IO;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_IO, app_tick(&app, 0u));
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.tick_done_calls);
    TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_TX_COUNT, fake_hal.send_calls); /* the tick itself was complete */
}

/* ------------------------------------------------- execution integrity */

static void test_app_init_calib_crc_wrong_returns_err_calib_nothing_started(void)
{
    cal.crc32 ^= 1u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, app_init(&app, &cal));
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.log_count); /* no tick, no watchdog */
}

static void test_app_init_calib_one_byte_flipped_returns_err_calib(void)
{
    ((uint8_t *)&cal)[offsetof(brake_calib_t, beta_b_q15)] ^= 0x01u; /* still a valid calibration */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, calib_check(&cal));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, app_init(&app, &cal));
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.tick_start_calls);
}


/* The start-up safe state (app.h): nothing started, and the outputs the
 * diagnostic and the push-through. */
static void assert_calib_safe_state(uint8_t fault)
{
    TEST_ASSERT_EQUAL_UINT8(fault, app.calib_fault);
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.tick_start_calls);
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.kicks);
    TEST_ASSERT_TRUE(app.out.hyd_push_through);
    TEST_ASSERT_EQUAL_INT32(0, app.out.motor_torque_front_mNm);
    TEST_ASSERT_EQUAL_INT32(0, app.out.motor_torque_rear_mNm);
    TEST_ASSERT_EQUAL_INT32(0, app.out.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_INT32(0, app.out.hyd_pressure_rear_kPa);
    TEST_ASSERT_EQUAL_UINT32(DIAG_BIT(DIAG_ID_EXEC), app.out.diag_active_mask);
    TEST_ASSERT_EQUAL_UINT32(DIAG_BIT(DIAG_ID_EXEC), app.out.diag_latched_mask);
    TEST_ASSERT_EQUAL_UINT8(DIAG_ID_EXEC, app.out.diag_occ_id);
    TEST_ASSERT_EQUAL_UINT16(1u, app.out.diag_occ_count);
    TEST_ASSERT_TRUE((app.out.diag_flags & BRAKE_DIAG_CALIB_INVALID) != 0u);
    /* The table's reaction of the fault it reports is the safe state. */
    TEST_ASSERT_TRUE((diag_reactions(app.out.diag_active_mask) & DIAG_REACT_SAFE_STATE) != 0u);
}

static void test_app_init_calib_crc_wrong_safe_state_exec_diag(void)
{
    ((uint8_t *)&cal)[offsetof(brake_calib_t, beta_b_q15)] ^= 0x04u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, app_init(&app, &cal));
    assert_calib_safe_state(CALIB_IMAGE_CRC);
}

static void test_app_init_calib_layout_other_safe_state_exec_diag(void)
{
    cal.layout_version = (uint16_t)(CALIB_LAYOUT_VERSION + 1u);
    cal.crc32 = calib_check_crc32(&cal); /* sealed, but not this firmware's layout */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, app_init(&app, &cal));
    assert_calib_safe_state(CALIB_IMAGE_LAYOUT);
}

static void test_app_init_calib_no_magic_safe_state_exec_diag(void)
{
    (void)memset(&cal, 0xFF, sizeof cal); /* an erased flash sector */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CALIB, app_init(&app, &cal));
    assert_calib_safe_state(CALIB_IMAGE_MAGIC);
}

static void test_app_init_good_calib_fault_ok(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_init(&app, &cal));
    TEST_ASSERT_EQUAL_UINT8(CALIB_IMAGE_OK, app.calib_fault);
}

/* Ticks with the bus healthy, returning the kicks they made. */
static uint32_t run_ticks(uint32_t n, uint32_t *now)
{
    const uint32_t k0 = fake_hal.kicks;
    for (uint32_t k = 0u; k < n; k++) {
        queue_all_rx(0u);
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, *now));
        *now += TICK_US;
        /* The car slows as braked (the deceleration monitor checks it). */
        fake_car_follow(&cal, &app.out, TICK_US, &bus);
    }
    return fake_hal.kicks - k0;
}

static void test_app_tick_good_tick_kicks_no_exec_fault(void)
{
    init_ok();
    uint32_t now = 0u;
    TEST_ASSERT_EQUAL_UINT32(1u, run_ticks(1u, &now));
    TEST_ASSERT_TRUE(app.kicked);
    TEST_ASSERT_EQUAL_HEX32(0u, app.out.diag_active_mask & (DIAG_BIT(DIAG_ID_EXEC) | DIAG_BIT(DIAG_ID_CAN_BUS)));
}

static void test_app_tick_overrun_before_step_no_kick_exec_latched_safe_state(void)
{
    init_ok();
    uint32_t now = 0u;
    TEST_ASSERT_EQUAL_UINT32(3u, run_ticks(3u, &now));
    fake_hal.exec_events = HAL_EXEC_TICK_OVERRUN;
    TEST_ASSERT_EQUAL_UINT32(0u, run_ticks(1u, &now));
    TEST_ASSERT_EQUAL_HEX8(BRAKE_EXEC_TICK_OVERRUN, app.ecu.exec_fault_mask);
    TEST_ASSERT_NOT_EQUAL(0u, app.out.diag_latched_mask & DIAG_BIT(DIAG_ID_EXEC));
    /* latched: the safe state (regen handed over to the hydraulics, bridge.h)
     * and never another kick */
    TEST_ASSERT_EQUAL_UINT32(0u, run_ticks(100u, &now));
    TEST_ASSERT_NOT_EQUAL(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_EXEC));
    TEST_ASSERT_EQUAL_INT32(0, app.out.force_regen_front_N);
    TEST_ASSERT_EQUAL_INT32(0, app.out.force_regen_rear_N);
    TEST_ASSERT_TRUE(app.out.hyd_pressure_front_kPa > 0); /* the driver still brakes, hydraulically */
}

static void test_app_tick_overrun_during_step_this_tick_not_kicked_next_tick_exec(void)
{
    init_ok();
    uint32_t now = 0u;
    fake_hal.exec_events_late = HAL_EXEC_TICK_OVERRUN; /* comes while the step runs */
    TEST_ASSERT_EQUAL_UINT32(0u, run_ticks(1u, &now));
    TEST_ASSERT_FALSE(app.kicked);
    TEST_ASSERT_EQUAL_HEX32(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_EXEC)); /* not known to this step */
    TEST_ASSERT_EQUAL_UINT32(0u, run_ticks(1u, &now));
    TEST_ASSERT_NOT_EQUAL(0u, app.out.diag_latched_mask & DIAG_BIT(DIAG_ID_EXEC));
}

static void test_app_tick_step_failed_not_kicked(void)
{
    init_ok();
    uint32_t now = 0u;
    TEST_ASSERT_EQUAL_UINT32(1u, run_ticks(1u, &now));
    app.ecu.ctrl.calib = NULL; /* the controller refuses to step: BRAKE_ERR_CALIB */
    queue_all_rx(0u);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, now));
    TEST_ASSERT_FALSE(app.kicked);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.kicks);
    /* safe frames still go out (VCU_CALIB_ID in the first tick only: once a second) */
    TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_TX_COUNT * 2u - 1u, fake_hal.send_calls);
}

static void test_app_tick_calib_changed_in_flash_exec_latched_within_one_scan_no_kick(void)
{
    init_ok();
    uint32_t now = 0u;
    TEST_ASSERT_EQUAL_UINT32(2u, run_ticks(2u, &now));
    /* One byte of the calibration flips under the running controller. */
    ((uint8_t *)&cal)[offsetof(brake_calib_t, lamp_on_decel_mmps2)] ^= 0x10u;
    const uint32_t scan_ticks =
        (uint32_t)((offsetof(brake_calib_t, crc32) + CALIB_CHECK_SCAN_CHUNK_BYTES - 1u) / CALIB_CHECK_SCAN_CHUNK_BYTES);
    /* found at the latest at the end of the scan after the one under way */
    uint32_t k = 0u;
    while (!app.calib_crc_failed && k < 2u * scan_ticks) {
        (void)run_ticks(1u, &now);
        k++;
    }
    TEST_ASSERT_TRUE(app.calib_crc_failed);
    TEST_ASSERT_TRUE(k <= 2u * scan_ticks);
    /* The worst case (changed just after its chunk was scanned: two passes
     * less one tick), the latch and the safe frames' tick stay within the
     * 100 ms a change of deceleration may take (docs/SAFETY.md). */
    TEST_ASSERT_TRUE(((2u * scan_ticks) - 1u + 2u) * cal.tick_us <= 100000u);
    TEST_ASSERT_FALSE(app.kicked);
    TEST_ASSERT_NOT_EQUAL(0u, app.ecu.exec_fault_mask & BRAKE_EXEC_CALIB_CRC);
    TEST_ASSERT_NOT_EQUAL(0u, app.out.diag_latched_mask & DIAG_BIT(DIAG_ID_EXEC));
    TEST_ASSERT_EQUAL_UINT32(0u, run_ticks(5u, &now));
}

static void test_app_tick_good_calib_scanned_many_times_kicks_every_tick(void)
{
    init_ok();
    uint32_t now = 0u;
    TEST_ASSERT_EQUAL_UINT32(100u, run_ticks(100u, &now));
    TEST_ASSERT_TRUE(app.crc_scan.passes >= 2u);
    TEST_ASSERT_FALSE(app.calib_crc_failed);
}

static void test_app_tick_bus_off_regen_off_kicks_heals_after_clean_bus(void)
{
    init_ok();
    uint32_t now = 0u;
    (void)run_ticks(5u, &now);
    TEST_ASSERT_TRUE(app.out.force_regen_front_N + app.out.force_regen_rear_N > 0); /* braking on regen */
    fake_hal.exec_states = HAL_EXEC_BUS_OFF;
    const int32_t regen0_N = app.out.force_regen_front_N + app.out.force_regen_rear_N;
    TEST_ASSERT_EQUAL_UINT32(1u, run_ticks(1u, &now)); /* a bus fault is no reason to reset */
    TEST_ASSERT_EQUAL_HEX8(BRAKE_EXEC_BUS_OFF, app.ecu.exec_fault_mask);
    TEST_ASSERT_NOT_EQUAL(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_CAN_BUS));
    /* regen handed over to the hydraulics (bridge.h): never more than before, gone in 0.5 s */
    TEST_ASSERT_TRUE(app.out.force_regen_front_N + app.out.force_regen_rear_N <= regen0_N);
    TEST_ASSERT_EQUAL_UINT32(100u, run_ticks(100u, &now));
    TEST_ASSERT_EQUAL_INT32(0, app.out.force_regen_front_N);
    TEST_ASSERT_EQUAL_INT32(0, app.out.force_regen_rear_N);
    fake_hal.exec_states = 0u;
    /* the first tick still carries the bus-off read after the last step */
    (void)run_ticks(1u, &now);
    TEST_ASSERT_EQUAL_HEX8(BRAKE_EXEC_BUS_OFF, app.ecu.exec_fault_mask);
    const uint16_t heal = diag_table[DIAG_ID_CAN_BUS].heal_ticks;
    (void)run_ticks(heal - 1u, &now);
    TEST_ASSERT_EQUAL_HEX8(0u, app.ecu.exec_fault_mask);
    TEST_ASSERT_NOT_EQUAL(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_CAN_BUS));
    (void)run_ticks(1u, &now);
    TEST_ASSERT_EQUAL_HEX32(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_CAN_BUS));
}

static void test_app_tick_each_bus_fault_raises_can_bus(void)
{
    const uint32_t faults[] = {HAL_EXEC_RX_OVERFLOW, HAL_EXEC_BUS_OFF, HAL_EXEC_TX_ERROR};
    for (size_t i = 0u; i < sizeof faults / sizeof faults[0]; i++) {
        setUp();
        init_ok();
        uint32_t now = 0u;
        fake_hal.exec_events = faults[i];
        (void)run_ticks(1u, &now);
        TEST_ASSERT_NOT_EQUAL(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_CAN_BUS));
        TEST_ASSERT_EQUAL_HEX32(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_EXEC));
    }
}

static void test_app_tick_frame_not_sent_tx_error_next_tick(void)
{
    init_ok();
    uint32_t now = 0u;
    fake_hal.send_rc = HAL_ERR_BUSY;
    (void)run_ticks(1u, &now);
    TEST_ASSERT_EQUAL_HEX32(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_CAN_BUS));
    fake_hal.send_rc = HAL_OK;
    (void)run_ticks(1u, &now);
    TEST_ASSERT_NOT_EQUAL(0u, app.ecu.exec_fault_mask & BRAKE_EXEC_TX_ERROR);
    TEST_ASSERT_NOT_EQUAL(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_CAN_BUS));
}

/* The board's sensors for n ticks from *now, pedal B as given. */
static void local_demand_ticks(uint32_t n, uint32_t *now, int32_t pedal_b, int32_t mcp_kPa)
{
    fake_hal.demand_rc = HAL_OK;
    fake_hal.demand_pedal_permille = 300;
    fake_hal.demand_pedal_b_permille = pedal_b;
    fake_hal.demand_mcp_kPa = mcp_kPa;
    for (uint32_t k = 0u; k < n; k++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, *now));
        *now += TICK_US;
    }
}

static void test_app_tick_one_demand_sensor_out_of_range_only_that_source_excluded(void)
{
    init_ok();
    uint32_t now = 0u;
    local_demand_ticks(3u, &now, 300, 900);
    TEST_ASSERT_EQUAL_HEX8(0u, app.out.demand_excluded_mask);
    /* pedal B's wire breaks: the frame still comes, B reads "not available" */
    local_demand_ticks(1u, &now, HAL_SENSOR_INVALID, 900);
    TEST_ASSERT_EQUAL_INT32(BRAKE_SENSOR_INVALID, app.ecu.last.brake_pedal_b_permille);
    TEST_ASSERT_EQUAL_HEX8(1u << VOTE_SRC_PEDAL_B, app.out.demand_excluded_mask); /* at once, no debounce */
    TEST_ASSERT_NOT_EQUAL(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_DEMAND_SENSOR));
    TEST_ASSERT_EQUAL(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_DEMAND_LOST));
    TEST_ASSERT_EQUAL_UINT32(4u, app.ecu.rx[CAN_MSGS_RX_DRIVER_DEMAND].ok_frames);
    TEST_ASSERT_EQUAL_UINT32(0u, app.ecu.rx[CAN_MSGS_RX_DRIVER_DEMAND].timeouts);
}

static void test_app_tick_two_demand_sensors_out_of_range_demand_lost_at_once(void)
{
    init_ok();
    uint32_t now = 0u;
    local_demand_ticks(3u, &now, 300, 900);
    /* a common cause (the sensors' supply): only pedal A still reads */
    local_demand_ticks(1u, &now, HAL_SENSOR_INVALID, HAL_SENSOR_INVALID);
    TEST_ASSERT_NOT_EQUAL(0u, app.out.diag_active_mask & DIAG_BIT(DIAG_ID_DEMAND_LOST));
    TEST_ASSERT_EQUAL_UINT32(0u, app.ecu.rx[CAN_MSGS_RX_DRIVER_DEMAND].timeouts); /* no timeout: the frame says so */
}

static void test_app_tick_sensor_range_fault_alone_no_exec_fault_bits(void)
{
    init_ok();
    fake_hal.exec_states = HAL_EXEC_SENSOR_RANGE;
    uint32_t now = 0u;
    TEST_ASSERT_EQUAL_UINT32(1u, run_ticks(1u, &now));
    TEST_ASSERT_EQUAL_HEX8(0u, app.ecu.exec_fault_mask); /* it reaches the controller as an invalid reading */
}

/* ---------------------------------------------------------------- app_run */

static void test_app_run_null_returns_err_null(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, app_run(NULL));
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.log_count);
}

static void test_app_run_board_stops_returns_ok_after_its_ticks(void)
{
    init_ok();
    fake_hal.tick_wait_ok = 6u;
    fake_hal.tick_step_us = TICK_US;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_run(&app));
    TEST_ASSERT_EQUAL_UINT32(7u, fake_hal.tick_wait_calls); /* six ticks, then the stop */
    TEST_ASSERT_EQUAL_UINT32(6u, fake_hal.kicks);
    TEST_ASSERT_EQUAL_UINT32(6u, fake_hal.tick_done_calls);
    TEST_ASSERT_EQUAL_UINT32(6u * (CAN_MSGS_TX_COUNT - 1u) + 1u, fake_hal.send_calls); /* VCU_CALIB_ID once */
}

static void test_app_run_stopped_before_first_tick_returns_ok_no_tick(void)
{
    init_ok();
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_run(&app));
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.tick_wait_calls);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.log_count); /* no kick without a tick */
}

static void test_app_run_clock_across_wrap_ticks_at_hal_time_now_us(void)
{
    init_ok();
    fake_hal.now_us = 0xFFFFFFFFu - 2u * TICK_US; /* across the 2^32 us wrap */
    fake_hal.tick_wait_ok = 5u;
    fake_hal.tick_step_us = TICK_US;
    fake_hal.demand_rc = HAL_OK;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_run(&app));
    TEST_ASSERT_EQUAL_UINT32(fake_hal.now_us, app.now_us);
    TEST_ASSERT_EQUAL_UINT32(fake_hal.now_us, app.ecu.rx[CAN_MSGS_RX_DRIVER_DEMAND].last_ok_us);
    TEST_ASSERT_EQUAL_UINT32(5u, app.ecu.rx[CAN_MSGS_RX_DRIVER_DEMAND].ok_frames);
    TEST_ASSERT_EQUAL_UINT32(5u, fake_hal_calls(FAKE_HAL_CALL_TIME_NOW)); /* read once per tick */
}

static void test_app_run_tick_done_failed_returns_err_io_loop_ends(void)
{
    init_ok();
    fake_hal.tick_wait_ok = 10u;
    fake_hal.tick_done_rc = HAL_ERR_IO;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_IO, app_run(&app));
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.tick_wait_calls);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.kicks);
}


static uint8_t test_keys_rx[CAN_MSGS_RX_COUNT][AES_KEY_BYTES];
static uint8_t test_keys_tx[CAN_MSGS_TX_COUNT][AES_KEY_BYTES];

static void fill_test_keys(void)
{
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        for (unsigned b = 0u; b < AES_KEY_BYTES; b++) {
            test_keys_rx[i][b] = (uint8_t)(i * 31u + b + 1u);
        }
    }
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        for (unsigned b = 0u; b < AES_KEY_BYTES; b++) {
            test_keys_tx[i][b] = (uint8_t)(i * 17u + b + 101u);
        }
    }
}

static void test_app_secoc_start_reserves_before_any_frame_sends_request_flushes(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_init(&app, &cal));
    fake_hal_reset();
    fill_test_keys();
    fake_hal.fv_stored = 3u * SECOC_FV_RESERVE_BLOCK;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_secoc_start(&app, test_keys_rx, test_keys_tx));
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.fv_store_calls);
    TEST_ASSERT_EQUAL_UINT32(4u * SECOC_FV_RESERVE_BLOCK, fake_hal.fv_stored);
    TEST_ASSERT_EQUAL_UINT32(3u * SECOC_FV_RESERVE_BLOCK, app.ecu.secoc.tx[0].fv); /* the first frame: +1 */
    TEST_ASSERT_EQUAL_UINT32(4u * SECOC_FV_RESERVE_BLOCK, app.ecu.secoc.tx[0].fv_limit);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.send_calls);
    TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_ID_SECOC_SYNC_REQ_VCU, fake_hal.sent[0].id);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.flush_calls);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.flushed_at_send);
    /* The next tick: no new request within the retry time; the sync
     * frames (none) before the step's. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, TICK_US));
    TEST_ASSERT_EQUAL_UINT32(1u + CAN_MSGS_TX_COUNT, fake_hal.send_calls);
    TEST_ASSERT_EQUAL_UINT8(SECOC_FRAME_BYTES, fake_hal.sent[1].dlc);
    /* A request from the nodes is answered in the next tick, before its frames. */
    hal_can_frame_t req = {.id = CAN_MSGS_ID_SECOC_SYNC_REQ_NODES, .dlc = (uint8_t)SECOC_SYNC_REQ_BYTES};
    TEST_ASSERT_EQUAL_INT(HAL_OK, fake_hal_rx_push(&req));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, 2u * TICK_US));
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_ID_SECOC_SYNC_RESP_VCU, fake_hal.sent[1u + CAN_MSGS_TX_COUNT + i].id);
    }
    TEST_ASSERT_EQUAL_UINT32(can_msgs_tx_id(0u), fake_hal.sent[1u + 2u * CAN_MSGS_TX_COUNT].id);
}

static void test_app_secoc_start_store_fails_returns_err_io_unauthenticated_nothing_sent(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_init(&app, &cal));
    fake_hal_reset();
    fill_test_keys();
    fake_hal.fv_store_rc = HAL_ERR_IO;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_IO, app_secoc_start(&app, test_keys_rx, test_keys_tx));
    TEST_ASSERT_FALSE(app.ecu.secoc.enabled);
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.send_calls);
    fake_hal_reset();
    fake_hal.fv_load_rc = HAL_ERR_CHANNEL; /* a board without a store */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_IO, app_secoc_start(&app, test_keys_rx, test_keys_tx));
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.fv_store_calls);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, app_secoc_start(&app, NULL, test_keys_tx));
}

static void test_app_tick_reservation_due_stored_then_limit_raised(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_init(&app, &cal));
    fake_hal_reset();
    fill_test_keys();
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_secoc_start(&app, test_keys_rx, test_keys_tx));
    app.ecu.secoc.tx[2].fv = SECOC_FV_RESERVE_BLOCK - SECOC_FV_RESERVE_AHEAD;
    fake_hal.fv_store_rc = HAL_ERR_IO; /* not stored: the limit stays */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, TICK_US));
    TEST_ASSERT_EQUAL_UINT32(SECOC_FV_RESERVE_BLOCK, app.ecu.secoc.fv_stored);
    fake_hal.fv_store_rc = HAL_OK;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, app_tick(&app, 2u * TICK_US));
    TEST_ASSERT_EQUAL_UINT32(2u * SECOC_FV_RESERVE_BLOCK, fake_hal.fv_stored);
    TEST_ASSERT_EQUAL_UINT32(2u * SECOC_FV_RESERVE_BLOCK, app.ecu.secoc.tx[2].fv_limit);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_app_init_null_returns_err_null);
    RUN_TEST(test_app_init_calib_crc_wrong_safe_state_exec_diag);
    RUN_TEST(test_app_init_calib_layout_other_safe_state_exec_diag);
    RUN_TEST(test_app_init_calib_no_magic_safe_state_exec_diag);
    RUN_TEST(test_app_init_good_calib_fault_ok);
    RUN_TEST(test_app_init_tick_refused_returns_err_tick_nothing_started);
    RUN_TEST(test_app_init_bad_calib_returns_err_calib);
    RUN_TEST(test_app_init_good_calib_starts_tick_at_calib_period_returns_ok);
    RUN_TEST(test_app_tick_null_returns_err_null);
    RUN_TEST(test_app_tick_every_received_frame_reaches_ecu);
    RUN_TEST(test_app_tick_local_demand_packed_and_accepted_counter_advances);
    RUN_TEST(test_app_tick_board_without_demand_sensors_demand_times_out_after_timeout_periods);
    RUN_TEST(test_app_tick_demand_conversion_failed_demand_times_out_after_timeout_periods);
    RUN_TEST(test_app_tick_all_frames_received_every_tx_frame_sent_once_in_tx_order);
    RUN_TEST(test_app_tick_mailbox_full_still_offers_every_frame_returns_ok);
    RUN_TEST(test_app_tick_pedal_pressed_then_released_lamp_follows_outputs);
    RUN_TEST(test_app_tick_with_or_without_frames_one_watchdog_kick_per_tick);
    RUN_TEST(test_app_tick_frames_and_local_demand_calls_hal_in_loop_order);
    RUN_TEST(test_app_tick_tick_done_failed_returns_err_io);
    RUN_TEST(test_app_init_calib_crc_wrong_returns_err_calib_nothing_started);
    RUN_TEST(test_app_init_calib_one_byte_flipped_returns_err_calib);
    RUN_TEST(test_app_tick_good_tick_kicks_no_exec_fault);
    RUN_TEST(test_app_tick_overrun_before_step_no_kick_exec_latched_safe_state);
    RUN_TEST(test_app_tick_overrun_during_step_this_tick_not_kicked_next_tick_exec);
    RUN_TEST(test_app_tick_step_failed_not_kicked);
    RUN_TEST(test_app_tick_calib_changed_in_flash_exec_latched_within_one_scan_no_kick);
    RUN_TEST(test_app_tick_good_calib_scanned_many_times_kicks_every_tick);
    RUN_TEST(test_app_tick_bus_off_regen_off_kicks_heals_after_clean_bus);
    RUN_TEST(test_app_tick_each_bus_fault_raises_can_bus);
    RUN_TEST(test_app_tick_frame_not_sent_tx_error_next_tick);
    RUN_TEST(test_app_tick_one_demand_sensor_out_of_range_only_that_source_excluded);
    RUN_TEST(test_app_tick_two_demand_sensors_out_of_range_demand_lost_at_once);
    RUN_TEST(test_app_tick_sensor_range_fault_alone_no_exec_fault_bits);
    RUN_TEST(test_app_run_null_returns_err_null);
    RUN_TEST(test_app_run_board_stops_returns_ok_after_its_ticks);
    RUN_TEST(test_app_run_stopped_before_first_tick_returns_ok_no_tick);
    RUN_TEST(test_app_run_clock_across_wrap_ticks_at_hal_time_now_us);
    RUN_TEST(test_app_run_tick_done_failed_returns_err_io_loop_ends);
    RUN_TEST(test_app_secoc_start_reserves_before_any_frame_sends_request_flushes);
    RUN_TEST(test_app_secoc_start_store_fails_returns_err_io_unauthenticated_nothing_sent);
    RUN_TEST(test_app_tick_reservation_due_stored_then_limit_raised);
    return UNITY_END();
}
