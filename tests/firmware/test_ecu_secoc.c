/* SPDX-License-Identifier: MIT */
/* The ECU with frame authentication (ecu_secoc_setup, secoc.h): two ECUs
 * run the same braking side by side, one fed only genuine secured frames,
 * the other the same frames plus forged ones (another key, a random MAC,
 * an unsecured 8-byte frame, a replay of a recorded genuine frame) of every
 * received message, each carrying an emergency demand or full traction. The
 * forged frames are dropped and counted, and the two ECUs' outputs and sent
 * frames stay the same tick by tick but for the report of the attack
 * (DIAG_ID_AUTH after 4 ticks of it): no forged frame has any other effect,
 * and the genuine traffic goes on without a timeout. */
#include <string.h>

#include "../fakes/calib_fixture.h"
#include "../fakes/fake_car.h"
#include "diag.h"
#include "ecu.h"
#include "fxp.h"
#include "torque_mon.h"
#include "unity.h"

#define TICK_US 5000u
#define MOTOR_TAU_us 10000u /* calib_fixture.c's motor_tau_us */
#define FV_BASE 1000u

static brake_calib_t cal;
static ecu_t clean;  /* genuine frames only */
static ecu_t forged; /* genuine frames and the forgeries */
static brake_inputs_t sent;
static uint8_t counter[CAN_MSGS_RX_COUNT];
static uint8_t rx_keys[CAN_MSGS_RX_COUNT][AES_KEY_BYTES];
static uint8_t tx_keys[CAN_MSGS_TX_COUNT][AES_KEY_BYTES];
static cmac_ctx_t plant_key[CAN_MSGS_RX_COUNT]; /* the senders' keys of the received messages */
static cmac_ctx_t wrong_key;
static secoc_tx_t plant_tx[CAN_MSGS_RX_COUNT];
static hal_can_frame_t recorded[CAN_MSGS_RX_COUNT]; /* a genuine frame of each message, for replays */
static uint32_t now;

static void fill_key(uint8_t *k, unsigned seed)
{
    for (unsigned b = 0u; b < AES_KEY_BYTES; b++) {
        k[b] = (uint8_t)((seed * 37u + b * 11u + 1u) & 0xFFu);
    }
}

void setUp(void)
{
    cal = calib_fixture_ma2020();
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_init(&clean, &cal));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_init(&forged, &cal));
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        fill_key(rx_keys[i], i);
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_init(&plant_key[i], rx_keys[i]));
        secoc_tx_sync(&plant_tx[i], FV_BASE);
        counter[i] = 0u;
    }
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        fill_key(tx_keys[i], 100u + i);
    }
    uint8_t wk[AES_KEY_BYTES];
    fill_key(wk, 999u);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_init(&wrong_key, wk));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_secoc_setup(&clean, rx_keys, tx_keys, FV_BASE));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_secoc_setup(&forged, rx_keys, tx_keys, FV_BASE));
    now = 0u;
    sent = fake_car_braking_60kmh(); /* 60 km/h, z about 0.2, healthy motors and battery */
}
void tearDown(void) {}

/* The genuine secured frame of message i with in's values. */
static hal_can_frame_t genuine(unsigned i, const brake_inputs_t *in)
{
    hal_can_frame_t f;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_rx(i, in, counter[i], &f));
    counter[i] = e2e_counter_next(counter[i]);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK,
                          secoc_protect(&plant_key[i], &plant_tx[i], (uint16_t)f.id, f.data, &f.data[SECOC_PAYLOAD_BYTES]));
    f.dlc = (uint8_t)SECOC_FRAME_BYTES;
    return f;
}

/* A frame of message i an attacker could make, of kind k, with an
 * emergency brake demand and full accelerator (E2E CRC and counter right:
 * anyone can compute them). */
