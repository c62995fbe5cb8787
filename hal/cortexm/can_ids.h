/* SPDX-License-Identifier: MIT */
/*
 * CAN identifiers of the VCU bus, the single list the receive filters and
 * the application use until issue 4 defines the DBC (its signal layout is
 * not decided here: only the IDs and their direction). 11-bit identifiers;
 * lower ID wins arbitration, so commands sit below status frames.
 */
#ifndef CAN_IDS_H
#define CAN_IDS_H

#include <stdint.h>

/* Transmitted by the VCU */
#define CAN_ID_VCU_MOTOR_REQ 0x100u   /* front and rear motor torque requests */
#define CAN_ID_VCU_HYD_REQ 0x101u     /* front and rear wheel-pressure requests */
#define CAN_ID_VCU_STATUS 0x120u      /* mode, stop lamp, diagnostic flags */

/* Received by the VCU (the receive filters accept exactly these) */
#define CAN_ID_INV_FRONT_STATUS 0x180u /* motor speed, available regen torque, fault */
#define CAN_ID_INV_REAR_STATUS 0x181u
#define CAN_ID_BMS_LIMITS 0x200u       /* charge power and current limits */
#define CAN_ID_BMS_STATE 0x201u        /* pack voltage, SOC */
#define CAN_ID_WHEEL_SPEEDS_F 0x210u   /* front wheel speeds (ABS unit) */
#define CAN_ID_WHEEL_SPEEDS_R 0x211u   /* rear wheel speeds */

#define CAN_RX_ID_COUNT 6u
/* List initialiser for a const uint32_t array of the received identifiers. */
#define CAN_RX_ID_LIST                                                                                 \
    {                                                                                                  \
        CAN_ID_INV_FRONT_STATUS, CAN_ID_INV_REAR_STATUS, CAN_ID_BMS_LIMITS, CAN_ID_BMS_STATE,          \
            CAN_ID_WHEEL_SPEEDS_F, CAN_ID_WHEEL_SPEEDS_R                                               \
    }

#endif /* CAN_IDS_H */
