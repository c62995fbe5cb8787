/* SPDX-License-Identifier: MIT */
/*
 * The diagnostics' reactions as the monitor stage applies them over time
 * (monitor_step, diag.c's table): what the safety concept promises of an
 * intermittent input, a fault that clears, and a latched fault, judged
 * from the tick's outputs (regen cuts, safe state, wheels ignored, the
 * reported active mask), never from the table's constants.
 *
 * - An intermittent input (a connector that makes contact for a tick now
 *   and then) is not a healed one: one good tick between bad ones proves
 *   nothing, so the reaction stays on through every good tick.
 * - A fault that clears for good gives its function back within a second
 *   (an unlatched fault must not turn into a latched one: regen and the
 *   optimised split are the reason the car has them).
 * - A latched fault (curve-I self-check failed) keeps its reaction until
 *   the controller is initialised again, however long the cause is gone.
 */
#include "../fakes/calib_fixture.h"
#include "fxp.h"
#include "monitor.h"
#include "unity.h"

/* The flicker pattern: the fault present for BAD_TICKS, absent for one
 * tick, FLICKER_CYCLES times (2 s of a loose contact at 5 ms ticks). */
#define BAD_TICKS 3
#define FLICKER_CYCLES 100
/* A cleared fault gives the function back within this many ticks (1 s). */
#define RESTORE_WITHIN_TICKS 200

static brake_calib_t cal;
static monitor_state_t m;
static brake_inputs_t in;

void setUp(void)
{
    cal = calib_fixture_ma2020();
    monitor_init(&m);
    in = (brake_inputs_t){0};
}
void tearDown(void) {}

static brake_tick_t tick(void)
{
    brake_tick_t t = {0};
    (void)demand_compute(&cal, in.master_cyl_pressure_kPa, in.brake_pedal_permille, &t.dem);
    monitor_step(&cal, &m, &in, &t);
    brake_outputs_t out = {0};
    monitor_report(&m, false, &out);
    return t;
}

/* One fault: how to raise or clear its cause, and whether a tick shows its
 * reaction (the same check says "restored" when false). */
typedef struct {
    const char *name;
    void (*set)(bool bad);
    bool (*reacted)(const brake_tick_t *t);
} fault_case_t;

static void set_lost(uint8_t bit, bool bad)
{
    in.inputs_lost_mask = bad ? (uint8_t)(in.inputs_lost_mask | bit) : (uint8_t)(in.inputs_lost_mask & (uint8_t)~bit);
}

static void set_demand(bool bad) { set_lost(BRAKE_LOST_DEMAND, bad); }
static void set_inv_front(bool bad) { in.motor_fault_front = bad; }
static void set_inv_rear(bool bad) { in.motor_fault_rear = bad; }
static void set_inv_rear_silent(bool bad) { set_lost(BRAKE_LOST_INV_REAR, bad); }
static void set_bms(bool bad) { set_lost(BRAKE_LOST_BMS, bad); }
static void set_wheels_front(bool bad) { set_lost(BRAKE_LOST_WHEELS_FRONT, bad); }
static void set_accel(bool bad) { set_lost(BRAKE_LOST_ACCEL, bad); }

static bool active(const brake_tick_t *t, uint8_t id)
{
    return (t->diag_active_mask & DIAG_BIT(id)) != 0u;
}

/* Demand lost: whatever the braking then follows, no regen on either axle
 * (the held or pushed-through demand is braked hydraulically). */
static bool demand_reacted(const brake_tick_t *t)
{
    return active(t, DIAG_ID_DEMAND_LOST) && t->diag_off_front && t->diag_off_rear;
}
/* An inverter fault takes its own axle's regen out and leaves the other's. */
static bool inv_front_reacted(const brake_tick_t *t)
{
    return active(t, DIAG_ID_INV_FRONT) && t->diag_off_front && !t->diag_off_rear;
}
static bool inv_rear_reacted(const brake_tick_t *t)
{
    return active(t, DIAG_ID_INV_REAR) && t->diag_off_rear && !t->diag_off_front;
}
/* Charge limits unknown: no regen at all. */
static bool bms_reacted(const brake_tick_t *t)
{
    return active(t, DIAG_ID_BMS_LOST) && t->diag_off_front && t->diag_off_rear;
}
/* Front wheel frame lost: regen out (the degraded reference feeds the
 * speed-dependent split) while the fault is active. The wheels themselves
 * leave the speed reference only in the ticks their frame is missing
 * (monitor.c recomputes the lost wheels every tick), so that is not
 * asserted over the good ticks. */
