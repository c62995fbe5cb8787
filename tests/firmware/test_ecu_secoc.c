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

static uint8_t nonce_seed;

/* The nodes' answer to a request carrying nonce, for received message i
 * (its sender's last used freshness value). */
static hal_can_frame_t answer(unsigned i, const uint8_t *nonce)
{
    hal_can_frame_t f = {.id = CAN_MSGS_ID_SECOC_SYNC_RESP_NODES, .dlc = (uint8_t)SECOC_SYNC_RESP_BYTES};
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_answer(&plant_key[i], (uint16_t)CAN_MSGS_ID_SECOC_SYNC_RESP_NODES,
                                                      (uint16_t)can_msgs_rx_id(i), plant_tx[i].fv, nonce, f.data));
    return f;
}

/* e's request (it must want one now) and the nodes' answers to it: every
 * received message synchronised. Returns the request's nonce in nonce. */
static void sync_ecu(ecu_t *e, uint8_t nonce[SECOC_NONCE_BYTES])
{
    uint8_t fresh[SECOC_NONCE_BYTES];
    for (unsigned b = 0u; b < SECOC_NONCE_BYTES; b++) {
        fresh[b] = (uint8_t)(nonce_seed * 13u + b);
    }
    nonce_seed++;
    TEST_ASSERT_TRUE(ecu_sync_wanted(e, now));
    hal_can_frame_t out[ECU_SYNC_FRAMES_MAX];
    TEST_ASSERT_EQUAL_UINT32(1u, ecu_sync_frames(e, now, fresh, out));
    TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_ID_SECOC_SYNC_REQ_VCU, out[0].id);
    TEST_ASSERT_EQUAL_UINT8(SECOC_SYNC_REQ_BYTES, out[0].dlc);
    TEST_ASSERT_EQUAL_MEMORY(fresh, out[0].data, SECOC_NONCE_BYTES);
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        const hal_can_frame_t a = answer(i, out[0].data);
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(e, &a, now));
        TEST_ASSERT_TRUE(e->secoc.rx[i].synced);
    }
    TEST_ASSERT_FALSE(ecu_sync_wanted(e, now + ECU_SYNC_RETRY_US));
    if (nonce != NULL) {
        memcpy(nonce, out[0].data, SECOC_NONCE_BYTES);
    }
}

static void sync_both(void)
{
    sync_ecu(&clean, NULL);
    sync_ecu(&forged, NULL);
}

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
    sync_both();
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
    sync_both();
    hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
    brake_outputs_t o;
    secoc_rx_t rx[CAN_MSGS_TX_COUNT];
    cmac_ctx_t k[CAN_MSGS_TX_COUNT];
    /* The nodes' receivers synchronise from the ECU's answers to their request. */
    const uint8_t nodes_nonce[SECOC_NONCE_BYTES] = {9, 8, 7, 6, 5, 4, 3, 2};
    hal_can_frame_t req = {.id = CAN_MSGS_ID_SECOC_SYNC_REQ_NODES, .dlc = (uint8_t)SECOC_SYNC_REQ_BYTES};
    memcpy(req.data, nodes_nonce, sizeof nodes_nonce);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &req, now));
    hal_can_frame_t ans[ECU_SYNC_FRAMES_MAX];
    TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_TX_COUNT, ecu_sync_frames(&clean, now, NULL, ans));
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_init(&k[i], tx_keys[i]));
        memset(&rx[i], 0, sizeof rx[i]);
        TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_ID_SECOC_SYNC_RESP_VCU, ans[i].id);
        TEST_ASSERT_EQUAL_UINT32(can_msgs_tx_id(i), secoc_sync_data_id(ans[i].data));
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_accept(&k[i], &rx[i], (uint16_t)CAN_MSGS_ID_SECOC_SYNC_RESP_VCU,
                                                          nodes_nonce, ans[i].data));
        TEST_ASSERT_EQUAL_UINT32(FV_BASE, rx[i].fv);
    }
    TEST_ASSERT_EQUAL_UINT32(0u, ecu_sync_frames(&clean, now, NULL, ans)); /* answered once */
    for (unsigned n = 0u; n < 5u; n++) {
        for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
            const hal_can_frame_t g = genuine(i, &sent);
            TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &g, now));
        }
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&clean, now, &o, tx));
        now += TICK_US;
        for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
            if (i == CAN_MSGS_TX_VCU_CALIB_ID && n > 0u) {
                TEST_ASSERT_FALSE(ecu_tx_due(&tx[i])); /* once a second: the first tick only */
                continue;
            }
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
    sync_both();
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
    sync_both();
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
    sync_both();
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
    sync_both();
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


