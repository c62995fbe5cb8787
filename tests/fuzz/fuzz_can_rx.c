/* SPDX-License-Identifier: MIT */
/*
 * libFuzzer target: arbitrary bytes become a sequence of received CAN frames
 * and control ticks of the ECU application (firmware/ecu.h) on a generated
 * calibration (tables/generated), plus can_msgs_unpack_rx/tx of every frame
 * for every message index. Input format: fuzz_can_rx_format.h. Built with
 * clang -fsanitize=fuzzer,address,undefined (make fuzz, make fuzz-smoke).
 *
 * Invariants that hold for ANY input, abort() on violation:
 * - ecu_step returns BRAKE_OK; hydraulic requests and ABS caps in
 *   0..hyd_pressure_max_kPa; |motor torque| within the axle's largest
 *   envelope torque; mode a BRAKE_MODE_*; BRAKE_DIAG_ABOVE_CURVE_I never set;
 * - every transmitted frame has its DBC identifier, 8 bytes, a valid CRC and
 *   the next alive counter on the protected ones, and decodes back to the
 *   outputs (pressures, torques, mode) it was packed from;
 * - the E2E error counters never go down;
 * - unpack of a frame succeeds exactly when identifier, DLC and frame format
 *   are the message's, leaves the struct untouched otherwise, and
 *   unpack(pack(x)) is a fixed point after one pack (saturation only once).
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calib_ma2020.h"
#include "calib_yang2020.h"
#include "can_msgs.h"
#include "e2e.h"
#include "ecu.h"
#include "fuzz_can_rx_format.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

typedef struct {
    const uint8_t *p;
    size_t n;
    size_t at;
} reader_t;

static uint8_t rd_u8(reader_t *r)
{
    if (r->at >= r->n) {
        r->at++; /* count reads past the end so the op loop stops */
        return 0u;
    }
    return r->p[r->at++];
}

static uint16_t rd_u16(reader_t *r)
{
    const uint16_t lo = rd_u8(r);
    return (uint16_t)(lo | (uint16_t)((uint16_t)rd_u8(r) << 8));
}

static uint32_t rd_u32(reader_t *r)
{
    const uint32_t lo = rd_u16(r);
    return lo | ((uint32_t)rd_u16(r) << 16);
}

