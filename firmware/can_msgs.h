/* SPDX-License-Identifier: MIT */
/*
 * Pack and unpack of every message of dbc/brake.dbc to and from the fields of
 * brake_inputs_t (frames the VCU receives) and brake_outputs_t (frames it
 * sends), including the E2E bytes (e2e.h). The DBC is the source of truth;
 * tests/tools/test_can_dbc.py checks this code against it with cantools.
 * Signal units are the firmware's integer units (scale 1; Q15 fields scale
 * 2^-15), so a value inside a signal's range round-trips exactly; values
 * outside saturate to the signal's DBC range. Called per frame by the ECU
 * application (ecu.h) and by the plant side of the SIL links.
 */
#ifndef CAN_MSGS_H
#define CAN_MSGS_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_err.h"
#include "brake_ctrl.h"
#include "diag.h"
#include "hal.h"

/* Errors are brake_err.h's. */

/* Identifiers (11-bit). Lower wins arbitration: pedal, then commands, then status. */
#define CAN_MSGS_ID_DRIVER_DEMAND 0x080u
#define CAN_MSGS_ID_VCU_MOTOR_REQ 0x100u
#define CAN_MSGS_ID_VCU_HYD_REQ 0x101u
#define CAN_MSGS_ID_VCU_ABS_REQ 0x102u
#define CAN_MSGS_ID_VCU_STATUS 0x120u
#define CAN_MSGS_ID_VCU_BRAKE_LAMP 0x122u
#define CAN_MSGS_ID_VCU_DIAG_FORCES 0x130u
#define CAN_MSGS_ID_VCU_DIAG_SPEED 0x131u
#define CAN_MSGS_ID_VCU_E2E_COUNTERS 0x132u
#define CAN_MSGS_ID_VCU_DIAG_FAULTS 0x133u
#define CAN_MSGS_ID_VCU_CALIB_ID 0x134u
#define CAN_MSGS_ID_INV_FRONT_STATUS 0x180u
#define CAN_MSGS_ID_INV_REAR_STATUS 0x181u
#define CAN_MSGS_ID_BMS_LIMITS 0x200u
#define CAN_MSGS_ID_BMS_STATE 0x201u
#define CAN_MSGS_ID_WHEEL_SPEEDS_F 0x210u
#define CAN_MSGS_ID_WHEEL_SPEEDS_R 0x211u
#define CAN_MSGS_ID_ESC_ACCEL 0x212u
#define CAN_MSGS_ID_ESC_HYD_PRESSURE 0x213u
/* Freshness synchronisation (secoc.h): the VCU's request to the nodes and
 * their answers, the nodes' request to the VCU and its answers. */
#define CAN_MSGS_ID_SECOC_SYNC_REQ_VCU 0x7E0u
#define CAN_MSGS_ID_SECOC_SYNC_RESP_NODES 0x7E1u
#define CAN_MSGS_ID_SECOC_SYNC_REQ_NODES 0x7E8u
#define CAN_MSGS_ID_SECOC_SYNC_RESP_VCU 0x7E9u

#define CAN_MSGS_DLC 8u            /* every message is 8 bytes */
#define CAN_MSGS_PERIOD_US 5000u   /* every message's cycle time (GenMsgCycleTime 5 ms) but VCU_CALIB_ID's */
/* INV_*_STATUS.motor_torque_actual_mNm counts this many mNm (DBC scale 256):
 * 11 signed bits hold +-262 Nm; packing rounds to the nearest step. */
#define CAN_MSGS_TORQUE_ACTUAL_STEP_mNm 256
#define CAN_MSGS_TORQUE_ACTUAL_BITS 11u
/* DRIVER_DEMAND's brake sensors carry BRAKE_SENSOR_INVALID as all ones of
 * their signal ("SNA" in the DBC): 65535 for the pressure, whose readings
 * therefore stop at 65534 kPa, and 2047 / 1023 for pedal A / B (readings
 * 0..1000). */
#define CAN_MSGS_MCP_MAX_kPa 65534
/* VCU_DIAG_FAULTS carries the active and the latched fault masks (bit
 * DIAG_ID_*) in this many bits each, then diag_occ_id (8 bits) and
 * diag_occ_count (16 bits): 64 bits, the whole classic frame. The table
 * must fit the frame; the in-memory masks (diag.h) are wider. */
#define CAN_MSGS_DIAG_MASK_BITS 20u
#define CAN_MSGS_DIAG_MASK_MAX 1048575 /* all CAN_MSGS_DIAG_MASK_BITS ones: the DBC range */
_Static_assert((uint32_t)CAN_MSGS_DIAG_MASK_MAX == (((uint32_t)1u << CAN_MSGS_DIAG_MASK_BITS) - 1u), "all mask bits");
_Static_assert(DIAG_ID_COUNT <= CAN_MSGS_DIAG_MASK_BITS, "VCU_DIAG_FAULTS carries every diagnostic's bit");
_Static_assert(CAN_MSGS_DIAG_MASK_BITS <= DIAG_MASK_BITS, "the frame's masks fit the firmware's");
_Static_assert(((2u * CAN_MSGS_DIAG_MASK_BITS) + 8u + 16u) <= (8u * CAN_MSGS_DLC), "VCU_DIAG_FAULTS fits its frame");