static void test_ecu_rx_frame_before_synchronisation_dropped_not_an_attack(void)
{
    const hal_can_frame_t g = genuine(CAN_MSGS_RX_DRIVER_DEMAND, &sent);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_FRESHNESS, ecu_rx_frame(&clean, &g, now));
    TEST_ASSERT_EQUAL_UINT32(1u, clean.secoc.unsynced_drops);
    TEST_ASSERT_EQUAL_UINT32(0u, clean.secoc.auth_errors);
    TEST_ASSERT_EQUAL_UINT16(0u, clean.received_mask);
}

static void test_ecu_sync_frames_request_repeated_after_retry_time_only(void)
{
    uint8_t nonce[SECOC_NONCE_BYTES] = {1, 2, 3, 4, 5, 6, 7, 8};
    hal_can_frame_t out[ECU_SYNC_FRAMES_MAX];
    TEST_ASSERT_EQUAL_UINT32(0u, ecu_sync_frames(&clean, now, NULL, out)); /* no nonce: no request */
    TEST_ASSERT_EQUAL_UINT32(1u, ecu_sync_frames(&clean, now, nonce, out));
    TEST_ASSERT_FALSE(ecu_sync_wanted(&clean, now + ECU_SYNC_RETRY_US - 1u));
    TEST_ASSERT_EQUAL_UINT32(0u, ecu_sync_frames(&clean, now + ECU_SYNC_RETRY_US - 1u, nonce, out));
    TEST_ASSERT_TRUE(ecu_sync_wanted(&clean, now + ECU_SYNC_RETRY_US));
    TEST_ASSERT_EQUAL_UINT32(1u, ecu_sync_frames(&clean, now + ECU_SYNC_RETRY_US, nonce, out));
    TEST_ASSERT_EQUAL_UINT32(2u, clean.secoc.requests);
}

static void test_ecu_rx_frame_forged_or_old_answer_rejected_nothing_changes(void)
{
    uint8_t old_nonce[SECOC_NONCE_BYTES];
    sync_ecu(&clean, old_nonce);
    const hal_can_frame_t old = answer(CAN_MSGS_RX_DRIVER_DEMAND, old_nonce); /* recorded by an attacker */
    /* The ECU starts again (a reset): unsynchronised, a new request. */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_init(&clean, &cal));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_secoc_setup(&clean, rx_keys, tx_keys, FV_BASE + SECOC_FV_RESERVE_BLOCK));
    /* Before its request, no answer is taken: not even a genuine node's answer
     * to a request anyone could have sent (requests are not authenticated),
     * here with the nonce a freshly reset ECU holds. */
    const uint8_t zero[SECOC_NONCE_BYTES] = {0};
    const hal_can_frame_t unasked = answer(CAN_MSGS_RX_DRIVER_DEMAND, zero);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, ecu_rx_frame(&clean, &unasked, now));
    uint8_t nonce[SECOC_NONCE_BYTES] = {0xA0, 1, 2, 3, 4, 5, 6, 7};
    hal_can_frame_t out[ECU_SYNC_FRAMES_MAX];
    TEST_ASSERT_EQUAL_UINT32(1u, ecu_sync_frames(&clean, now, nonce, out));
    /* The old answer is over another nonce. */
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, ecu_rx_frame(&clean, &old, now));
    /* An answer made with another key. */
    hal_can_frame_t forged_ans = {.id = CAN_MSGS_ID_SECOC_SYNC_RESP_NODES, .dlc = (uint8_t)SECOC_SYNC_RESP_BYTES};
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_answer(&wrong_key, (uint16_t)CAN_MSGS_ID_SECOC_SYNC_RESP_NODES,
                                                      (uint16_t)CAN_MSGS_ID_DRIVER_DEMAND, 0u, nonce, forged_ans.data));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, ecu_rx_frame(&clean, &forged_ans, now));
    /* An answer for a message the VCU does not receive, and a short one. */
    hal_can_frame_t other = answer(CAN_MSGS_RX_DRIVER_DEMAND, nonce);
    other.data[1] = 0x55u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, ecu_rx_frame(&clean, &other, now));
    hal_can_frame_t shorter = answer(CAN_MSGS_RX_DRIVER_DEMAND, nonce);
    shorter.dlc = 8u;
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, ecu_rx_frame(&clean, &shorter, now));
    TEST_ASSERT_FALSE(clean.secoc.rx[CAN_MSGS_RX_DRIVER_DEMAND].synced);
    TEST_ASSERT_EQUAL_UINT32(5u, clean.secoc.auth_errors);
    /* The genuine answer still synchronises. */
    const hal_can_frame_t good = answer(CAN_MSGS_RX_DRIVER_DEMAND, nonce);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &good, now));
    TEST_ASSERT_TRUE(clean.secoc.rx[CAN_MSGS_RX_DRIVER_DEMAND].synced);
}

