/* SPDX-License-Identifier: MIT */
/*
 * Seed corpus of fuzz_can_rx, generated at build time (never committed):
 * `fuzz_seeds OUTDIR` writes a few inputs in the format of
 * fuzz_can_rx_format.h, built from real frames (can_msgs_pack_rx with valid
 * CRC and counters): a stop from 80 km/h at z 0.1 / 0.35 / 0.75 on both
 * calibrations, the same as raw frames, a lost inverter, bad CRC / DLC /
 * repeated-counter frames and unknown identifiers. Exit 2 on usage errors.
 */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "can_msgs.h"
#include "fuzz_can_rx_format.h"

#define SEED_MAX 4096u /* libFuzzer's -max_len in tools/fuzz_run.py */

typedef struct {
    uint8_t b[SEED_MAX];
    size_t n;
    int overflow;
} buf_t;

static void put8(buf_t *s, uint32_t v)
{
    if (s->n >= SEED_MAX) {
        s->overflow = 1;
        return;
    }
    s->b[s->n++] = (uint8_t)(v & 0xFFu);
}

static void put16(buf_t *s, uint32_t v)
{
    put8(s, v);
    put8(s, v >> 8);
}

static void put32(buf_t *s, uint32_t v)
{
    put16(s, v & 0xFFFFu);
    put16(s, v >> 16);
}

/* A car at speed_mps braking with master-cylinder pressure mcp_kPa. */
static brake_inputs_t plant_at(int32_t speed_mps, int32_t mcp_kPa, int32_t pedal_permille)
{
    brake_inputs_t in;
    memset(&in, 0, sizeof in);
    const int32_t wheel_mradps = speed_mps * 1000000 / 280; /* r = 0.28 m */
    const int32_t motor_rpm = (int32_t)((int64_t)wheel_mradps * 5460 * 60 / 1000 / 1000 / 6283);
    in.master_cyl_pressure_kPa = mcp_kPa;
    in.brake_pedal_permille = pedal_permille;
    in.brake_pedal_b_permille = pedal_permille;
    for (unsigned w = 0u; w < BRAKE_WHEELS; w++) {
        in.wheel_speed_mradps[w] = wheel_mradps;
    }
    in.motor_speed_front_rpm = motor_rpm;
    in.motor_speed_rear_rpm = motor_rpm;
    in.motor_regen_avail_front_mNm = 95500;
    in.motor_regen_avail_rear_mNm = 95500;
    in.bms_charge_power_limit_W = 40000;
    in.bms_charge_current_limit_mA = 150000;
    in.bms_pack_voltage_mV = 144000;
    in.bms_soc_permille = 400;
    in.accel_long_mmps2 = -1000;
    return in;
}

static void put_signal(buf_t *s, unsigned idx, const brake_inputs_t *in, int tracked, uint8_t counter)
{
    put8(s, FUZZ_OP_SIGNAL);
    put8(s, idx);
    put8(s, tracked ? FUZZ_COUNTER_TRACKED : counter);
    const int32_t w[FUZZ_SIGNAL_WORDS] = {
        in->master_cyl_pressure_kPa,     in->brake_pedal_permille,       in->accel_pedal_permille,
        in->wheel_speed_mradps[0],       in->wheel_speed_mradps[1],      in->wheel_speed_mradps[2],
        in->wheel_speed_mradps[3],       in->motor_speed_front_rpm,      in->motor_speed_rear_rpm,
        in->motor_regen_avail_front_mNm, in->motor_regen_avail_rear_mNm, in->bms_charge_power_limit_W,
        in->bms_charge_current_limit_mA, in->bms_pack_voltage_mV,        in->bms_soc_permille,
        in->accel_long_mmps2,            in->brake_pedal_b_permille,
    };
    for (unsigned i = 0u; i < FUZZ_SIGNAL_WORDS; i++) {
        put32(s, (uint32_t)w[i]);
    }
    put8(s, (in->motor_fault_front ? 1u : 0u) | (in->motor_fault_rear ? 2u : 0u));
}

static void put_raw(buf_t *s, const hal_can_frame_t *f, uint8_t gap)
{
    put8(s, FUZZ_OP_RAW);
    if (f->extended) {
        put8(s, FUZZ_ID_SELECT_KNOWN_MAX | FUZZ_ID_SELECT_EXTENDED);
        put32(s, f->id);
    } else {
        put8(s, FUZZ_ID_SELECT_KNOWN_MAX);
        put16(s, f->id);
    }
    put8(s, f->dlc);
    for (unsigned i = 0u; i < HAL_CAN_DLC_MAX; i++) {
        put8(s, f->data[i]);
    }
    put8(s, gap);
}

