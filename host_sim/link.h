/* SPDX-License-Identifier: MIT */
/*
 * Plant side of the SIL's CAN links: per controller tick, the
 * sensor, inverter and BMS values become the received frames of
 * dbc/brake.dbc (firmware/can_msgs.h, with alive counters and CRCs), and the
 * ECU's transmitted frames become brake_outputs_t again. The in-process link
 * runs the ECU application (firmware/ecu.h) in the same process; the LCM link
 * (host_sim/lcm/link_lcm.h) carries the same frames to build/host/brake_ecu.
 */
#ifndef LINK_H
#define LINK_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "brake_ctrl.h"
#include "can_msgs.h"
#include "ecu.h"
#include "fv_file.h"
#include "hal.h"
#include "secoc.h"

#define LINK_OK 0
#define LINK_ERR_PARAM (-2)
#define LINK_ERR_FRAME (-3)   /* an ECU frame is missing, repeated, unknown or fails its CRC */
#define LINK_ERR_PEER (-4)    /* the ECU process does not answer or exited */

/* Faults the plant side can inject into the frames it sends (sil --link-fault). */
#define LINK_FAULT_NONE 0
#define LINK_FAULT_INV_FRONT_STOP 1  /* INV_FRONT_STATUS not sent */
#define LINK_FAULT_BMS_CRC 2         /* BMS_LIMITS with one payload bit flipped after the CRC */
#define LINK_FAULT_BMS_STALE 3       /* BMS_LIMITS with its alive counter frozen */
#define LINK_FAULT_BMS_DLC 4         /* BMS_LIMITS with DLC 7 */
#define LINK_FAULT_UNKNOWN_IDS 5     /* LINK_FLOOD_FRAMES extra frames with IDs nobody receives */
#define LINK_FAULT_DEMAND_STOP 6     /* DRIVER_DEMAND not sent */
#define LINK_FAULT_BMS_STOP 7        /* BMS_LIMITS and BMS_STATE not sent */
#define LINK_FAULT_ACCEL_STOP 8      /* ESC_ACCEL not sent */
#define LINK_FAULT_WHEELS_FRONT_STOP 9 /* WHEEL_SPEEDS_F not sent */
#define LINK_FAULT_INV_REAR_STOP 10  /* INV_REAR_STATUS not sent */
#define LINK_FAULT_HYD_PRESSURE_STOP 11 /* ESC_HYD_PRESSURE not sent */
/* Forgeries an attacker on the bus could send, with authentication on
 * (link_plant_auth): before each genuine frame of every received message,
 * one more of the same message carrying an emergency brake demand, full
 * accelerator, stopped wheels and no regen limit (its E2E CRC and counter
 * right: anyone can compute them), */
#define LINK_FAULT_FORGE_NOKEY 12    /* ... with a guessed MAC */
#define LINK_FAULT_FORGE_WRONGKEY 13 /* ... authenticated with another key */
#define LINK_FAULT_FORGE_UNSECURED 14 /* ... as an unauthenticated 8-byte frame */
#define LINK_FAULT_REPLAY 15         /* or, instead, a replay of that message's genuine frame of LINK_REPLAY_TICK */
/* The same against the frames the VCU sends (its torque, pressure and ABS
 * requests, status, lamp and diagnostics), as the nodes receive them: before
 * each genuine one, one more of the same message commanding full drive
 * torque on both motors, no hydraulic pressure, no ABS and the lamp off, */
#define LINK_FAULT_FORGE_VCU_NOKEY 16    /* ... with a guessed MAC */
#define LINK_FAULT_FORGE_VCU_WRONGKEY 17 /* ... authenticated with another key */
#define LINK_FAULT_FORGE_VCU_UNSECURED 18 /* ... as an unauthenticated 8-byte frame */
#define LINK_FAULT_REPLAY_VCU 19         /* or a replay of that message's genuine frame of LINK_REPLAY_TICK */
#define LINK_FAULT_NAMES                                                                                 \
    "inv-front-stop, bms-crc, bms-stale, bms-dlc, unknown-ids, demand-stop, bms-stop, accel-stop, "     \
    "wheels-front-stop, inv-rear-stop, hyd-pressure-stop, forge-nokey, forge-wrongkey, forge-unsecured, " \
    "replay, forge-vcu-nokey, forge-vcu-wrongkey, forge-vcu-unsecured, replay-vcu"