static void test_ecu_reset_replays_of_frames_from_before_rejected_both_ways(void)
{
    sync_ecu(&clean, NULL);
    /* The nodes' receivers of the ECU's frames, synchronised by its answers. */
    cmac_ctx_t k[CAN_MSGS_TX_COUNT];
    secoc_rx_t nodes_rx[CAN_MSGS_TX_COUNT];
    const uint8_t nn[SECOC_NONCE_BYTES] = {3, 1, 4, 1, 5, 9, 2, 6};
    hal_can_frame_t req = {.id = CAN_MSGS_ID_SECOC_SYNC_REQ_NODES, .dlc = (uint8_t)SECOC_SYNC_REQ_BYTES};
    memcpy(req.data, nn, sizeof nn);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &req, now));
    hal_can_frame_t ans[ECU_SYNC_FRAMES_MAX];
    TEST_ASSERT_EQUAL_UINT32(CAN_MSGS_TX_COUNT, ecu_sync_frames(&clean, now, NULL, ans));
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, cmac_init(&k[i], tx_keys[i]));
        memset(&nodes_rx[i], 0, sizeof nodes_rx[i]);
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, secoc_sync_accept(&k[i], &nodes_rx[i], (uint16_t)CAN_MSGS_ID_SECOC_SYNC_RESP_VCU,
                                                          nn, ans[i].data));
    }
    /* 50 ticks; an attacker records every frame both ways. */
    static hal_can_frame_t rec_rx[50][CAN_MSGS_RX_COUNT];
    static hal_can_frame_t rec_tx[50][CAN_MSGS_TX_COUNT];
    brake_outputs_t o;
    for (unsigned n = 0u; n < 50u; n++) {
        for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
            rec_rx[n][i] = genuine(i, &sent);
            TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &rec_rx[n][i], now));
        }
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&clean, now, &o, rec_tx[n]));
        for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
            if (ecu_tx_due(&rec_tx[n][i])) { /* VCU_CALIB_ID: the first tick only */
                TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_frame_verify(&k[i], &nodes_rx[i], &rec_tx[n][i]));
            }
        }
        now += TICK_US;
    }
    /* The ECU resets: its senders start at the reservation it stored at
     * start-up (ecu_secoc_setup's limit), above everything it sent. */
    const uint32_t stored = clean.secoc.fv_stored;
    TEST_ASSERT_EQUAL_UINT32(FV_BASE + SECOC_FV_RESERVE_BLOCK, stored);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_init(&clean, &cal));
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_secoc_setup(&clean, rx_keys, tx_keys, stored));
    /* Before it is synchronised, replays are not taken. */
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        TEST_ASSERT_NOT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &rec_rx[49][i], now));
    }
    sync_ecu(&clean, NULL);
    /* After it: every recorded frame of every message is rejected, the
     * genuine traffic goes on. */
    for (unsigned n = 0u; n < 50u; n++) {
        for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
            TEST_ASSERT_NOT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &rec_rx[n][i], now));
        }
    }
    TEST_ASSERT_EQUAL_UINT16(0u, clean.received_mask);
    hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
    for (unsigned i = 0u; i < CAN_MSGS_RX_COUNT; i++) {
        const hal_can_frame_t g = genuine(i, &sent);
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &g, now));
    }
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&clean, now, &o, tx));
    /* The other way: the nodes (not reset) take the new frames as they
     * are (the jump is within the 16-bit window), and the ECU's frames from
     * before its reset, replayed, are rejected. */
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_frame_verify(&k[i], &nodes_rx[i], &tx[i]));
        TEST_ASSERT_EQUAL_UINT32(stored + 1u, nodes_rx[i].fv);
        for (unsigned n = 0u; n < 50u; n++) {
            TEST_ASSERT_NOT_EQUAL_INT(BRAKE_OK, ecu_frame_verify(&k[i], &nodes_rx[i], &rec_tx[n][i]));
        }
    }
}

