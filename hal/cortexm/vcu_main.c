/* SPDX-License-Identifier: MIT */
/*
 * VCU application loop of the STM32F405/407 image: every control tick it
 * reads the inputs through hal/hal.h, runs brake_ctrl_step() with the time,
 * writes the requests back and kicks the watchdog. The calibration is the
 * one generated const struct linked into the image (calib_ma2020).
 *
 * CAN signal decoding and encoding wait for issue 4's DBC: received frames
 * are drained and counted, the motors are reported unavailable (fault bits
 * set, no regen) so the controller brakes hydraulically, and the requests go
 * out as provisional little-endian int32 pairs on CAN_ID_VCU_MOTOR_REQ and
 * CAN_ID_VCU_HYD_REQ.
 */
#include <stddef.h>

#include "board.h"
#include "brake_ctrl.h"
#include "calib_ma2020.h"
#include "can_ids.h"
#include "hal.h"
#include "startup.h"

#define PERMILLE_FULL 1000

static brake_ctrl_t ctrl;

/* Linear sensor scaling, clamped to [0, full]; (mV - zero) <= 3300 and
 * full <= 20000 keep the product far inside int32. */
static int32_t scale_sensor(int32_t mV, int32_t zero_mV, int32_t full_mV, int32_t full)
{
    int32_t x = mV - zero_mV;
    if (x < 0) {
        x = 0;
    }
    const int32_t span = full_mV - zero_mV;
    if (x > span) {
        x = span;
    }
    return (x * full + span / 2) / span;
}

static void put_i32(uint8_t *d, int32_t v)
{
    const uint32_t u = (uint32_t)v;
    for (uint32_t i = 0u; i < 4u; i++) {
        d[i] = (uint8_t)(u >> (8u * i));
    }
}

static void send_pair(uint32_t id, int32_t a, int32_t b)
{
    hal_can_frame_t f = {.id = id, .extended = false, .dlc = 8u, .data = {0}};
    put_i32(&f.data[0], a);
    put_i32(&f.data[4], b);
    (void)hal_can_send(&f); /* a busy bus drops this tick's frame; the next tick resends */
}

static void read_inputs(brake_inputs_t *in)
{
    *in = (brake_inputs_t){0};
    in->now_us = hal_time_now_us();
    int32_t mV = 0;
    if (hal_adc_read_mV(BOARD_ADC_CH_PEDAL, &mV) == HAL_OK) {
        in->brake_pedal_permille = scale_sensor(mV, BOARD_PEDAL_ZERO_mV, BOARD_PEDAL_FULL_mV, PERMILLE_FULL);
    }
    if (hal_adc_read_mV(BOARD_ADC_CH_MCP, &mV) == HAL_OK) {
        in->master_cyl_pressure_kPa = scale_sensor(mV, BOARD_MCP_ZERO_mV, BOARD_MCP_FULL_mV, BOARD_MCP_FULL_kPa);
    }
    hal_can_frame_t f;
    while (hal_can_receive(&f) == HAL_OK) {
        /* Decoded once issue 4 defines the DBC. */
    }
    in->motor_fault_front = true;
    in->motor_fault_rear = true;
}

int main(void)
{
    if (board_init(calib_ma2020.tick_us) != BOARD_OK || brake_ctrl_init(&ctrl, &calib_ma2020) != BRAKE_OK) {
        /* No watchdog kicks: the safe state is reset with actuators off. */
        for (;;) {
            __asm__ volatile("" ::: "memory");
        }
    }
    for (;;) {
        (void)board_tick_wait();
        brake_inputs_t in;
        brake_outputs_t out;
        read_inputs(&in);
        (void)brake_ctrl_step(&ctrl, &in, &out); /* always writes safe outputs */
        hal_brake_lamp_set(out.brake_lamp_on);
        send_pair(CAN_ID_VCU_MOTOR_REQ, out.motor_torque_front_mNm, out.motor_torque_rear_mNm);
        send_pair(CAN_ID_VCU_HYD_REQ, out.hyd_pressure_front_kPa, out.hyd_pressure_rear_kPa);
        hal_watchdog_kick();
    }
}
