/* SPDX-License-Identifier: MIT */
/*
 * The one set of error codes of the firmware: every firmware function that
 * can fail returns BRAKE_OK (0) or one of these negative codes (as int, so a
 * caller may compare with the names). The HAL keeps its own HAL_* codes
 * (hal/hal.h): it is another layer. Types only.
 */
#ifndef BRAKE_ERR_H
#define BRAKE_ERR_H

typedef enum {
    BRAKE_OK = 0,
    BRAKE_ERR_NULL = -1,            /* a required pointer argument is NULL */
    BRAKE_ERR_CALIB = -2,           /* calibration invalid, or the state not initialised with one */
    BRAKE_ERR_DEMAND_SOURCE = -3,   /* calib->demand_source is not a CALIB_DEMAND_SRC_* */
    BRAKE_ERR_STRATEGY = -4,        /* calib->strategy is not a CALIB_STRATEGY_* */
    BRAKE_ERR_CAN_INDEX = -5,       /* no such CAN message index */
    BRAKE_ERR_CAN_ID = -6,          /* frame identifier is not the message's */
    BRAKE_ERR_CAN_DLC = -7,         /* frame or payload length is not the message's, or an extended frame */
    BRAKE_ERR_E2E_CRC = -8,         /* end-to-end CRC does not match */
    BRAKE_ERR_E2E_REPEATED = -9,    /* same counter as the last accepted frame */
    BRAKE_ERR_E2E_SEQUENCE = -10,   /* counter jumped by more than E2E_MAX_DELTA (stale or out of order) */
    BRAKE_ERR_UNKNOWN_ID = -11,     /* not a received message of the DBC */
    BRAKE_ERR_TICK = -12,           /* the board refused the calibration's tick period */
    BRAKE_ERR_IO = -13,             /* the board could not finish the tick (its frames did not go out) */
    BRAKE_ERR_CRYPTO_KEY = -14,     /* an AES or CMAC context used before its key was set, after its wipe, or corrupted */
    BRAKE_ERR_CRYPTO_LENGTH = -15,  /* a MAC truncation length outside CMAC_TAG_MIN_bits..CMAC_TAG_MAX_bits */
    BRAKE_ERR_CRYPTO_MAC = -16,     /* a received MAC does not match the one computed */
    BRAKE_ERR_CRYPTO_FRESHNESS = -17, /* freshness not synchronised, or its counter would wrap */
    BRAKE_ERR_ACCESS = -18          /* memory a calibration tool may not reach, or a read-only page */
} brake_err_t;

#endif /* BRAKE_ERR_H */