/* Messages the VCU receives, by index (also the bit of rx_timeout_mask). */
#define CAN_MSGS_RX_DRIVER_DEMAND 0u
#define CAN_MSGS_RX_INV_FRONT_STATUS 1u
#define CAN_MSGS_RX_INV_REAR_STATUS 2u
#define CAN_MSGS_RX_BMS_LIMITS 3u
#define CAN_MSGS_RX_BMS_STATE 4u
#define CAN_MSGS_RX_WHEEL_SPEEDS_F 5u
#define CAN_MSGS_RX_WHEEL_SPEEDS_R 6u
#define CAN_MSGS_RX_ESC_ACCEL 7u
#define CAN_MSGS_RX_ESC_HYD_PRESSURE 8u
#define CAN_MSGS_RX_COUNT 9u

/* Messages the VCU sends, by index. The first CAN_MSGS_TX_PROTECTED carry E2E. */
#define CAN_MSGS_TX_VCU_MOTOR_REQ 0u
#define CAN_MSGS_TX_VCU_HYD_REQ 1u
#define CAN_MSGS_TX_VCU_STATUS 2u
#define CAN_MSGS_TX_VCU_BRAKE_LAMP 3u
#define CAN_MSGS_TX_VCU_ABS_REQ 4u
#define CAN_MSGS_TX_VCU_DIAG_FORCES 5u
#define CAN_MSGS_TX_VCU_DIAG_SPEED 6u
#define CAN_MSGS_TX_VCU_E2E_COUNTERS 7u
#define CAN_MSGS_TX_VCU_DIAG_FAULTS 8u
/* The calibration's ID (source hash, layout version): low rate, once every
 * CAN_MSGS_CALIB_ID_PERIOD_US (GenMsgCycleTime 1000), the first at the first
 * tick. In the other ticks ecu_step leaves its frame with dlc 0: not sent. */
#define CAN_MSGS_TX_VCU_CALIB_ID 9u
#define CAN_MSGS_CALIB_ID_PERIOD_US 1000000u
#define CAN_MSGS_TX_COUNT 10u
#define CAN_MSGS_TX_PROTECTED 5u

/* The receive-side figures VCU_E2E_COUNTERS carries (each saturates on the
 * bus at its signal's maximum). */
typedef struct {
    uint32_t crc_errors;
    uint32_t counter_errors;      /* repeated + sequence (stale) */
    uint32_t dlc_errors;
    uint32_t timeouts;
    uint32_t unknown_ids;
    uint16_t timeout_mask;        /* bit CAN_MSGS_RX_* set: that message is timed out now */
} can_msgs_e2e_counters_t;

/* Identifier of receive / transmit message idx, or 0 for an unknown index. */
/* The delivered torque x_mNm as INV_*_STATUS carries it: rounded to the
 * nearest CAN_MSGS_TORQUE_ACTUAL_STEP_mNm (half away from zero) and clamped
 * to the signal's CAN_MSGS_TORQUE_ACTUAL_BITS signed bits, back in mNm. A
 * sensor model that reports through the same rounding gives the controller
 * the same value in-process as over a link. */
int32_t can_msgs_torque_report_mNm(int32_t x_mNm);

uint32_t can_msgs_rx_id(unsigned idx);
uint32_t can_msgs_tx_id(unsigned idx);

/* Index of a received / transmitted identifier, or BRAKE_ERR_CAN_ID. */
int can_msgs_rx_index(uint32_t id);
int can_msgs_tx_index(uint32_t id);

/* Alive counter (0..15) of a protected frame's payload. */
uint8_t can_msgs_counter(const hal_can_frame_t *f);

/* Frame of receive message idx from in's fields, with alive counter and CRC.
 * Returns BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_CAN_INDEX. */
int can_msgs_pack_rx(unsigned idx, const brake_inputs_t *in, uint8_t counter, hal_can_frame_t *f);

/* in's fields of receive message idx from frame f (other fields untouched;
 * E2E is checked by e2e_rx_check, not here). Returns BRAKE_OK or
 * BRAKE_ERR_NULL / _INDEX / _ID / _DLC (in untouched on error). */
int can_msgs_unpack_rx(unsigned idx, const hal_can_frame_t *f, brake_inputs_t *in);

/* Frame of transmit message idx from out (and cnt for VCU_E2E_COUNTERS; may
 * be NULL for the others), counter and CRC on the protected ones. Returns
 * BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_CAN_INDEX. */
int can_msgs_pack_tx(unsigned idx, const brake_outputs_t *out, const can_msgs_e2e_counters_t *cnt, uint8_t counter,
                     hal_can_frame_t *f);

/* out's (or cnt's, for VCU_E2E_COUNTERS; may be NULL for the others) fields
 * of transmit message idx from f. Returns as can_msgs_unpack_rx. */
int can_msgs_unpack_tx(unsigned idx, const hal_can_frame_t *f, brake_outputs_t *out, can_msgs_e2e_counters_t *cnt);

#endif /* CAN_MSGS_H */
