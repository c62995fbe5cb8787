/* SPDX-License-Identifier: MIT */
/*
 * The ECU application loop, written once against hal/hal.h and linked with a
 * board's HAL: hal/cortexm/ in the VCU image (firmware/app/vcu_main.c), or
 * hal/linux/ in the host ECU process build/host/brake_ecu (its start-up in
 * host_sim/ecu/brake_ecu_main.c). Each control tick: every received frame to
 * ecu_rx_frame(), the board's local demand sensors if it has any (as a
 * locally built DRIVER_DEMAND frame), ecu_step(), every transmit frame to
 * hal_can_send(), the stop lamp, the watchdog kick, and hal_tick_done() (a
 * host transport's reply).
 *
 * Execution integrity: app_init refuses a calibration whose CRC fails
 * (nothing starts); each tick checks one chunk of it (calib_check_scan_step,
 * the whole image every sizeof(brake_calib_t) / CALIB_CHECK_SCAN_CHUNK_BYTES
 * ticks) and hands the board's execution faults (hal_exec_faults) to the
 * controller as brake_inputs_t.exec_fault_mask: tick overrun and CRC failure
 * raise DIAG_ID_EXEC (latched safe state), receive overflow, bus-off and
 * transmit errors DIAG_ID_CAN_BUS (regen off while present). Faults found
 * after the step (an overrun of the step itself, a frame that did not go
 * out) go to the next tick's step. The watchdog is kicked only when the step
 * returned BRAKE_OK, finished before the next tick began, the calibration
 * scan has found nothing and DIAG_ID_EXEC is not latched: otherwise the
 * kicks stop and the watchdog resets the VCU. What a tick is belongs to the board's
 * hal_tick_wait(): the VCU's SysTick, one plant message in lockstep, or a
 * monotonic period in real time.
 *
 * Local sensors enter the ECU as a DRIVER_DEMAND frame (counter and CRC
 * included), so they pass the same checks as a bus frame; a failed
 * conversion leaves the frame out, which times out after E2E_TIMEOUT_PERIODS
 * ticks like a lost pedal unit (regen off, hydraulic braking). On the VCU
 * DRIVER_DEMAND is not in the CAN receive filters, so no bus frame competes
 * with the local one.
 */
#ifndef APP_H
#define APP_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_calib.h"
#include "brake_err.h"
#include "brake_ctrl.h"
#include "calib_check.h"
#include "calpage.h"
#include "ecu.h"
#include "xcp.h"

/* Commands from a calibration tool served per tick at most (app_xcp_start):
 * bounds the work after the step (a DOWNLOAD checks the whole page). */
#define APP_XCP_COMMANDS_PER_TICK 4u

typedef struct {
    ecu_t ecu;
    brake_outputs_t out;      /* outputs of the last tick */
    uint32_t now_us;          /* time of the last tick */
    uint32_t rx_frames;       /* received frames the last tick took (local demand not counted) */
    uint8_t demand_counter;   /* alive counter of the local DRIVER_DEMAND frame */
    const brake_calib_t *calib;       /* the calibration in use (its CRC is scanned) */
    calib_check_scan_t crc_scan;      /* the periodic CRC scan over *calib */
    bool calib_crc_failed;            /* a scan found *calib changed: stays until app_init */
    uint8_t calib_fault;              /* CALIB_IMAGE_* of app_init's start-up check (CALIB_IMAGE_OK: passed) */
    uint8_t exec_late;                /* BRAKE_EXEC_* found after the last step, for the next one */
    bool kicked;                      /* the last tick kicked the watchdog */
    uint32_t ticks;                   /* ticks since app_init (measured: a gap in a DAQ record is a lost sample) */
    bool xcp_on;                      /* app_xcp_start ran: the controller runs on cal's ECU page */
    uint32_t cal_commits;             /* cal.commits when the CRC scan last restarted */
    calpage_t cal;                    /* calibration pages for the tool (calpage.h) */
    xcp_t xcp;                        /* the XCP slave (xcp.h) */
} app_t;

/* Check calib as an image (calib_check_image: magic, layout version,
 * length, CRC), start the board's tick at calib->tick_us, then reset the
 * ECU with calib (which must outlive app). BRAKE_OK, BRAKE_ERR_NULL,
 * BRAKE_ERR_TICK (the board refused calib->tick_us; nothing started) or
 * BRAKE_ERR_CALIB (the image check failed, or ecu_init rejected it).
 * A failed image check is the start-up safe state: nothing is started (no
 * tick, no frames, no watchdog: the actuator nodes time the VCU out and
 * brake on their own), app->calib_fault says what failed and app->out
 * holds the safe outputs with the diagnostic: no torque, no pressure
 * request, hydraulic push-through (the driver's pressure, which needs no
 * calibration), BRAKE_DIAG_CALIB_INVALID, and DIAG_ID_EXEC active and
 * latched with one occurrence. */
int app_init(app_t *app, const brake_calib_t *calib);

/* Authenticate the bus (ecu_secoc_setup) with the message keys: the
 * board's stored freshness reservation (hal_fv_load) is the senders' base,
 * the next one is stored (hal_fv_store) before any frame uses it, and the
 * first synchronisation request goes out at once (hal_can_flush). Each
 * tick then stores the next reservation when due and sends the
 * synchronisation frames (answers, requests with a nonce from
 * hal_random_fill) before the step's frames. Call after app_init, before
 * the first tick. BRAKE_OK, BRAKE_ERR_NULL, BRAKE_ERR_IO (the store cannot
 * be read or written, or the request cannot be sent: the caller must not
 * start unauthenticated) or BRAKE_ERR_CRYPTO_KEY. */
int app_secoc_start(app_t *app, const uint8_t rx_keys[CAN_MSGS_RX_COUNT][AES_KEY_BYTES],
                    const uint8_t tx_keys[CAN_MSGS_TX_COUNT][AES_KEY_BYTES]);

/* Serve a calibration tool over the board's XCP transport (hal_xcp_*):
 * the controller moves to a RAM working copy of the calibration
 * (calpage.h), which the tool reads and writes, each write checked by
 * calib_check as a whole before it takes effect; the measurement regions
 * are the outputs (out), the received inputs (ecu.last), the controller's
 * state (ecu.ctrl), ticks and now_us, at the addresses hal_xcp_address
 * gives (the linked ELF's, those of the A2L). id (id_len bytes) is the
 * GET_ID answer, the A2L's name, and must outlive app. Each tick, after its
 * step and reply (hal_tick_done): the DAQ lists are sampled and sent, then
 * up to APP_XCP_COMMANDS_PER_TICK commands served; a write or a page switch
 * restarts the CRC scan over the page the controller then runs on. Call
 * after app_init, before the first tick. BRAKE_OK, BRAKE_ERR_NULL,
 * BRAKE_ERR_IO (the board has no XCP transport; nothing changed) or
 * BRAKE_ERR_ACCESS (an address not representable). */
int app_xcp_start(app_t *app, const char *id, uint32_t id_len);

/* One control tick at now_us (the board's time of this tick). BRAKE_OK,
 * BRAKE_ERR_NULL or BRAKE_ERR_IO (hal_tick_done failed). */
int app_tick(app_t *app, uint32_t now_us);

/* The loop: wait for the tick, app_tick at hal_time_now_us(), repeat.
 * Returns only when the board ends it: BRAKE_OK (hal_tick_wait stopped),
 * BRAKE_ERR_NULL or BRAKE_ERR_IO. */
int app_run(app_t *app);

#endif /* APP_H */
