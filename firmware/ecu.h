/* SPDX-License-Identifier: MIT */
/*
 * ECU application over CAN: the received frames (dbc/brake.dbc) become the
 * controller's brake_inputs_t, checked end to end (e2e.h), with the
 * documented reaction to lost or bad frames; the controller's outputs become
 * the transmitted frames. The application loop calls ecu_rx_frame() for every
 * received frame and ecu_step() once per control tick, time passed in; the
 * same code runs in build/host/brake_ecu, the SIL's in-process link and
 * the VCU image.
 *
 * Reaction (a bad frame is dropped and counted; its message keeps the last
 * valid values until it times out after E2E_TIMEOUT_PERIODS periods):
 * - INV_FRONT/REAR_STATUS timed out: that motor counts as faulted with no
 *   regen torque available;
 * - BMS_LIMITS or BMS_STATE timed out: charge power and current limits 0;
 * - DRIVER_DEMAND overdue (ECU_DEMAND_OVERDUE_PERIODS): BRAKE_LOST_DEMAND_OVERDUE,
 *   no traction; timed out: the last valid demand is held, the controller
 *   holds its brake demand for calib->demand_hold_us and then pushes the
 *   driver's master-cylinder pressure through (pushthru.h; diag.h:
 *   DIAG_ID_DEMAND_LOST safe state, no traction); a valid frame in which
 *   fewer than two of the three brake sensors give a reading (the others
 *   BRAKE_SENSOR_INVALID) is a lost demand at once (BRAKE_LOST_DEMAND), with
 *   the same hold and push-through: no vote is possible;
 * - WHEEL_SPEEDS_F/R timed out: the last valid wheel speeds are held, and
 *   the controller's diagnostics take regen out (DIAG_ID_WHEEL_SPEED_LOST
 *   regen off with those wheels out of the speed reference and the ABS);
 * - ESC_ACCEL timed out: the acceleration is ECU_ACCEL_UNKNOWN_mmps2, so the
 *   ABS speed reference may fall as fast as abs_decel_max (the fastest
 *   wheel leads it: slip control then cannot see four wheels sliding
 *   together, but never releases the brakes of a car that is not sliding).
 * - ESC_HYD_PRESSURE: the circuit pressures are BRAKE_PRESSURE_UNKNOWN_kPa
 *   in every tick no new frame came (late, timed out, or never sent by an
 *   ESC without circuit pressure sensors): the hydraulic monitor then does
 *   not judge (hyd_mon.h). The message only monitors the modulator, so its
 *   loss takes nothing else out; its timeout is counted and reported in
 *   VCU_E2E_COUNTERS like the others'.
 * Regen is then off, and the controller's hydraulic make-up of whatever regen
 * does not deliver (brake_ctrl.h) takes over at beta_b without a deceleration
 * hole. Before the first valid frame every message counts as timed out
 * (demand and wheel speeds 0).
 * Plant or bus dead (no frame at all; the caller keeps calling ecu_step on
 * its own clock): every received message times out together 4 periods after
 * the last frames, each counted once; regen off, the hydraulic requests
 * hold the last valid demand for calib->demand_hold_us, then push-through
 * until frames come back and DEMAND_LOST heals
 * (tests/sim/test_link_faults.py).
 */
#ifndef ECU_H
#define ECU_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_err.h"
#include "brake_ctrl.h"
#include "can_msgs.h"
#include "e2e.h"
#include "hal.h"
#include "secoc.h"

/* Errors are brake_err.h's (ecu_rx_frame returns the E2E or CAN code of a
 * rejected frame). */

/* DRIVER_DEMAND is overdue (BRAKE_LOST_DEMAND_OVERDUE: traction off) once
 * this many periods passed since its last valid frame: the frame due one
 * period after it is missing; the timeout comes at E2E_TIMEOUT_PERIODS. */
#define ECU_DEMAND_OVERDUE_PERIODS 2u
_Static_assert(ECU_DEMAND_OVERDUE_PERIODS < E2E_TIMEOUT_PERIODS, "traction is cut before the demand times out");

/* Acceleration reported to the controller while ESC_ACCEL is timed out. */
#define ECU_ACCEL_UNKNOWN_mmps2 BRAKE_ACCEL_UNKNOWN_mmps2

/* Freshness synchronisation (secoc.h): a request goes out while a received
 * message is unsynchronised, or after ECU_SYNC_REJECT_RUN rejected frames
 * in a row (more than 2^16 - 1 lost, a sender restarted higher), at most
 * once per ECU_SYNC_RETRY_US; a forgery between genuine frames starts no
 * request (the genuine frame ends the run). */
