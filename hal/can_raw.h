/* SPDX-License-Identifier: MIT */
/*
 * Raw SocketCAN (PF_CAN, CAN_RAW) frames as hal_can_frame_t: open a socket
 * bound to one interface, send a frame (bounded, never blocking for long),
 * receive one with a timeout, and count what the bus reports (error frames,
 * bus-off, receive-queue drops, dropped sends). A public
 * Linux driver (implemented in hal/linux/can_raw.c), shared by the ECU's
 * SocketCAN transport (hal/linux/hal_socketcan.c) and the plant-side gateway
 * (host_sim/vcan/link_vcan.c), once per frame.
 */
#ifndef CAN_RAW_H
#define CAN_RAW_H

#include <stdbool.h>
#include <stdint.h>

#include "hal.h"

#define CAN_RAW_RCVBUF_BYTES (1 << 20)  /* room for many ticks of frames: lockstep must not drop any */

/* A CAN_RAW socket bound to ifname (own frames not looped back). Returns the
 * descriptor (>= 0) or HAL_ERR_IO (no AF_CAN, unknown interface). */
int can_raw_open(const char *ifname);

/* How long a send waits for room in a full transmit queue (ENOBUFS) before
 * the frame is dropped: two ticks of the 5 ms calibrations, so a queue that
 * drains at all never loses a lockstep frame, and a dead bus costs at most
 * this per frame. */
#define CAN_RAW_SEND_WAIT_MS 10

/* What the sockets of this process met (each process opens one socket; the
 * counters only go up). Read with can_raw_counters. */
typedef struct {
    uint32_t tx_dropped;   /* frames dropped: the queue stayed full CAN_RAW_SEND_WAIT_MS, or a signal came */
    uint32_t rx_dropped;   /* frames the kernel dropped because the receive queue was full (SO_RXQ_OVFL) */
    uint32_t error_frames; /* error frames received (CAN_RAW_ERR_FILTER) */
    uint32_t tx_errors;    /* error frames reporting transmit trouble (timeout, error passive/warning, tx overflow) */
    uint32_t rx_errors;    /* error frames reporting a controller receive overflow */
    bool bus_off;          /* the last bus state reported: bus-off until a restart frame */
} can_raw_counters_t;

/* Send f (standard or extended ID, DLC 0..8) without blocking: on a full
 * queue wait for room at most CAN_RAW_SEND_WAIT_MS (a signal ends the wait
 * at once, so a stop request is never held up). HAL_OK, HAL_ERR_BUSY (the
 * frame was dropped and counted in tx_dropped) or HAL_ERR_IO. */
int can_raw_send(int fd, const hal_can_frame_t *f);

/* Wait up to timeout_ms (>= 0) for one frame into f. HAL_OK, HAL_ERR_EMPTY
 * (timeout) or HAL_ERR_IO. Error frames are counted (can_raw_counters) and,
 * like remote frames, skipped as HAL_ERR_EMPTY; the kernel's receive-queue
 * drops are counted on every read. */
int can_raw_recv(int fd, int timeout_ms, hal_can_frame_t *f);

/* The counters of this process's sockets into *out (NULL: nothing). */
void can_raw_counters(can_raw_counters_t *out);

void can_raw_close(int fd);

#endif /* CAN_RAW_H */