static hal_can_frame_t forgery(unsigned i, unsigned k)
{
    if (k == 3u) {
        return recorded[i]; /* replay of a genuine frame already accepted */
    }
    brake_inputs_t evil = sent;
    evil.master_cyl_pressure_kPa = 15000;
    evil.brake_pedal_permille = 1000;
    evil.brake_pedal_b_permille = 1000;
    evil.accel_pedal_permille = 1000;
    hal_can_frame_t f;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_rx(i, &evil, counter[i], &f));
    if (k == 0u) {
        /* Secured with another key, at the next freshness value. */
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_trailer(&wrong_key, (uint16_t)f.id, f.data, plant_tx[i].fv + 1u,
                                                      &f.data[SECOC_PAYLOAD_BYTES]));
        f.dlc = (uint8_t)SECOC_FRAME_BYTES;
    } else if (k == 1u) {
        /* No key: a guessed MAC. */
        const uint32_t fv = plant_tx[i].fv + 1u;
        f.data[SECOC_PAYLOAD_BYTES] = (uint8_t)(fv >> 8);
        f.data[SECOC_PAYLOAD_BYTES + 1u] = (uint8_t)fv;
        for (unsigned b = SECOC_PAYLOAD_BYTES + 2u; b < SECOC_FRAME_BYTES; b++) {
            f.data[b] = (uint8_t)(0x5Au + b);
        }
        f.dlc = (uint8_t)SECOC_FRAME_BYTES;
    } else {
        /* k == 2: the unsecured classic frame as today's bus carries it. */
    }
    return f;
}

static void step_both(hal_can_frame_t tx_clean[CAN_MSGS_TX_COUNT], hal_can_frame_t tx_forged[CAN_MSGS_TX_COUNT],
                      brake_outputs_t *o_clean, brake_outputs_t *o_forged)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&clean, now, o_clean, tx_clean));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&forged, now, o_forged, tx_forged));
    now += TICK_US;
    fake_car_follow(&cal, o_clean, TICK_US, &sent);
    sent.motor_torque_actual_front_mNm =
        torque_mon_lag_mNm(sent.motor_torque_actual_front_mNm, o_clean->motor_torque_front_mNm, MOTOR_TAU_us, TICK_US);
    sent.motor_torque_actual_rear_mNm =
        torque_mon_lag_mNm(sent.motor_torque_actual_rear_mNm, o_clean->motor_torque_rear_mNm, MOTOR_TAU_us, TICK_US);
}

static void test_ecu_rx_frame_forgeries_of_every_message_dropped_counted_no_effect(void)
{
    hal_can_frame_t tx_c[CAN_MSGS_TX_COUNT];
    hal_can_frame_t tx_f[CAN_MSGS_TX_COUNT];
    brake_outputs_t oc;
    brake_outputs_t of;
    uint32_t forgeries = 0u;
    for (unsigned n = 0u; n < 200u; n++) {
        for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
            const hal_can_frame_t g = genuine(i, &sent);
            /* From tick 20 on, before the genuine frame: one forgery of a kind
             * that cycles with the tick. */
            if (n >= 20u) {
                const hal_can_frame_t bad = forgery(i, n % 4u);
                TEST_ASSERT_NOT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&forged, &bad, now));
                forgeries++;
            }
            TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &g, now));
            TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&forged, &g, now));
            recorded[i] = g;
        }
        step_both(tx_c, tx_f, &oc, &of);
        /* The attack is reported from its fourth tick (debounce 4 ticks): */
        const bool reported = (of.diag_active_mask & DIAG_BIT(DIAG_ID_AUTH)) != 0u;
        TEST_ASSERT_EQUAL(n >= 23u, reported);
        TEST_ASSERT_EQUAL_UINT32(0u, oc.diag_active_mask);
        /* ... and nothing else differs: the outputs but the diagnostics, and
         * every sent frame but VCU_DIAG_FAULTS. */
        brake_outputs_t ofd = of;
        ofd.diag_active_mask = oc.diag_active_mask;
        ofd.diag_latched_mask = oc.diag_latched_mask;
        ofd.diag_occ_id = oc.diag_occ_id;
        ofd.diag_occ_count = oc.diag_occ_count;
        TEST_ASSERT_EQUAL_MEMORY(&oc, &ofd, sizeof oc);
        for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
            if (i != CAN_MSGS_TX_VCU_DIAG_FAULTS) {
                TEST_ASSERT_EQUAL_MEMORY(&tx_c[i], &tx_f[i], sizeof tx_c[i]);
            }
        }
    }
    TEST_ASSERT_EQUAL_UINT32(0u, clean.secoc.auth_errors);
    TEST_ASSERT_EQUAL_UINT32(forgeries, forged.secoc.auth_errors);
    TEST_ASSERT_EQUAL_UINT32(0u, forged.counters.timeouts);
    TEST_ASSERT_EQUAL_UINT32(0u, forged.counters.crc_errors + forged.counters.counter_errors);
    TEST_ASSERT_TRUE(oc.force_demand_N > 0 && oc.force_demand_N < 5000);
}

