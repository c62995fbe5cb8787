/* SPDX-License-Identifier: MIT */
/*
 * CAN identifiers of the VCU bus as the Cortex-M4 HAL names them: aliases of
 * firmware/can_msgs.h, whose identifiers tests/tools/test_can_dbc.py checks
 * against dbc/brake.dbc (the source of truth). 11-bit identifiers; lower ID
 * wins arbitration, so commands sit below status frames. The receive filters
 * accept CAN_RX_ID_LIST; the pedal unit's DRIVER_DEMAND is not in it because
 * this VCU reads pedal travel and MCP pressure on its own ADC.
 */
#ifndef CAN_IDS_H
#define CAN_IDS_H

#include <stdint.h>

#include "can_msgs.h"

/* Transmitted by the VCU */
#define CAN_ID_VCU_MOTOR_REQ CAN_MSGS_ID_VCU_MOTOR_REQ       /* front and rear motor torque requests */
#define CAN_ID_VCU_HYD_REQ CAN_MSGS_ID_VCU_HYD_REQ           /* front and rear wheel-pressure requests */
#define CAN_ID_VCU_STATUS CAN_MSGS_ID_VCU_STATUS             /* mode, diagnostic flags, z, force demand */
#define CAN_ID_VCU_BRAKE_LAMP CAN_MSGS_ID_VCU_BRAKE_LAMP     /* stop lamp request */
#define CAN_ID_VCU_ABS_REQ CAN_MSGS_ID_VCU_ABS_REQ           /* ABS slip control: wheels under control, caps */
#define CAN_ID_VCU_DIAG_FORCES CAN_MSGS_ID_VCU_DIAG_FORCES
#define CAN_ID_VCU_DIAG_SPEED CAN_MSGS_ID_VCU_DIAG_SPEED
#define CAN_ID_VCU_E2E_COUNTERS CAN_MSGS_ID_VCU_E2E_COUNTERS
#define CAN_ID_VCU_DIAG_FAULTS CAN_MSGS_ID_VCU_DIAG_FAULTS

/* Received by the VCU */
#define CAN_ID_DRIVER_DEMAND CAN_MSGS_ID_DRIVER_DEMAND       /* pedal unit (host ECU; ADC on this VCU) */
#define CAN_ID_INV_FRONT_STATUS CAN_MSGS_ID_INV_FRONT_STATUS /* motor speed, available regen torque, fault */
#define CAN_ID_INV_REAR_STATUS CAN_MSGS_ID_INV_REAR_STATUS
#define CAN_ID_BMS_LIMITS CAN_MSGS_ID_BMS_LIMITS             /* charge power and current limits */
#define CAN_ID_BMS_STATE CAN_MSGS_ID_BMS_STATE               /* pack voltage, SOC */
#define CAN_ID_WHEEL_SPEEDS_F CAN_MSGS_ID_WHEEL_SPEEDS_F     /* front wheel speeds (ABS unit) */
#define CAN_ID_WHEEL_SPEEDS_R CAN_MSGS_ID_WHEEL_SPEEDS_R     /* rear wheel speeds */
#define CAN_ID_ESC_ACCEL CAN_MSGS_ID_ESC_ACCEL               /* longitudinal accelerometer (ESC) */
#define CAN_ID_ESC_HYD_PRESSURE CAN_MSGS_ID_ESC_HYD_PRESSURE /* brake circuit pressures (ESC) */

/* XCP on CAN (hal/cortexm/xcp_can.h; dbc/brake.dbc XCP_CMD, XCP_RES):
 * classic 8-byte frames, above every control message so a calibration tool
 * never delays one, and apart from the host links' lockstep sync frames
 * 0x7F0 / 0x7F1 (hal/host_link.h). */
#define CAN_ID_XCP_CMD 0x7F2u /* tool -> VCU: commands */
#define CAN_ID_XCP_RES 0x7F3u /* VCU -> tool: responses, errors, DAQ */

#define CAN_RX_ID_COUNT 8u
/* List initialiser for a const uint32_t array of the received identifiers. */
#define CAN_RX_ID_LIST                                                                                 \
    {                                                                                                  \
        CAN_ID_INV_FRONT_STATUS, CAN_ID_INV_REAR_STATUS, CAN_ID_BMS_LIMITS, CAN_ID_BMS_STATE,          \
            CAN_ID_WHEEL_SPEEDS_F, CAN_ID_WHEEL_SPEEDS_R, CAN_ID_ESC_ACCEL, CAN_ID_ESC_HYD_PRESSURE    \
    }

#endif /* CAN_IDS_H */