/* The nodes' report of an attack on the VCU's frames, as the VCU's own
 * DIAG_ID_AUTH (firmware/diag.c): rejected frames in this many ticks in a
 * row raise it, this many ticks without one heal it. */
#define LINK_NODES_AUTH_DEBOUNCE_TICKS 4u
#define LINK_NODES_AUTH_HEAL_TICKS 200u
#define LINK_FLOOD_FRAMES 8u
#define LINK_PLANT_SYNC_FRAMES (CAN_MSGS_RX_COUNT + 1u) /* the answers to the VCU and a request */
#define LINK_PLANT_MAX_FRAMES (2u * CAN_MSGS_RX_COUNT + LINK_FLOOD_FRAMES + LINK_PLANT_SYNC_FRAMES)
#define LINK_ECU_MAX_FRAMES (CAN_MSGS_TX_COUNT + ECU_SYNC_FRAMES_MAX) /* what the ECU sends in a tick */
#define LINK_SYNC_RETRY_TICKS (ECU_SYNC_RETRY_US / CAN_MSGS_PERIOD_US) /* the plant's request again, as the ECU's */
#define LINK_REPLAY_TICK 10u         /* the tick whose genuine frames a replay sends again */

/* True for the faults that forge authenticated traffic (they need keys);
 * link_fault_forges_vcu: those against the frames the VCU sends. */
bool link_fault_forges(int kind);
bool link_fault_forges_vcu(int kind);

typedef struct {
    int kind;                           /* LINK_FAULT_* */
    uint64_t tick_from;                 /* first tick with the fault */
    uint64_t tick_to;                   /* first tick without it again */
} link_fault_t;

/* The plant side's frame authentication (firmware/secoc.h): it sends the
 * frames the VCU receives and receives the ones it sends, as the nodes do:
 * its senders answer the VCU's synchronisation requests, its receivers
 * start unsynchronised and send their own request with the first tick. */
typedef struct {
    bool enabled;
    fv_file_t *store;                            /* the nodes' freshness reservation, or NULL (none kept) */
    uint32_t fv_stored;                          /* the senders' limit */
    uint8_t req_nonce[SECOC_NONCE_BYTES];        /* the plant's latest request */
    bool req_open;
    uint64_t req_tick;
    uint8_t ans_nonce[SECOC_NONCE_BYTES];        /* the VCU's latest request */
    bool ans_due;
    cmac_ctx_t send_key[CAN_MSGS_RX_COUNT];
    cmac_ctx_t recv_key[CAN_MSGS_TX_COUNT];
    secoc_tx_t send[CAN_MSGS_RX_COUNT];
    secoc_rx_t recv[CAN_MSGS_TX_COUNT];
    cmac_ctx_t wrong_key;                        /* for LINK_FAULT_FORGE_WRONGKEY */
    hal_can_frame_t recorded[CAN_MSGS_RX_COUNT]; /* genuine frames of LINK_REPLAY_TICK */
    hal_can_frame_t recorded_vcu[CAN_MSGS_TX_COUNT]; /* the VCU's genuine frames of LINK_REPLAY_TICK (the last
                                                      * before it for the low-rate VCU_CALIB_ID) */
    uint64_t forged;                             /* forged or replayed frames sent */
    uint64_t nodes_rejected;                     /* the VCU's frames the nodes dropped unauthenticated */
    uint32_t nodes_reject_ticks;                 /* ticks in a row with one; then without one */
    uint32_t nodes_quiet_ticks;
    bool nodes_auth_fault;                       /* the nodes report an attack on the VCU's frames */
    int64_t nodes_auth_first_tick;               /* the tick it was first raised, -1 never */
    uint64_t nodes_auth_ticks;                   /* ticks it was reported */
} link_auth_t;