#define ECU_SYNC_REJECT_RUN 4u
#define ECU_SYNC_RETRY_US 100000u
#define ECU_SYNC_FRAMES_MAX (CAN_MSGS_TX_COUNT + 1u) /* the answers and a request */

/* Frame authentication (secoc.h), off until ecu_secoc_setup: one key,
 * freshness state and count per message in each direction. */
typedef struct {
    bool enabled;
    cmac_ctx_t rx_key[CAN_MSGS_RX_COUNT];
    cmac_ctx_t tx_key[CAN_MSGS_TX_COUNT];
    secoc_rx_t rx[CAN_MSGS_RX_COUNT];
    secoc_tx_t tx[CAN_MSGS_TX_COUNT];
    uint32_t auth_errors; /* frames dropped unauthenticated: wrong length, MAC or freshness, forged answers (saturating) */
    uint32_t auth_errors_stepped; /* auth_errors at the last ecu_step: more since is brake_inputs_t.auth_rejected */
    uint32_t unsynced_drops;  /* frames dropped because their receiver was not yet synchronised (saturating) */
    uint32_t fv_stored;       /* the senders' stored freshness reservation: their limit */
    uint8_t req_nonce[SECOC_NONCE_BYTES]; /* the nonce of the latest request */
    bool req_open;            /* a request went out: answers to req_nonce are taken */
    uint32_t req_us;          /* when it went out */
    uint32_t requests;        /* requests sent (saturating) */
    uint8_t ans_nonce[SECOC_NONCE_BYTES]; /* the nodes' latest request */
    bool ans_due;             /* ... not answered yet */
} ecu_secoc_t;

typedef struct {
    brake_ctrl_t ctrl;
    e2e_rx_t rx[CAN_MSGS_RX_COUNT];
    brake_inputs_t last;                  /* last valid values of every received signal */
    uint8_t tx_counter[CAN_MSGS_TX_COUNT];
    bool calib_id_sent;                   /* VCU_CALIB_ID went out since ecu_init */
    uint32_t calib_id_us;                 /* when it went out last */
    uint32_t unknown_ids;                 /* frames with an identifier the VCU does not receive */
    uint16_t timeout_mask;                /* bit CAN_MSGS_RX_*: timed out at the last ecu_step */
    uint16_t received_mask;               /* bit CAN_MSGS_RX_*: a valid frame came at least once */
    can_msgs_e2e_counters_t counters;     /* as last sent in VCU_E2E_COUNTERS */
    uint8_t exec_fault_mask;              /* BRAKE_EXEC_*, set by the application before ecu_step */
    uint32_t inv_ok_frames[2];            /* INV_FRONT/REAR_STATUS valid frames at the last ecu_inputs */
    uint32_t hyd_ok_frames;               /* ESC_HYD_PRESSURE valid frames at the last ecu_inputs */
    ecu_secoc_t secoc;
} ecu_t;

/* Reset e and the controller with calib. Returns BRAKE_OK, BRAKE_ERR_NULL or
 * BRAKE_ERR_CALIB (rejected by brake_ctrl_init). */
int ecu_init(ecu_t *e, const brake_calib_t *calib);

/* Authenticate every frame from now on: each received message's key
 * (rx_keys, index CAN_MSGS_RX_*) and each sent one's (tx_keys, CAN_MSGS_TX_*).
 * The senders start at fv_base, the node's stored freshness reservation
 * (secoc.h), and may use values up to fv_base + SECOC_FV_RESERVE_BLOCK: the
 * caller stores that value before the first frame goes out. The receivers
 * start unsynchronised: their frames are dropped (unsynced_drops, not an
 * authentication failure) until an answer to the ECU's request
 * (ecu_sync_frames) synchronises them. A received frame must then be a
 * secured frame (SECOC_FRAME_BYTES) that verifies before its E2E check; a
 * sent frame carries its trailer. Returns BRAKE_OK, BRAKE_ERR_NULL or
 * BRAKE_ERR_CRYPTO_KEY (e is then left without authentication). */
int ecu_secoc_setup(ecu_t *e, const uint8_t rx_keys[CAN_MSGS_RX_COUNT][AES_KEY_BYTES],
                    const uint8_t tx_keys[CAN_MSGS_TX_COUNT][AES_KEY_BYTES], uint32_t fv_base);