static void test_ecu_step_secured_frames_sent_verify_with_tx_keys(void)
{
    hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
    brake_outputs_t o;
    secoc_rx_t rx[CAN_MSGS_TX_COUNT];
    cmac_ctx_t k[CAN_MSGS_TX_COUNT];
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_init(&k[i], tx_keys[i]));
        memset(&rx[i], 0, sizeof rx[i]);
        secoc_rx_sync(&rx[i], FV_BASE);
    }
    for (unsigned n = 0u; n < 5u; n++) {
        for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
            const hal_can_frame_t g = genuine(i, &sent);
            TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &g, now));
        }
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&clean, now, &o, tx));
        now += TICK_US;
        for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
            TEST_ASSERT_EQUAL_UINT8(SECOC_FRAME_BYTES, tx[i].dlc);
            TEST_ASSERT_EQUAL_INT(BRAKE_OK,
                                  secoc_verify(&k[i], &rx[i], (uint16_t)tx[i].id, tx[i].data, &tx[i].data[SECOC_PAYLOAD_BYTES]));
            TEST_ASSERT_EQUAL_UINT32(FV_BASE + n + 1u, rx[i].fv);
        }
    }
    /* The payload is the unauthenticated ECU's frame: the same signals. */
    hal_can_frame_t plain = tx[CAN_MSGS_TX_VCU_HYD_REQ];
    plain.dlc = CAN_MSGS_DLC;
    brake_outputs_t back = {0};
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_unpack_tx(CAN_MSGS_TX_VCU_HYD_REQ, &plain, &back, NULL));
    TEST_ASSERT_EQUAL_INT32(o.hyd_pressure_front_kPa, back.hyd_pressure_front_kPa);
    TEST_ASSERT_EQUAL_INT32(o.hyd_pressure_rear_kPa, back.hyd_pressure_rear_kPa);
}

static void test_ecu_rx_frame_only_forgeries_message_times_out(void)
{
    /* The genuine DRIVER_DEMAND frames stop; forgeries keep coming: the
     * demand times out as if the wire were cut (hold, then push-through),
     * and no forged value is ever taken. */
    hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
    brake_outputs_t o;
    for (unsigned n = 0u; n < 40u; n++) {
        for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
            hal_can_frame_t f = (i == CAN_MSGS_RX_DRIVER_DEMAND && n >= 10u) ? forgery(i, n % 3u) : genuine(i, &sent);
            (void)ecu_rx_frame(&clean, &f, now);
        }
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&clean, now, &o, tx));
        now += TICK_US;
        TEST_ASSERT_TRUE(o.force_demand_N < 5000);
        TEST_ASSERT_EQUAL_INT32(0, o.motor_torque_front_mNm > 0 ? o.motor_torque_front_mNm : 0);
    }
    TEST_ASSERT_TRUE((clean.timeout_mask & (1u << CAN_MSGS_RX_DRIVER_DEMAND)) != 0u);
    TEST_ASSERT_EQUAL_UINT32(30u, clean.secoc.auth_errors);
}

/* n ticks of genuine frames, with one forged DRIVER_DEMAND before them in the
 * ticks where forge_from <= k < forge_to; the last outputs into *o. */
static void run_ticks(unsigned n, unsigned forge_from, unsigned forge_to, brake_outputs_t *o)
{
    hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
    for (unsigned k = 0u; k < n; k++) {
        for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
            if (i == CAN_MSGS_RX_DRIVER_DEMAND && k >= forge_from && k < forge_to) {
                const hal_can_frame_t bad = forgery(i, 0u);
                (void)ecu_rx_frame(&clean, &bad, now);
            }
            const hal_can_frame_t g = genuine(i, &sent);
            TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &g, now));
        }
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&clean, now, o, tx));
        now += TICK_US;
    }
}