typedef struct {
    uint8_t counter[CAN_MSGS_RX_COUNT]; /* alive counter of each frame the plant sends */
    link_fault_t fault;
    uint64_t tick;                      /* the tick of the last link_plant_pack */
    int kind;                           /* the fault active in it (LINK_FAULT_*) */
    can_msgs_e2e_counters_t ecu_counters; /* the ECU's last VCU_E2E_COUNTERS */
    link_auth_t auth;
} link_plant_t;

/* Authenticate the plant side's frames with the VCU's keys (rx_keys: the
 * messages the VCU receives, index CAN_MSGS_RX_*; tx_keys: those it sends).
 * Its senders start at fv_base; with a store (the nodes' reservation, read
 * by fv_file_open) fv_base + SECOC_FV_RESERVE_BLOCK is stored first and
 * the next block whenever it is due; without one nothing is kept across
 * runs (tests only). Returns LINK_OK or LINK_ERR_PARAM (bad keys, or the
 * store cannot be written). */
int link_plant_auth(link_plant_t *lp, const uint8_t rx_keys[CAN_MSGS_RX_COUNT][AES_KEY_BYTES],
                    const uint8_t tx_keys[CAN_MSGS_TX_COUNT][AES_KEY_BYTES], uint32_t fv_base, fv_file_t *store);

/* Take the ECU's synchronisation frames among frames (the start-up
 * request it sends before the first tick): LINK_OK, or LINK_ERR_FRAME with
 * a line in err for an answer that fails. Other frames are ignored. */
int link_plant_take_sync(link_plant_t *lp, const hal_can_frame_t *frames, size_t n, char *err, size_t err_len);

/* Whether frames hold the VCU's synchronisation request. */
bool link_frames_have_sync_request(const hal_can_frame_t *frames, size_t n);

/* n random bytes from the host (getrandom). LINK_OK or LINK_ERR_PARAM. */
int link_random(uint8_t *out, size_t n);

/* LINK_FAULT_* of a name, or -1. */
int link_fault_kind(const char *name);

/* The frames of tick's inputs into frames (counters advanced, the fault
 * applied if tick is inside it); returns how many. */
size_t link_plant_pack(link_plant_t *lp, uint64_t tick, const brake_inputs_t *in,
                       hal_can_frame_t frames[LINK_PLANT_MAX_FRAMES]);

/* brake_outputs_t from the ECU's n frames: its synchronisation frames first
 * (taken as link_plant_take_sync does), then every CAN_MSGS_TX_* message exactly
 * once, protected ones with a good CRC; keeps the ECU's error counters in lp.
 * Returns LINK_OK or LINK_ERR_FRAME with a one-line reason in err. */
int link_plant_unpack(link_plant_t *lp, const hal_can_frame_t *frames, size_t n, brake_outputs_t *out, char *err,
                      size_t err_len);

typedef struct {
    link_plant_t plant;
    ecu_t ecu;
    uint32_t tick_us;
    fv_file_t *ecu_store;   /* the VCU's freshness reservation, or NULL */
} link_inproc_t;

/* ECU application with calib in this process. Returns LINK_OK or LINK_ERR_PARAM. */
int link_inproc_init(link_inproc_t *l, const brake_calib_t *calib);

/* Both ends of the in-process link authenticate their frames with keys:
 * the ECU as app_secoc_start does (senders from ecu_fv_base, its
 * reservation kept in ecu_store), the plant as link_plant_auth (nodes_fv_base,
 * nodes_store); the ECU's start-up request goes to the plant at once.
 * Stores may be NULL (nothing kept across runs). Returns LINK_OK or LINK_ERR_PARAM. */
int link_inproc_auth(link_inproc_t *l, const uint8_t rx_keys[CAN_MSGS_RX_COUNT][AES_KEY_BYTES],
                     const uint8_t tx_keys[CAN_MSGS_TX_COUNT][AES_KEY_BYTES], uint32_t ecu_fv_base,
                     fv_file_t *ecu_store, uint32_t nodes_fv_base, fv_file_t *nodes_store);

/* One tick over in-process frames (user is a link_inproc_t). */
int link_inproc_step(void *user, uint64_t tick, const brake_inputs_t *in, brake_outputs_t *out, char *err,
                     size_t err_len);

#endif /* LINK_H */