#define CHECK(cond)                                                                                                \
    do {                                                                                                           \
        if (!(cond)) {                                                                                             \
            fuzz_fail(__LINE__, #cond);                                                                            \
        }                                                                                                          \
    } while (0)

static void fuzz_fail(int line, const char *what)
{
    fprintf(stderr, "fuzz_can_rx.c:%d: invariant violated: %s\n", line, what);
    abort();
}

typedef struct {
    ecu_t ecu;
    const brake_calib_t *calib;
    uint32_t now_us;
    brake_inputs_t plant;                  /* signal values the "plant" sends */
    uint8_t rx_counter[CAN_MSGS_RX_COUNT]; /* next alive counter per received message */
    uint8_t tx_counter_expect[CAN_MSGS_TX_COUNT];
    can_msgs_e2e_counters_t last_counters;
    int32_t env_max_front_mNm;
    int32_t env_max_rear_mNm;
    uint32_t ticks;
} fuzz_state_t;

/* Shortest tick the harness makes. 0 (the default) is the full contract of
 * brake_ctrl_step: now_us may repeat. Raise it (-DFUZZ_MIN_DT_us=1) only to
 * look past a known dt = 0 finding. */
#ifndef FUZZ_MIN_DT_us
#define FUZZ_MIN_DT_us 0u
#endif
#define FUZZ_TX_UNPACK_EVERY 16u /* tx frames through check_unpack_all every n-th tick */
#define FUZZ_TICKS_MAX 32u       /* ticks per input (0.16 s at 5 ms; STEP gaps reach further): keeps executions fast */

static fuzz_state_t fs;

static int32_t max_of(const int32_t *a, size_t n)
{
    int32_t m = 0;
    for (size_t i = 0u; i < n; i++) {
        if (a[i] > m) {
            m = a[i];
        }
    }
    return m;
}

static int32_t abs32(int32_t x)
{
    return x < 0 ? -x : x; /* callers check x > INT32_MIN first */
}

/* Unpack f as every rx and tx message index (one past the last too). */
static void check_unpack_all(const hal_can_frame_t *f)
{
    static const brake_inputs_t zero_in;
    static const brake_outputs_t zero_out;
    static const can_msgs_e2e_counters_t zero_cnt;
    for (unsigned i = 0u; i <= CAN_MSGS_RX_COUNT; i++) {
        brake_inputs_t a = zero_in;
        const bool expect_ok = i < CAN_MSGS_RX_COUNT && !f->extended && f->id == can_msgs_rx_id(i) &&
                               f->dlc == CAN_MSGS_DLC;
        const int rc = can_msgs_unpack_rx(i, f, &a);
        CHECK((rc == BRAKE_OK) == expect_ok);
        if (rc != BRAKE_OK) {
            CHECK(rc == BRAKE_ERR_CAN_INDEX || rc == BRAKE_ERR_CAN_ID || rc == BRAKE_ERR_CAN_DLC);
            CHECK(memcmp(&a, &zero_in, sizeof a) == 0);
            continue;
        }
        hal_can_frame_t g;
        CHECK(can_msgs_pack_rx(i, &a, can_msgs_counter(f), &g) == BRAKE_OK);
        CHECK(g.id == f->id && g.dlc == CAN_MSGS_DLC && !g.extended);
        CHECK(e2e_frame_crc(g.id, g.data, g.dlc) == g.data[E2E_BYTE_CRC]);
        CHECK(can_msgs_counter(&g) == can_msgs_counter(f));
        brake_inputs_t b = zero_in;
        CHECK(can_msgs_unpack_rx(i, &g, &b) == BRAKE_OK);
        hal_can_frame_t h;
        CHECK(can_msgs_pack_rx(i, &b, can_msgs_counter(f), &h) == BRAKE_OK);
        brake_inputs_t c = zero_in;
        CHECK(can_msgs_unpack_rx(i, &h, &c) == BRAKE_OK);
        CHECK(memcmp(&b, &c, sizeof b) == 0);
    }
    for (unsigned i = 0u; i <= CAN_MSGS_TX_COUNT; i++) {
        brake_outputs_t o = zero_out;
        can_msgs_e2e_counters_t cnt = zero_cnt;
        const bool expect_ok = i < CAN_MSGS_TX_COUNT && !f->extended && f->id == can_msgs_tx_id(i) &&
                               f->dlc == CAN_MSGS_DLC;
        const int rc = can_msgs_unpack_tx(i, f, &o, &cnt);
        CHECK((rc == BRAKE_OK) == expect_ok);
        if (rc != BRAKE_OK) {
            CHECK(memcmp(&o, &zero_out, sizeof o) == 0 && memcmp(&cnt, &zero_cnt, sizeof cnt) == 0);
            continue;
        }
        hal_can_frame_t g;
        CHECK(can_msgs_pack_tx(i, &o, &cnt, can_msgs_counter(f), &g) == BRAKE_OK);
        CHECK(g.id == f->id && g.dlc == CAN_MSGS_DLC && !g.extended);
        brake_outputs_t o2 = zero_out;
        can_msgs_e2e_counters_t cnt2 = zero_cnt;
        CHECK(can_msgs_unpack_tx(i, &g, &o2, &cnt2) == BRAKE_OK);
        hal_can_frame_t h;
        CHECK(can_msgs_pack_tx(i, &o2, &cnt2, can_msgs_counter(f), &h) == BRAKE_OK);
        brake_outputs_t o3 = zero_out;
        can_msgs_e2e_counters_t cnt3 = zero_cnt;
        CHECK(can_msgs_unpack_tx(i, &h, &o3, &cnt3) == BRAKE_OK);
        CHECK(memcmp(&o2, &o3, sizeof o2) == 0 && memcmp(&cnt2, &cnt3, sizeof cnt2) == 0);
    }
}

static void rx(const hal_can_frame_t *f)
{
    const int rc = ecu_rx_frame(&fs.ecu, f, fs.now_us);
    CHECK(rc == BRAKE_OK || rc == BRAKE_ERR_UNKNOWN_ID || rc == BRAKE_ERR_CAN_DLC || rc == BRAKE_ERR_E2E_CRC ||
          rc == BRAKE_ERR_E2E_REPEATED || rc == BRAKE_ERR_E2E_SEQUENCE);
}

static void send_signal(unsigned idx, uint8_t counter)
{
    hal_can_frame_t f;
    CHECK(can_msgs_pack_rx(idx, &fs.plant, counter, &f) == BRAKE_OK);
    CHECK(f.id == can_msgs_rx_id(idx) && f.dlc == CAN_MSGS_DLC && !f.extended);
    CHECK(can_msgs_counter(&f) == (counter & E2E_COUNTER_MASK));
    rx(&f);
}

static bool counters_not_down(const can_msgs_e2e_counters_t *now, const can_msgs_e2e_counters_t *before)
{
    return now->crc_errors >= before->crc_errors && now->counter_errors >= before->counter_errors &&
           now->dlc_errors >= before->dlc_errors && now->timeouts >= before->timeouts &&
           now->unknown_ids >= before->unknown_ids;
}

static void step(uint32_t dt_us)
{
    fs.ticks++;
    if (dt_us < FUZZ_MIN_DT_us) {
        dt_us = FUZZ_MIN_DT_us;
    }
    fs.now_us += dt_us; /* wraps at 2^32 like the HAL clock */
    brake_outputs_t out;
    hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
    CHECK(ecu_step(&fs.ecu, fs.now_us, &out, tx) == BRAKE_OK);
    const int32_t pmax = fs.calib->hyd_pressure_max_kPa;
    CHECK(out.hyd_pressure_front_kPa >= 0 && out.hyd_pressure_front_kPa <= pmax);
    CHECK(out.hyd_pressure_rear_kPa >= 0 && out.hyd_pressure_rear_kPa <= pmax);
    for (unsigned w = 0u; w < BRAKE_WHEELS; w++) {
        CHECK(out.abs_cap_kPa[w] >= 0 && out.abs_cap_kPa[w] <= pmax);
    }
    CHECK(out.motor_torque_front_mNm > INT32_MIN && abs32(out.motor_torque_front_mNm) <= fs.env_max_front_mNm);
    CHECK(out.motor_torque_rear_mNm > INT32_MIN && abs32(out.motor_torque_rear_mNm) <= fs.env_max_rear_mNm);
    CHECK(out.mode == BRAKE_MODE_DRIVE || out.mode == BRAKE_MODE_NORMAL || out.mode == BRAKE_MODE_EMERGENCY);
    CHECK((out.diag_flags & BRAKE_DIAG_ABOVE_CURVE_I) == 0u);

    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        const hal_can_frame_t *f = &tx[i];
        if (i == CAN_MSGS_TX_VCU_CALIB_ID && !ecu_tx_due(f)) {
            /* The low-rate frame between its periods: an empty, unsent frame. */
            CHECK(f->id == can_msgs_tx_id(i) && f->dlc == 0u && !f->extended);
            continue;
        }
        CHECK(f->id == can_msgs_tx_id(i) && f->dlc == CAN_MSGS_DLC && !f->extended);
        if (i < CAN_MSGS_TX_PROTECTED) {
            CHECK(e2e_frame_crc(f->id, f->data, f->dlc) == f->data[E2E_BYTE_CRC]);
            CHECK(can_msgs_counter(f) == fs.tx_counter_expect[i]);
        }
        fs.tx_counter_expect[i] = e2e_counter_next(fs.tx_counter_expect[i]);
        if ((fs.ticks % FUZZ_TX_UNPACK_EVERY) == 0u) {
            check_unpack_all(f);
        }
    }
    brake_outputs_t dec;
    memset(&dec, 0, sizeof dec);
    CHECK(can_msgs_unpack_tx(CAN_MSGS_TX_VCU_HYD_REQ, &tx[CAN_MSGS_TX_VCU_HYD_REQ], &dec, NULL) == BRAKE_OK);
    CHECK(dec.hyd_pressure_front_kPa == out.hyd_pressure_front_kPa);
    CHECK(dec.hyd_pressure_rear_kPa == out.hyd_pressure_rear_kPa);
    CHECK(can_msgs_unpack_tx(CAN_MSGS_TX_VCU_MOTOR_REQ, &tx[CAN_MSGS_TX_VCU_MOTOR_REQ], &dec, NULL) ==
          BRAKE_OK);
    CHECK(dec.motor_torque_front_mNm == out.motor_torque_front_mNm);
    CHECK(dec.motor_torque_rear_mNm == out.motor_torque_rear_mNm);
    CHECK(can_msgs_unpack_tx(CAN_MSGS_TX_VCU_STATUS, &tx[CAN_MSGS_TX_VCU_STATUS], &dec, NULL) == BRAKE_OK);
    CHECK(dec.mode == out.mode);

    CHECK(counters_not_down(&fs.ecu.counters, &fs.last_counters));
    fs.last_counters = fs.ecu.counters;
}