static bool wheels_front_reacted(const brake_tick_t *t)
{
    return active(t, DIAG_ID_WHEEL_SPEED_LOST) && t->diag_off_front && t->diag_off_rear;
}
/* Accelerometer lost: no cut (the ECU marks it unknown), but it is reported. */
static bool accel_reacted(const brake_tick_t *t)
{
    return active(t, DIAG_ID_ACCEL_LOST);
}

static const fault_case_t cases[] = {
    {"demand lost", set_demand, demand_reacted},
    {"front inverter fault", set_inv_front, inv_front_reacted},
    {"rear inverter fault", set_inv_rear, inv_rear_reacted},
    {"rear inverter silent", set_inv_rear_silent, inv_rear_reacted},
    {"BMS lost", set_bms, bms_reacted},
    {"front wheel frame lost", set_wheels_front, wheels_front_reacted},
    {"accelerometer lost", set_accel, accel_reacted},
};
#define N_CASES (sizeof cases / sizeof cases[0])

/* The healthy inputs of a car standing still with the brake released:
 * nothing is raised by them. */
static void healthy(void)
{
    in = (brake_inputs_t){0};
}

static void test_monitor_step_missing_wheel_frame_excludes_its_wheels(void)
{
    set_wheels_front(true);
    const brake_tick_t t = tick();
    TEST_ASSERT_TRUE(wheels_front_reacted(&t));
    TEST_ASSERT_EQUAL_UINT8(BRAKE_WHEELS_FRONT_MASK, t.wheel_ignore_mask);
}

static void test_monitor_step_intermittent_input_one_good_tick_keeps_reaction(void)
{
    for (size_t c = 0u; c < N_CASES; c++) {
        setUp();
        healthy();
        for (int k = 0; k < FLICKER_CYCLES; k++) {
            cases[c].set(true);
            for (int b = 0; b < BAD_TICKS; b++) {
                const brake_tick_t t = tick();
                TEST_ASSERT_TRUE_MESSAGE(cases[c].reacted(&t), cases[c].name);
            }
            cases[c].set(false);
            const brake_tick_t t = tick();
            TEST_ASSERT_TRUE_MESSAGE(cases[c].reacted(&t), cases[c].name);
        }
    }
}

static void test_monitor_step_cleared_input_restores_within_1s(void)
{
    for (size_t c = 0u; c < N_CASES; c++) {
        setUp();
        healthy();
        cases[c].set(true);
        for (int b = 0; b < 20; b++) {
            (void)tick();
        }
        cases[c].set(false);
        brake_tick_t t = tick();
        for (int k = 1; k < RESTORE_WITHIN_TICKS && t.diag_active_mask != 0u; k++) {
            t = tick();
        }
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(0u, t.diag_active_mask, cases[c].name);
        TEST_ASSERT_FALSE_MESSAGE(t.diag_off_front || t.diag_off_rear || t.safe_state, cases[c].name);
        TEST_ASSERT_EQUAL_UINT8_MESSAGE(0u, t.wheel_ignore_mask, cases[c].name);
    }
}

/* A self-check failure of one tick (the commanded rear share above curve
 * I) puts the controller in the safe state for the rest of the ignition
 * cycle, though every later tick passes the check; init clears it. */
static void test_monitor_step_curve_i_failure_once_safe_state_until_init(void)
{
    brake_outputs_t out = {0};
    brake_tick_t t = {0};
    (void)tick();
    monitor_report(&m, true, &out);
    for (int k = 0; k < 10 * RESTORE_WITHIN_TICKS; k++) {
        t = (brake_tick_t){0};
        (void)demand_compute(&cal, in.master_cyl_pressure_kPa, in.brake_pedal_permille, &t.dem);
        monitor_step(&cal, &m, &in, &t);
        monitor_report(&m, false, &out);
        TEST_ASSERT_TRUE(t.safe_state);
        TEST_ASSERT_TRUE(t.diag_off_front && t.diag_off_rear);
    }
    monitor_init(&m);
    t = tick();
    TEST_ASSERT_FALSE(t.safe_state);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_monitor_step_intermittent_input_one_good_tick_keeps_reaction);
    RUN_TEST(test_monitor_step_cleared_input_restores_within_1s);
    RUN_TEST(test_monitor_step_missing_wheel_frame_excludes_its_wheels);
    RUN_TEST(test_monitor_step_curve_i_failure_once_safe_state_until_init);
    return UNITY_END();
}
