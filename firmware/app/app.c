/* SPDX-License-Identifier: MIT */
#include "app.h"

#include <stddef.h>

#include "can_msgs.h"
#include "e2e.h"
#include "hal.h"

int app_init(app_t *app, const brake_calib_t *calib)
{
    if (app == NULL || calib == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    app->now_us = 0u;
    app->rx_frames = 0u;
    app->demand_counter = 0u;
    /* Board first: on the VCU a refused period leaves everything off, watchdog included. */
    if (hal_tick_start(calib->tick_us) != HAL_OK) {
        return (int)BRAKE_ERR_TICK;
    }
    return (ecu_init(&app->ecu, calib) == (int)BRAKE_OK) ? (int)BRAKE_OK : (int)BRAKE_ERR_CALIB;
}

/* The board's demand sensors, as a local DRIVER_DEMAND frame into the ECU.
 * No frame when the board has none or a conversion fails: over a bus the
 * message comes from the pedal unit, on the VCU it then times out. */
static void local_demand(app_t *app, uint32_t now_us)
{
    int32_t pedal_permille = 0;
    int32_t pedal_b_permille = 0;
    int32_t mcp_kPa = 0;
    if (hal_demand_read(&pedal_permille, &pedal_b_permille, &mcp_kPa) != HAL_OK) {
        return;
    }
    brake_inputs_t d = {0};
    d.brake_pedal_permille = pedal_permille;
    d.brake_pedal_b_permille = pedal_b_permille;
    d.master_cyl_pressure_kPa = mcp_kPa;
    hal_can_frame_t f;
    if (can_msgs_pack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &d, app->demand_counter, &f) == (int)BRAKE_OK) {
        app->demand_counter = (uint8_t)((app->demand_counter + 1u) % E2E_COUNTER_MOD);
        (void)ecu_rx_frame(&app->ecu, &f, now_us);
    }
}

int app_tick(app_t *app, uint32_t now_us)
{
    if (app == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    app->now_us = now_us;
    app->rx_frames = 0u;
    hal_can_frame_t f;
    while (hal_can_receive(&f) == HAL_OK) {
        (void)ecu_rx_frame(&app->ecu, &f, now_us); /* rejected frames are counted by the ECU */
        app->rx_frames++;
    }
    local_demand(app, now_us);
    hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
    (void)ecu_step(&app->ecu, now_us, &app->out, tx); /* always writes safe outputs and frames */
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        (void)hal_can_send(&tx[i]); /* a full mailbox drops this tick's frame; the next tick resends */
    }
    hal_brake_lamp_set(app->out.brake_lamp_on);
    /* The one kick, every tick: a loop that stops ticking lets the watchdog reset the VCU. */
    hal_watchdog_kick();
    return (hal_tick_done() == HAL_OK) ? (int)BRAKE_OK : (int)BRAKE_ERR_IO;
}

int app_run(app_t *app)
{
    if (app == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    for (;;) {
        if (hal_tick_wait() != HAL_OK) {
            return (int)BRAKE_OK;
        }
        const int rc = app_tick(app, hal_time_now_us());
        if (rc != (int)BRAKE_OK) {
            return rc;
        }
    }
}