static void set_signals(reader_t *r)
{
    int32_t w[FUZZ_SIGNAL_WORDS];
    for (unsigned i = 0u; i < FUZZ_SIGNAL_WORDS; i++) {
        w[i] = (int32_t)rd_u32(r);
    }
    const uint8_t bools = rd_u8(r);
    brake_inputs_t *p = &fs.plant;
    p->master_cyl_pressure_kPa = w[0];
    p->brake_pedal_permille = w[1];
    p->accel_pedal_permille = w[2];
    for (unsigned i = 0u; i < BRAKE_WHEELS; i++) {
        p->wheel_speed_mradps[i] = w[3u + i];
    }
    p->motor_speed_front_rpm = w[7];
    p->motor_speed_rear_rpm = w[8];
    p->motor_regen_avail_front_mNm = w[9];
    p->motor_regen_avail_rear_mNm = w[10];
    p->bms_charge_power_limit_W = w[11];
    p->bms_charge_current_limit_mA = w[12];
    p->bms_pack_voltage_mV = w[13];
    p->bms_soc_permille = w[14];
    p->accel_long_mmps2 = w[15];
    p->brake_pedal_b_permille = w[16];
    p->motor_fault_front = (bools & 1u) != 0u;
    p->motor_fault_rear = (bools & 2u) != 0u;
}