static void test_ecu_rx_frame_sender_70000_ahead_resynchronised_by_request(void)
{
    sync_ecu(&clean, NULL);
    const hal_can_frame_t before = genuine(CAN_MSGS_RX_WHEEL_SPEEDS_F, &sent);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &before, now));
    /* 70 000 frames lost (or a sender restarted that far ahead). */
    plant_tx[CAN_MSGS_RX_WHEEL_SPEEDS_F].fv += 70000u;
    for (unsigned n = 0u; n < ECU_SYNC_REJECT_RUN; n++) {
        TEST_ASSERT_FALSE(ecu_sync_wanted(&clean, now + ECU_SYNC_RETRY_US));
        const hal_can_frame_t g = genuine(CAN_MSGS_RX_WHEEL_SPEEDS_F, &sent);
        TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, ecu_rx_frame(&clean, &g, now));
    }
    now += ECU_SYNC_RETRY_US;
    sync_ecu(&clean, NULL);
    /* Authenticated again at once; the E2E check counts the gap in the
     * alive counter once (the frames it missed), as for any lost frames. */
    const uint32_t accepted = clean.secoc.rx[CAN_MSGS_RX_WHEEL_SPEEDS_F].accepted;
    const hal_can_frame_t first = genuine(CAN_MSGS_RX_WHEEL_SPEEDS_F, &sent);
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_E2E_SEQUENCE, ecu_rx_frame(&clean, &first, now));
    TEST_ASSERT_EQUAL_UINT32(accepted + 1u, clean.secoc.rx[CAN_MSGS_RX_WHEEL_SPEEDS_F].accepted);
    const hal_can_frame_t after = genuine(CAN_MSGS_RX_WHEEL_SPEEDS_F, &sent);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_rx_frame(&clean, &after, now));
    TEST_ASSERT_EQUAL_INT(BRAKE_ERR_CRYPTO_MAC, ecu_rx_frame(&clean, &before, now)); /* the old one, replayed */
}

static void test_ecu_secoc_reserve_due_next_block_else_senders_stop_at_the_limit(void)
{
    sync_ecu(&clean, NULL);
    uint32_t store = 0u;
    TEST_ASSERT_FALSE(ecu_secoc_reserve_due(&clean, &store));
    const uint32_t limit = clean.secoc.fv_stored;
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        clean.secoc.tx[i].fv = limit - SECOC_FV_RESERVE_AHEAD - 1u;
    }
    TEST_ASSERT_FALSE(ecu_secoc_reserve_due(&clean, &store));
    clean.secoc.tx[3].fv++;
    TEST_ASSERT_TRUE(ecu_secoc_reserve_due(&clean, &store));
    TEST_ASSERT_EQUAL_UINT32(limit + SECOC_FV_RESERVE_BLOCK, store);
    /* Not stored: the senders go up to the limit and then send nothing
     * authenticated. */
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        clean.secoc.tx[i].fv = limit - 1u;
    }
    hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
    brake_outputs_t o;
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&clean, now, &o, tx));
    TEST_ASSERT_EQUAL_UINT8(SECOC_FRAME_BYTES, tx[0].dlc);
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&clean, now, &o, tx));
    TEST_ASSERT_EQUAL_UINT8(CAN_MSGS_DLC, tx[0].dlc);
    TEST_ASSERT_EQUAL_UINT32(limit, clean.secoc.tx[0].fv);
    /* Stored: on they go. */
    ecu_secoc_reserved(&clean, store);
    ecu_secoc_reserved(&clean, limit); /* never lowered */
    TEST_ASSERT_EQUAL_INT(BRAKE_OK, ecu_step(&clean, now, &o, tx));
    TEST_ASSERT_EQUAL_UINT8(SECOC_FRAME_BYTES, tx[0].dlc);
    TEST_ASSERT_EQUAL_UINT32(limit + 1u, clean.secoc.tx[0].fv);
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
    RUN_TEST(test_ecu_rx_frame_before_synchronisation_dropped_not_an_attack);
    RUN_TEST(test_ecu_sync_frames_request_repeated_after_retry_time_only);
    RUN_TEST(test_ecu_rx_frame_forged_or_old_answer_rejected_nothing_changes);
    RUN_TEST(test_ecu_reset_replays_of_frames_from_before_rejected_both_ways);
    RUN_TEST(test_ecu_rx_frame_sender_70000_ahead_resynchronised_by_request);
    RUN_TEST(test_ecu_secoc_reserve_due_next_block_else_senders_stop_at_the_limit);
    return UNITY_END();
}
