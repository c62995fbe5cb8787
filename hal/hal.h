/* SPDX-License-Identifier: MIT */
/*
 * Hardware abstraction: the only boundary between the controller and a
 * target (time, CAN, analogue inputs, actuator outputs, watchdog, stop lamp).
 * One implementation is linked per binary (hal/linux/, hal/cortexm/); the
 * control algorithms never call it: the one application loop
 * (firmware/app/app.h) waits here for each control tick, reads the inputs,
 * passes them and the time to ecu_step(), and writes the outputs back. What a
 * tick is belongs to the board: the VCU's SysTick, or in the host ECU process
 * one plant message (lockstep) or its own monotonic period (real time).
 */
#ifndef HAL_H
#define HAL_H

#include <stdbool.h>
#include <stdint.h>

#define HAL_CAN_DLC_MAX 8u     /* classic CAN payload, bytes */
#define HAL_CAN_FD_LEN_MAX 16u /* the longest CAN FD frame the bus uses (an authenticated frame), bytes */

/* Error codes */
#define HAL_OK 0
#define HAL_ERR_NULL (-1)
#define HAL_ERR_EMPTY (-2)   /* nothing received */
#define HAL_ERR_BUSY (-3)    /* transmit queue full */
#define HAL_ERR_IO (-4)      /* driver or bus fault */
#define HAL_ERR_CHANNEL (-5) /* unknown channel */
#define HAL_ERR_RANGE (-6)   /* argument outside what the board supports */
#define HAL_ERR_STOPPED (-7) /* the board ended the control loop (a host process's run is over) */

typedef struct {
    uint32_t id;                   /* 11-bit or 29-bit identifier */
    bool extended;                 /* 29-bit identifier */
    uint8_t dlc;                   /* payload length in bytes: 0 .. HAL_CAN_DLC_MAX, or HAL_CAN_FD_LEN_MAX (CAN FD) */
    uint8_t data[HAL_CAN_FD_LEN_MAX];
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

/* Restart the watchdog period; called once per control tick that finished
 * in time with its self-checks passed (app.h), never otherwise. */
void hal_watchdog_kick(void);

/* Start the board and its periodic control tick of tick_us (the
 * calibration's period, us); call once before hal_tick_wait. Returns HAL_OK
 * or HAL_ERR_RANGE (period not supported; nothing started, no watchdog). */
int hal_tick_start(uint32_t tick_us);

/* Block until the next control tick begins; hal_time_now_us() is then that
 * tick's time. Returns HAL_OK, or HAL_ERR_STOPPED when the board ends the
 * loop (never on the VCU). */
int hal_tick_wait(void);

/* This tick's frames are all queued with hal_can_send: a transport that
 * answers per tick sends its reply now. HAL_OK or HAL_ERR_IO (the loop ends). */
int hal_tick_done(void);

/* A demand sensor's value when its voltage is outside its range and margin
 * (broken wire or supply): it gives no reading. */
#define HAL_SENSOR_INVALID (-1)

/* Driver demand from sensors wired to this board: the two independent brake
 * pedal travel sensors A and B (0..1000 permille each) and master-cylinder
 * pressure (kPa), scaled by the board, each HAL_SENSOR_INVALID when that
 * sensor is out of range (HAL_EXEC_SENSOR_RANGE is then raised too).
 * HAL_OK, HAL_ERR_NULL, HAL_ERR_CHANNEL (the board has no such sensors; the
 * demand then comes over CAN only) or HAL_ERR_IO (a conversion failed). */
int hal_demand_read(int32_t *pedal_permille, int32_t *pedal_b_permille, int32_t *master_cyl_pressure_kPa);

/* Execution faults (bits of hal_exec_faults). */
#define HAL_EXEC_TICK_OVERRUN (1u << 0) /* a control tick began before the last one finished, or was missed */
#define HAL_EXEC_RX_OVERFLOW (1u << 1)  /* received frames were lost (receive queue or controller FIFO full) */
#define HAL_EXEC_BUS_OFF (1u << 2)      /* the CAN controller is bus-off (reported while it lasts) */
#define HAL_EXEC_TX_ERROR (1u << 3)     /* a frame could not be sent, or the controller reports transmit errors */
#define HAL_EXEC_SENSOR_RANGE (1u << 4) /* a demand sensor read outside its range widened by the board's margin */

/* The execution faults (HAL_EXEC_* bits) seen since the last call; events
 * are cleared by the call, states (bus-off, a sensor out of range) are
 * reported again while they last. Never blocks. */
uint32_t hal_exec_faults(void);

/* Frame authentication's board services (firmware/secoc.h, app.h). */

/* n bytes from the board's random source into out (a synchronisation
 * request's nonce). HAL_OK, HAL_ERR_NULL, HAL_ERR_IO (no entropy: no
 * request goes out this tick) or HAL_ERR_CHANNEL (the board has none). */
int hal_random_fill(uint8_t *out, uint32_t n);

/* The node's stored freshness reservation (secoc.h) into *fv, 0 when none
 * was ever stored. HAL_OK, HAL_ERR_NULL, HAL_ERR_IO (the store cannot be
 * read: authentication must not start) or HAL_ERR_CHANNEL (no store). */
int hal_fv_load(uint32_t *fv);

/* Store fv as the reservation; HAL_OK only once it would survive a reset.
 * HAL_ERR_IO or HAL_ERR_CHANNEL otherwise (the senders then stop at the
 * old one). */
int hal_fv_store(uint32_t fv);

/* Send the frames queued with hal_can_send now, outside a tick (the
 * start-up's synchronisation request). HAL_OK or HAL_ERR_IO. */
int hal_can_flush(void);

/* XCP transport (firmware/xcp.h, app.h): XCP packets without the
 * transport's own header (XCP on UDP on the host ECU, XCP on CAN on the VCU). */

/* The largest packet the transport carries, bytes; 0 when the board runs
 * without one (no calibration tool can connect: app.h then leaves the
 * controller on the linked calibration). */
uint32_t hal_xcp_packet_max(void);

/* Take one received command packet (at most cap bytes) into pkt, its length
 * into *len. HAL_OK, HAL_ERR_NULL, HAL_ERR_EMPTY or HAL_ERR_CHANNEL (no
 * transport). Never blocks. */
int hal_xcp_receive(uint8_t *pkt, uint32_t cap, uint32_t *len);

/* Send one response or DTO packet of len bytes to the tool. HAL_OK,
 * HAL_ERR_NULL, HAL_ERR_BUSY (transmit queue full: a DAQ sample is cut),
 * HAL_ERR_RANGE (longer than hal_xcp_packet_max), HAL_ERR_IO or
 * HAL_ERR_CHANNEL. Never blocks. */
int hal_xcp_send(const uint8_t *pkt, uint32_t len);

/* The address of object p as the linked ELF (and so the A2L) has it, into
 * *addr: p itself on the VCU, p less the load offset of a position-
 * independent host executable. HAL_OK, HAL_ERR_NULL or HAL_ERR_RANGE (not
 * representable in 32 bits). */
int hal_xcp_address(const void *p, uint32_t *addr);

#endif /* HAL_H */