static uint8_t take_counter(unsigned idx, uint8_t sel)
{
    uint8_t c = (uint8_t)(sel & E2E_COUNTER_MASK);
    if ((sel & FUZZ_COUNTER_TRACKED) != 0u) {
        c = fs.rx_counter[idx];
    }
    fs.rx_counter[idx] = e2e_counter_next(c);
    return c;
}

static uint32_t known_id(uint8_t sel)
{
    const unsigned k = sel % (CAN_MSGS_RX_COUNT + CAN_MSGS_TX_COUNT + 1u);
    if (k < CAN_MSGS_RX_COUNT) {
        return can_msgs_rx_id(k);
    }
    if (k < CAN_MSGS_RX_COUNT + CAN_MSGS_TX_COUNT) {
        return can_msgs_tx_id(k - CAN_MSGS_RX_COUNT);
    }
    return 0x7FFu;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    reader_t r = {data, size, 0u};
    memset(&fs, 0, sizeof fs);
    fs.calib = (rd_u8(&r) & 1u) == 0u ? &calib_ma2020 : &calib_yang2020;
    CHECK(ecu_init(&fs.ecu, fs.calib) == BRAKE_OK);
    fs.env_max_front_mNm = max_of(fs.calib->env_torque_front_mNm, CALIB_ENV_POINTS);
    fs.env_max_rear_mNm = max_of(fs.calib->env_torque_rear_mNm, CALIB_ENV_POINTS);
    fs.now_us = rd_u32(&r);
    while (r.at < r.n && fs.ticks < FUZZ_TICKS_MAX) {
        const unsigned op = rd_u8(&r) % FUZZ_OP_COUNT;
        if (op == FUZZ_OP_RAW) {
            hal_can_frame_t f;
            memset(&f, 0, sizeof f);
            const uint8_t sel = rd_u8(&r);
            if (sel < FUZZ_ID_SELECT_KNOWN_MAX) {
                f.id = known_id(sel);
            } else if ((sel & FUZZ_ID_SELECT_EXTENDED) != 0u) {
                f.extended = true;
                f.id = rd_u32(&r) & 0x1FFFFFFFu;
            } else {
                f.id = rd_u16(&r) & 0x7FFu;
            }
            f.dlc = (uint8_t)(rd_u8(&r) % (HAL_CAN_DLC_MAX + 1u));
            for (unsigned i = 0u; i < HAL_CAN_DLC_MAX; i++) {
                f.data[i] = rd_u8(&r);
            }
            fs.now_us += (uint32_t)rd_u8(&r) * FUZZ_STEP_UNIT_us;
            check_unpack_all(&f);
            rx(&f);
        } else if (op == FUZZ_OP_SIGNAL) {
            const unsigned idx = rd_u8(&r) % CAN_MSGS_RX_COUNT;
            const uint8_t sel = rd_u8(&r);
            set_signals(&r);
            send_signal(idx, take_counter(idx, sel));
        } else if (op == FUZZ_OP_STEP) {
            step((uint32_t)rd_u16(&r) * FUZZ_STEP_UNIT_us);
        } else {
            const unsigned n = rd_u8(&r) % FUZZ_BURST_MAX;
            for (unsigned k = 0u; k < n; k++) {
                for (unsigned idx = 0u; idx < CAN_MSGS_RX_COUNT; idx++) {
                    send_signal(idx, take_counter(idx, FUZZ_COUNTER_TRACKED));
                }
                step(CAN_MSGS_PERIOD_US);
            }
        }
    }
    return 0;
}