static void put_step(buf_t *s, uint32_t dt_us)
{
    put8(s, FUZZ_OP_STEP);
    put16(s, dt_us / FUZZ_STEP_UNIT_us);
}

static int write_seed(const char *dir, const char *name, const buf_t *s)
{
    char path[1024];
    if (s->overflow) {
        fprintf(stderr, "fuzz_seeds: %s: seed longer than %u bytes\n", name, SEED_MAX);
        return 1;
    }
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    if (f == NULL || fwrite(s->b, 1u, s->n, f) != s->n || fclose(f) != 0) {
        fprintf(stderr, "fuzz_seeds: %s: cannot write (%s)\n", path, strerror(errno));
        return 1;
    }
    return 0;
}

/* Steady stop: the plant's signals, then 28 periods with a 0.2 s gap; the raw
 * variant sends 10 periods of frames packed here instead. */
static void stop_seed(buf_t *s, uint8_t calib, int32_t mcp_kPa, int raw)
{
    memset(s, 0, sizeof *s);
    put8(s, calib);
    put32(s, 0u);
    const brake_inputs_t in = plant_at(22, mcp_kPa, mcp_kPa / 8);
    if (!raw) {
        for (unsigned idx = 0u; idx < CAN_MSGS_RX_COUNT; idx++) {
            put_signal(s, idx, &in, 1, 0u);
        }
        for (unsigned k = 0u; k < 4u; k++) {
            put8(s, FUZZ_OP_BURST);
            put8(s, FUZZ_BURST_MAX - 1u);
            if (k == 1u) {
                put_step(s, 200000u); /* a long gap: pressures at their slew limit, messages timed out */
            }
        }
        return;
    }
    for (unsigned tick = 0u; tick < 10u; tick++) {
        for (unsigned idx = 0u; idx < CAN_MSGS_RX_COUNT; idx++) {
            hal_can_frame_t f;
            (void)can_msgs_pack_rx(idx, &in, (uint8_t)(tick & 0x0Fu), &f);
            put_raw(s, &f, 0u);
        }
        put_step(s, CAN_MSGS_PERIOD_US);
    }
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: fuzz_seeds OUTDIR\n");
        return 2;
    }
    const char *dir = argv[1];
    static buf_t s;
    int bad = 0;
    static const int32_t mcp_kPa[] = {1100, 3600, 7600}; /* z 0.1, 0.35, 0.75 on ma2020's demand table */
    for (uint8_t calib = 0u; calib < 2u; calib++) {
        for (unsigned k = 0u; k < 3u; k++) {
            char name[64];
            stop_seed(&s, calib, mcp_kPa[k], 0);
            snprintf(name, sizeof name, "stop_c%u_z%u", (unsigned)calib, k);
            bad |= write_seed(dir, name, &s);
            stop_seed(&s, calib, mcp_kPa[k], 1);
            snprintf(name, sizeof name, "stop_raw_c%u_z%u", (unsigned)calib, k);
            bad |= write_seed(dir, name, &s);
        }
    }

    /* Faults on the bus: lost front inverter, bad CRC, short DLC, repeated
     * counter, unknown and extended identifiers, then ticks. */
    memset(&s, 0, sizeof s);
    put8(&s, 0u);
    put32(&s, 0xFFFF0000u); /* near the clock's wrap */
    brake_inputs_t in = plant_at(22, 3600, 450);
    for (unsigned tick = 0u; tick < 14u; tick++) {
        for (unsigned idx = 0u; idx < CAN_MSGS_RX_COUNT; idx++) {
            if (idx == CAN_MSGS_RX_INV_FRONT_STATUS && tick > 10u) {
                continue;
            }
            hal_can_frame_t f;
            (void)can_msgs_pack_rx(idx, &in, (uint8_t)(tick & 0x0Fu), &f);
            if (tick == 5u && idx == CAN_MSGS_RX_BMS_LIMITS) {
                f.data[3] ^= 0x10u;
            }
            if (tick == 6u && idx == CAN_MSGS_RX_BMS_STATE) {
                f.dlc = 6u;
            }
            put_raw(&s, &f, 0u);
            if (tick == 7u && idx == CAN_MSGS_RX_WHEEL_SPEEDS_F) {
                put_raw(&s, &f, 1u);
            }
        }
        hal_can_frame_t junk = {.id = 0x7DFu, .extended = false, .dlc = 8u, .data = {1, 2, 3, 4, 5, 6, 7, 8}};
        put_raw(&s, &junk, 0u);
        junk.extended = true;
        junk.id = CAN_MSGS_ID_DRIVER_DEMAND;
        put_raw(&s, &junk, 0u);
        put_step(&s, CAN_MSGS_PERIOD_US);
    }
    put_step(&s, 100000u);
    bad |= write_seed(dir, "bus_faults", &s);
    return bad ? 1 : 0;
}