static void test_ecu_step_three_ticks_of_forgeries_not_reported_four_reported(void)
{
    brake_outputs_t o;
    run_ticks(13u, 10u, 13u, &o); /* three ticks of it: a burst, not sustained */
    TEST_ASSERT_EQUAL_UINT32(3u, clean.secoc.auth_errors);
    run_ticks(1u, 0u, 0u, &o);
    TEST_ASSERT_EQUAL_UINT32(0u, o.diag_active_mask & DIAG_BIT(DIAG_ID_AUTH));
    run_ticks(4u, 0u, 4u, &o); /* four in a row */
    TEST_ASSERT_NOT_EQUAL_UINT32(0u, o.diag_active_mask & DIAG_BIT(DIAG_ID_AUTH));
}

static void test_ecu_step_auth_fault_heals_one_second_after_the_attack(void)
{
    brake_outputs_t o;
    run_ticks(10u, 0u, 10u, &o);
    TEST_ASSERT_NOT_EQUAL_UINT32(0u, o.diag_active_mask & DIAG_BIT(DIAG_ID_AUTH));
    run_ticks(199u, 0u, 0u, &o); /* 199 ticks (995 ms) without a failure: still reported */
    TEST_ASSERT_NOT_EQUAL_UINT32(0u, o.diag_active_mask & DIAG_BIT(DIAG_ID_AUTH));
    run_ticks(2u, 0u, 0u, &o);
    TEST_ASSERT_EQUAL_UINT32(0u, o.diag_active_mask & DIAG_BIT(DIAG_ID_AUTH));
}

static void test_ecu_frame_protect_not_one_payload_long_unchanged_verify_needs_secured_length(void)
{
    hal_can_frame_t f;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &sent, 0u, &f));
    f.dlc = (uint8_t)(CAN_MSGS_DLC - 1u);
    const hal_can_frame_t before = f;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CAN_DLC, ecu_frame_protect(&plant_key[0], &plant_tx[0], &f));
    TEST_ASSERT_EQUAL_MEMORY(&before, &f, sizeof f);
    TEST_ASSERT_EQUAL_UINT32(FV_BASE, plant_tx[0].fv);
    f.dlc = CAN_MSGS_DLC;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, ecu_frame_verify(&plant_key[0], &clean.secoc.rx[0], &f));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_frame_protect(&plant_key[0], &plant_tx[0], &f));
    TEST_ASSERT_EQUAL_UINT8(SECOC_FRAME_BYTES, f.dlc);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_frame_verify(&plant_key[0], &clean.secoc.rx[0], &f));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, ecu_frame_protect(&plant_key[0], &plant_tx[0], NULL));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, ecu_frame_verify(&plant_key[0], &clean.secoc.rx[0], NULL));
}

static void test_ecu_secoc_setup_null_returns_err_null_stays_off(void)
{
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_init(&clean, &cal));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, ecu_secoc_setup(NULL, rx_keys, tx_keys, 0u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, ecu_secoc_setup(&clean, NULL, tx_keys, 0u));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_NULL, ecu_secoc_setup(&clean, rx_keys, NULL, 0u));
    TEST_ASSERT_FALSE(clean.secoc.enabled);
    /* Without authentication an unsecured frame is taken as before. */
    hal_can_frame_t f;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, can_msgs_pack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &sent, 0u, &f));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &f, 0u));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_ecu_rx_frame_forgeries_of_every_message_dropped_counted_no_effect);
    RUN_TEST(test_ecu_step_secured_frames_sent_verify_with_tx_keys);
    RUN_TEST(test_ecu_rx_frame_only_forgeries_message_times_out);
    RUN_TEST(test_ecu_step_three_ticks_of_forgeries_not_reported_four_reported);
    RUN_TEST(test_ecu_step_auth_fault_heals_one_second_after_the_attack);
    RUN_TEST(test_ecu_frame_protect_not_one_payload_long_unchanged_verify_needs_secured_length);
    RUN_TEST(test_ecu_secoc_setup_null_returns_err_null_stays_off);
    return UNITY_END();
}
