/* SPDX-License-Identifier: MIT */
#include "app.h"

#include <stddef.h>

#include "calib_check.h"
#include "can_msgs.h"
#include "diag.h"
#include "e2e.h"
#include "hal.h"
#include "mode.h"

/* The start-up safe state of a calibration that failed its image check
 * (app.h): nothing of it is used. */
static void calib_fault_outputs(brake_outputs_t *out)
{
    *out = (brake_outputs_t){0};
    out->mode = BRAKE_MODE_DRIVE;
    out->hyd_push_through = true;
    out->diag_flags = BRAKE_DIAG_CALIB_INVALID;
    out->diag_active_mask = DIAG_BIT(DIAG_ID_EXEC);
    out->diag_latched_mask = DIAG_BIT(DIAG_ID_EXEC);
    out->diag_occ_id = (uint8_t)DIAG_ID_EXEC;
    out->diag_occ_count = 1u;
}

int app_init(app_t *app, const brake_calib_t *calib)
{
    if (app == NULL || calib == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    app->now_us = 0u;
    app->rx_frames = 0u;
    app->demand_counter = 0u;
    app->calib = calib;
    app->exec_late = 0u;
    app->calib_crc_failed = false;
    app->kicked = false;
    app->ticks = 0u;
    app->xcp_on = false;
    app->cal_commits = 0u;
    app->calib_fault = CALIB_IMAGE_OK;
    calib_check_scan_init(&app->crc_scan);
    /* A calibration that fails its image check is never used: nothing is
     * started, so on the VCU the actuators stay off and no watchdog runs. */
    const uint8_t fault = calib_check_image(calib);
    if (fault != CALIB_IMAGE_OK) {
        app->calib_fault = fault;
        calib_fault_outputs(&app->out);
        return (int)BRAKE_ERR_CALIB;
    }
    /* Board first: on the VCU a refused period leaves everything off, watchdog included. */
    if (hal_tick_start(calib->tick_us) != HAL_OK) {
        return (int)BRAKE_ERR_TICK;
    }
    return (ecu_init(&app->ecu, calib) == (int)BRAKE_OK) ? (int)BRAKE_OK : (int)BRAKE_ERR_CALIB;
}

/* The synchronisation frames of this tick (ecu_sync_frames): a fresh
 * nonce from the board only when a request is wanted. */
static uint32_t sync_frames(app_t *app, uint32_t now_us, hal_can_frame_t out[ECU_SYNC_FRAMES_MAX])
{
    uint8_t nonce[SECOC_NONCE_BYTES];
    const uint8_t *use = NULL;
    if (ecu_sync_wanted(&app->ecu, now_us) && hal_random_fill(nonce, SECOC_NONCE_BYTES) == HAL_OK) {
        use = nonce;
    }
    return ecu_sync_frames(&app->ecu, now_us, use, out);
}

int app_secoc_start(app_t *app, const uint8_t rx_keys[CAN_MSGS_RX_COUNT][AES_KEY_BYTES],
                    const uint8_t tx_keys[CAN_MSGS_TX_COUNT][AES_KEY_BYTES])
{
    if (app == NULL || rx_keys == NULL || tx_keys == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    uint32_t fv_base = 0u;
    if (hal_fv_load(&fv_base) != HAL_OK) {
        return (int)BRAKE_ERR_IO;
    }
    /* The reservation is stored before any frame uses it. */
    if (hal_fv_store(secoc_fv_reservation(fv_base)) != HAL_OK) {
        return (int)BRAKE_ERR_IO;
    }
    if (ecu_secoc_setup(&app->ecu, rx_keys, tx_keys, fv_base) != (int)BRAKE_OK) {
        return (int)BRAKE_ERR_CRYPTO_KEY;
    }
    /* The first request goes out now, so the answers can come before the
     * first tick's frames. */
    hal_can_frame_t sync[ECU_SYNC_FRAMES_MAX];
    const uint32_t n = sync_frames(app, app->now_us, sync);
    for (uint32_t i = 0u; i < n; i++) {
        (void)hal_can_send(&sync[i]);
    }
    return (hal_can_flush() == HAL_OK) ? (int)BRAKE_OK : (int)BRAKE_ERR_IO;
}

/* The board's execution faults as the controller's BRAKE_EXEC_* bits (a
 * sensor out of range reaches it as an invalid reading instead: local_demand). */
static uint8_t exec_bits(uint32_t hal_faults)
{
    uint8_t m = 0u;
    if ((hal_faults & HAL_EXEC_TICK_OVERRUN) != 0u) {
        m |= (uint8_t)BRAKE_EXEC_TICK_OVERRUN;
    }
    if ((hal_faults & HAL_EXEC_RX_OVERFLOW) != 0u) {
        m |= (uint8_t)BRAKE_EXEC_RX_OVERFLOW;
    }
    if ((hal_faults & HAL_EXEC_BUS_OFF) != 0u) {
        m |= (uint8_t)BRAKE_EXEC_BUS_OFF;
    }
    if ((hal_faults & HAL_EXEC_TX_ERROR) != 0u) {
        m |= (uint8_t)BRAKE_EXEC_TX_ERROR;
    }
    return m;
}

/* A board reading as the controller's: an out-of-range sensor gives none. */
static int32_t sensor_value(int32_t hal_value)
{
    return (hal_value == HAL_SENSOR_INVALID) ? BRAKE_SENSOR_INVALID : hal_value;
}

/* The board's demand sensors, as a local DRIVER_DEMAND frame into the ECU.
 * No frame when the board has none or a conversion fails: over a bus the
 * message comes from the pedal unit, on the VCU it then times out
 * (DEMAND_LOST). A sensor out of range goes in as BRAKE_SENSOR_INVALID:
 * the vote leaves it out, and with fewer than two left the ECU counts the
 * demand lost (ecu.h) rather than braking on a broken reading. */
static void local_demand(app_t *app, uint32_t now_us)
{
    int32_t pedal_permille = 0;
    int32_t pedal_b_permille = 0;
    int32_t mcp_kPa = 0;
    if (hal_demand_read(&pedal_permille, &pedal_b_permille, &mcp_kPa) != HAL_OK) {
        return;
    }
    brake_inputs_t d = {0};
    d.brake_pedal_permille = sensor_value(pedal_permille);
    d.brake_pedal_b_permille = sensor_value(pedal_b_permille);
    d.master_cyl_pressure_kPa = sensor_value(mcp_kPa);
    hal_can_frame_t f;
    if (can_msgs_pack_rx(CAN_MSGS_RX_DRIVER_DEMAND, &d, app->demand_counter, &f) == (int)BRAKE_OK) {
        app->demand_counter = (uint8_t)((app->demand_counter + 1u) % E2E_COUNTER_MOD);
        (void)ecu_rx_frame(&app->ecu, &f, now_us);
    }
}

/* A region of the tool at object p's ELF address (p: a character-type view
 * of the object, which C and MISRA rule 11.3 allow). */
static int xcp_region(app_t *app, const uint8_t *p, uint32_t size)
{
    uint32_t addr = 0u;
    if (hal_xcp_address(p, &addr) != HAL_OK) {
        return (int)BRAKE_ERR_ACCESS;
    }
    return xcp_region_add(&app->xcp, addr, p, size);
}

int app_xcp_start(app_t *app, const char *id, uint32_t id_len)
{
    if (app == NULL || id == NULL || app->calib == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    const uint32_t packet_max = hal_xcp_packet_max();
    if (packet_max == 0u) {
        return (int)BRAKE_ERR_IO;
    }
    if (calpage_init(&app->cal, app->calib) != (int)BRAKE_OK) {
        return (int)BRAKE_ERR_CALIB;
    }
    xcp_init(&app->xcp, packet_max, app->calib->tick_us);
    uint32_t cal_addr = 0u;
    uint32_t id_addr = 0u;
    if (hal_xcp_address(&app->cal.working, &cal_addr) != HAL_OK || hal_xcp_address(id, &id_addr) != HAL_OK ||
        xcp_cal_add(&app->xcp, cal_addr, &app->cal) != (int)BRAKE_OK ||
        xcp_id_set(&app->xcp, id_addr, id, id_len) != (int)BRAKE_OK ||
        xcp_region(app, (const uint8_t *)&app->out, (uint32_t)sizeof app->out) != (int)BRAKE_OK ||
        xcp_region(app, (const uint8_t *)&app->ecu.last, (uint32_t)sizeof app->ecu.last) != (int)BRAKE_OK ||
        xcp_region(app, (const uint8_t *)&app->ecu.ctrl, (uint32_t)sizeof app->ecu.ctrl) != (int)BRAKE_OK ||
        xcp_region(app, (const uint8_t *)&app->ticks, (uint32_t)sizeof app->ticks) != (int)BRAKE_OK ||
        xcp_region(app, (const uint8_t *)&app->now_us, (uint32_t)sizeof app->now_us) != (int)BRAKE_OK) {
        return (int)BRAKE_ERR_ACCESS;
    }
    /* The working page is a byte-for-byte copy, so the controller carries
     * on unchanged; the scan starts over on it. */
    if (brake_ctrl_calib_set(&app->ecu.ctrl, calpage_active(&app->cal)) != (int)BRAKE_OK) {
        return (int)BRAKE_ERR_CALIB;
    }
    app->calib = calpage_active(&app->cal);
    app->cal_commits = app->cal.commits;
    calib_check_scan_init(&app->crc_scan);
    app->xcp_on = true;
    return (int)BRAKE_OK;
}

/* After the tick: this tick's DAQ sample out, then the tool's commands. A
 * write accepted or a page switched restarts the CRC scan on the page the
 * controller runs on from the next step (a scan half over the old bytes
 * would otherwise report a failure that is none). */
static void xcp_service(app_t *app, uint32_t now_us)
{
    if (!app->xcp_on) {
        return;
    }
    uint8_t pkt[XCP_PACKET_MAX];
    uint8_t res[XCP_PACKET_MAX];
    xcp_daq_event(&app->xcp, now_us);
    for (uint32_t n = xcp_daq_next(&app->xcp, pkt); n != 0u; n = xcp_daq_next(&app->xcp, pkt)) {
        if (hal_xcp_send(pkt, n) != HAL_OK) {
            xcp_daq_abort(&app->xcp);
            break;
        }
    }
    for (uint32_t i = 0u; i < APP_XCP_COMMANDS_PER_TICK; i++) {
        uint32_t len = 0u;
        if (hal_xcp_receive(pkt, XCP_PACKET_MAX, &len) != HAL_OK) {
            break;
        }
        const uint32_t n = xcp_command(&app->xcp, pkt, len, now_us, res);
        if (n != 0u) {
            (void)hal_xcp_send(res, n); /* a lost response: the tool times out and repeats */
        }
    }
    const brake_calib_t *active = calpage_active(&app->cal);
    if (active != app->calib || app->cal.commits != app->cal_commits) {
        if (brake_ctrl_calib_set(&app->ecu.ctrl, active) == (int)BRAKE_OK) {
            app->calib = active;
        }
        app->cal_commits = app->cal.commits;
        calib_check_scan_init(&app->crc_scan);
    }
}

int app_tick(app_t *app, uint32_t now_us)
{
    if (app == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    app->now_us = now_us;
    app->ticks++;
    app->rx_frames = 0u;
    app->kicked = false;
    hal_can_frame_t f;
    while (hal_can_receive(&f) == HAL_OK) {
        (void)ecu_rx_frame(&app->ecu, &f, now_us); /* rejected frames are counted by the ECU */
        app->rx_frames++;
    }
    local_demand(app, now_us);
    /* One chunk of the calibration per tick; a mismatch stays (the flash
     * does not heal). */
    if (calib_check_scan_step(&app->crc_scan, app->calib) != BRAKE_OK) {
        app->calib_crc_failed = true;
    }
    /* Faults since the last tick, and those that came after its step. */
    uint8_t exec = (uint8_t)(app->exec_late | exec_bits(hal_exec_faults()));
    if (app->calib_crc_failed) {
        exec |= (uint8_t)BRAKE_EXEC_CALIB_CRC;
    }
    app->ecu.exec_fault_mask = exec;
    /* Authentication: the next freshness reservation once it is due (the
     * senders stop at the stored one), and the synchronisation frames,
     * made before the step and sent before its frames (ecu.h). */
    uint32_t reserve = 0u;
    if (ecu_secoc_reserve_due(&app->ecu, &reserve) && hal_fv_store(reserve) == HAL_OK) {
        ecu_secoc_reserved(&app->ecu, reserve);
    }
    hal_can_frame_t sync[ECU_SYNC_FRAMES_MAX];
    const uint32_t nsync = sync_frames(app, now_us, sync);
    hal_can_frame_t tx[CAN_MSGS_TX_COUNT];
    const int rc = ecu_step(&app->ecu, now_us, &app->out, tx); /* always writes safe outputs and frames */
    bool sent_all = true;
    for (uint32_t i = 0u; i < nsync; i++) {
        if (hal_can_send(&sync[i]) != HAL_OK) {
            sent_all = false;
        }
    }
    for (unsigned i = 0u; i < CAN_MSGS_TX_COUNT; i++) {
        if (!ecu_tx_due(&tx[i])) {
            continue; /* a low-rate frame between its periods */
        }
        if (hal_can_send(&tx[i]) != HAL_OK) {
            sent_all = false; /* a full mailbox drops this tick's frame; the next tick resends */
        }
    }
    hal_brake_lamp_set(app->out.brake_lamp_on);
    /* What happened while the step ran goes to the next tick's step; an
     * overrun found now means this step did not finish in time. */
    const uint32_t late = hal_exec_faults();
    app->exec_late = exec_bits(late);
    if (!sent_all) {
        app->exec_late |= (uint8_t)BRAKE_EXEC_TX_ERROR;
    }
    /* The kick only for a step that finished in time with its self-checks
     * passed: a loop that stops, overruns, fails its step or runs on a bad
     * calibration lets the watchdog reset the VCU. */
    const bool exec_latched = (app->out.diag_latched_mask & DIAG_BIT(DIAG_ID_EXEC)) != 0u;
    if (rc == (int)BRAKE_OK && !exec_latched && !app->calib_crc_failed && (late & HAL_EXEC_TICK_OVERRUN) == 0u &&
        (exec & (uint8_t)BRAKE_EXEC_TICK_OVERRUN) == 0u) {
        hal_watchdog_kick();
        app->kicked = true;
    }
    const int done = hal_tick_done();
    /* The tool's work comes after the tick's reply, off the control path. */
    xcp_service(app, now_us);
    return (done == HAL_OK) ? (int)BRAKE_OK : (int)BRAKE_ERR_IO;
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
