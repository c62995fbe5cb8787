/* SPDX-License-Identifier: MIT */
/*
 * Hardware abstraction: the only boundary between the controller and a
 * target (time, CAN, analogue inputs, actuator outputs, watchdog, stop lamp).
 * One implementation is linked per binary (hal/linux/, hal/cortexm/); the
 * control algorithms never call it: the application loop reads inputs here,
 * passes them and the time to brake_ctrl_step(), and writes the outputs back.
 */
#ifndef HAL_H
#define HAL_H

#include <stdbool.h>
#include <stdint.h>

#define HAL_CAN_DLC_MAX 8u /* classic CAN payload, bytes */

/* Error codes */
#define HAL_OK 0
#define HAL_ERR_NULL (-1)
#define HAL_ERR_EMPTY (-2)   /* nothing received */
#define HAL_ERR_BUSY (-3)    /* transmit queue full */
#define HAL_ERR_IO (-4)      /* driver or bus fault */
#define HAL_ERR_CHANNEL (-5) /* unknown channel */

typedef struct {
    uint32_t id;                   /* 11-bit or 29-bit identifier */
    bool extended;                 /* 29-bit identifier */
    uint8_t dlc;                   /* payload length, 0 .. HAL_CAN_DLC_MAX */
    uint8_t data[HAL_CAN_DLC_MAX];
} hal_can_frame_t;

/* Monotonic time since start-up, us; wraps at 2^32 (about 71.6 min). */
uint32_t hal_time_now_us(void);

/* Queue one frame; returns HAL_OK, HAL_ERR_NULL, HAL_ERR_BUSY or HAL_ERR_IO. */
int hal_can_send(const hal_can_frame_t *frame);

/* Take one received frame if any; returns HAL_OK, HAL_ERR_NULL,
 * HAL_ERR_EMPTY or HAL_ERR_IO. Never blocks. */
int hal_can_receive(hal_can_frame_t *frame);

/* Voltage of analogue channel ch in mV into *out_mV; returns HAL_OK,
 * HAL_ERR_NULL or HAL_ERR_CHANNEL. */
int hal_adc_read_mV(uint8_t ch, int32_t *out_mV);

/* Stop lamp driver on or off. */
void hal_brake_lamp_set(bool on);

/* Restart the watchdog period; call once per control tick. */
void hal_watchdog_kick(void);

#endif /* HAL_H */
