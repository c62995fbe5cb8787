/* SPDX-License-Identifier: MIT */
/*
 * VCU application loop of the STM32F405/407 image. Every control tick it
 * hands the received CAN frames (dbc/brake.dbc) to the firmware's ECU
 * application (firmware/ecu.h: E2E check, last valid values, timeout
 * reaction), adds the driver demand read from this board's pedal-travel and
 * master-cylinder sensors, runs the controller through ecu_step() with the
 * time, sends the transmit frames, sets the stop lamp and kicks the
 * watchdog. The calibration is the one generated const struct linked into
 * the image (calib_ma2020). The same ecu code runs in build/host/brake_ecu
 * and in the SIL's links.
 *
 * The pedal sensors are wired to this VCU, not on the bus: their reading
 * enters the ECU as a locally built DRIVER_DEMAND frame (counter and CRC
 * included), so it passes the same checks as a bus frame, and a failed ADC
 * conversion leaves the frame out, which times out after E2E_TIMEOUT_PERIODS
 * ticks like a lost pedal unit (reaction: regen off, hydraulic braking).
 * DRIVER_DEMAND is not in the CAN receive filters (can_ids.h), so no bus
 * frame competes with the local one.
 */
#include <stddef.h>

#include "board.h"
#include "brake_ctrl.h"
#include "calib_ma2020.h"
#include "can_ids.h"
#include "can_msgs.h"
#include "ecu.h"
#include "hal.h"
#include "startup.h"

#define PERMILLE_FULL 1000

#define ALIVE_COUNTER_MOD 16u

static ecu_t ecu;
static uint8_t demand_counter;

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

/* The local DRIVER_DEMAND frame from the ADC sensors, into the ECU. No frame
 * when a conversion fails: the message then times out. */
static void local_demand(uint32_t now_us)
{
    int32_t pedal_mV = 0;
    int32_t mcp_mV = 0;
    if (hal_adc_read_mV(BOARD_ADC_CH_PEDAL, &pedal_mV) != HAL_OK ||
        hal_adc_read_mV(BOARD_ADC_CH_MCP, &mcp_mV) != HAL_OK) {
        return;
    }
    brake_inputs_t d = {0};
    d.brake_pedal_permille = scale_sensor(pedal_mV, BOARD_PEDAL_ZERO_mV, BOARD_PEDAL_FULL_mV, PERMILLE_FULL);
    d.master_cyl_pressure_kPa = scale_sensor(mcp_mV, BOARD_MCP_ZERO_mV, BOARD_MCP_FULL_mV, BOARD_MCP_FULL_kPa);
    hal_can_frame_t f;
    if (can_msgs_pack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &d, demand_counter, &f) == CAN_MSGS_OK) {
        demand_counter = (uint8_t)((demand_counter + 1u) % ALIVE_COUNTER_MOD);
        (void)ecu_rx_frame(&ecu, &f, now_us);
    }
}

int main(void)
{
    if (board_init(calib_ma2020.tick_us) != BOARD_OK || ecu_init(&ecu, &calib_ma2020) != ECU_OK) {
        /* No watchdog kicks: the safe state is reset with actuators off. */
        for (;;) {
            __asm__ volatile("" ::: "memory");
        }
    }
    for (;;) {
        (void)board_tick_wait();
        const uint32_t now_us = hal_time_now_us();
        hal_can_frame_t f;
        while (hal_can_receive(&f) == HAL_OK) {
            (void)ecu_rx_frame(&ecu, &f, now_us); /* rejected frames are counted by the ECU */
        }
        local_demand(now_us);
        brake_outputs_t out;
        hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
        (void)ecu_step(&ecu, now_us, &out, tx); /* always writes safe outputs and frames */
        for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
            (void)hal_can_send(&tx[i]); /* a full mailbox drops this tick's frame; the next tick resends */
        }
        hal_brake_lamp_set(out.brake_lamp_on);
        hal_watchdog_kick();
    }
}