/* Whether the ECU wants to send a synchronisation request at now_us: a
 * received message unsynchronised or rejecting ECU_SYNC_REJECT_RUN frames
 * in a row, and no request within ECU_SYNC_RETRY_US. */
bool ecu_sync_wanted(const ecu_t *e, uint32_t now_us);

/* The synchronisation frames to send at now_us, before this tick's
 * ecu_step (an answer carries the last freshness value used, so it must go
 * out before the frames that use the next): the answers to the nodes'
 * latest request (one SECOC_SYNC_RESP_VCU per sent message) if one is due,
 * then, if nonce is not NULL and ecu_sync_wanted, a request carrying nonce
 * (SECOC_NONCE_BYTES fresh random bytes from the board). Returns how many
 * frames it wrote into out (0 without authentication). */
uint32_t ecu_sync_frames(ecu_t *e, uint32_t now_us, const uint8_t *nonce, hal_can_frame_t out[ECU_SYNC_FRAMES_MAX]);

/* Whether the senders need the next reservation stored: one is within
 * SECOC_FV_RESERVE_AHEAD of its limit. *fv_store is then the value to store;
 * once it is stored, ecu_secoc_reserved(e, *fv_store) raises the limits. */
bool ecu_secoc_reserve_due(const ecu_t *e, uint32_t *fv_store);
void ecu_secoc_reserved(ecu_t *e, uint32_t fv_stored);

/* Secure frame f in place with key and sender state tx: its payload
 * (SECOC_PAYLOAD_BYTES) gets the trailer after it and f the DLC
 * SECOC_FRAME_BYTES. Returns BRAKE_OK, or BRAKE_ERR_CAN_DLC (f is not one
 * payload long) or secoc_protect's error, f then unchanged (unauthenticated).
 * Used by both ends of a link (the plant side too). */
int ecu_frame_protect(cmac_ctx_t *key, secoc_tx_t *tx, hal_can_frame_t *f);

/* Whether f is a secured frame that authenticates with key and receiver
 * state rx (its payload is then f's first SECOC_PAYLOAD_BYTES): BRAKE_OK,
 * BRAKE_ERR_CRYPTO_MAC for a frame of another length, or secoc_verify's
 * error (counted in rx). */
int ecu_frame_verify(cmac_ctx_t *key, secoc_rx_t *rx, const hal_can_frame_t *f);

/* Take one received frame at now_us: with authentication, a
 * synchronisation request from the nodes is kept for ecu_sync_frames to
 * answer, an answer to the ECU's request synchronises its message's
 * receiver (a forged one is dropped and counted in auth_errors), and
 * for the other frames the secured frame's check comes first (a frame that fails it is dropped and counted in
 * e->secoc.auth_errors and never reaches the E2E check or the signals);
 * then the E2E check, then its signals. Returns BRAKE_OK,
 * BRAKE_ERR_UNKNOWN_ID, a BRAKE_ERR_E2E_* or BRAKE_ERR_CAN_DLC (counted), a
 * BRAKE_ERR_CRYPTO_* (counted), or BRAKE_ERR_NULL. */
int ecu_rx_frame(ecu_t *e, const hal_can_frame_t *f, uint32_t now_us);

/* One control tick at now_us: timeouts and reaction, brake_ctrl_step, and all
 * CAN_MSGS_TX_COUNT transmit frames into tx (index CAN_MSGS_TX_*). A frame
 * not due this tick (VCU_CALIB_ID between its CAN_MSGS_CALIB_ID_PERIOD_US)
 * has dlc 0 and must not be sent (ecu_tx_due). out (may be NULL) gets the
 * controller's outputs. Returns BRAKE_OK, BRAKE_ERR_NULL or the
 * controller's error. */
int ecu_step(ecu_t *e, uint32_t now_us, brake_outputs_t *out, hal_can_frame_t tx[CAN_MSGS_TX_COUNT]);

/* Whether a frame ecu_step wrote goes out this tick (dlc not 0); false for NULL. */
bool ecu_tx_due(const hal_can_frame_t *f);

/* How many of in's three brake-demand sensors give a reading (are not
 * BRAKE_SENSOR_INVALID): 0..3. */
unsigned ecu_demand_sources_valid(const brake_inputs_t *in);

/* The controller inputs ecu_step would use at now_us (timeouts evaluated,
 * reaction applied) into *in. Returns BRAKE_OK or BRAKE_ERR_NULL. */
int ecu_inputs(ecu_t *e, uint32_t now_us, brake_inputs_t *in);

#endif /* ECU_H */
