/* SPDX-License-Identifier: MIT */
/*
 * Raw SocketCAN (PF_CAN, CAN_RAW) frames as hal_can_frame_t: open a socket
 * bound to one interface, send a frame, receive one with a timeout. A public
 * Linux driver (implemented in hal/linux/can_raw.c), shared by the ECU's
 * SocketCAN transport (hal/linux/hal_socketcan.c) and the plant-side gateway
 * (host_sim/vcan/link_vcan.c), once per frame.
 */
#ifndef CAN_RAW_H
#define CAN_RAW_H

#include "hal.h"

#define CAN_RAW_RCVBUF_BYTES (1 << 20)  /* room for many ticks of frames: lockstep must not drop any */

/* A CAN_RAW socket bound to ifname (own frames not looped back). Returns the
 * descriptor (>= 0) or HAL_ERR_IO (no AF_CAN, unknown interface). */
int can_raw_open(const char *ifname);

/* Send f (standard or extended ID, DLC 0..8). HAL_OK or HAL_ERR_IO. */
int can_raw_send(int fd, const hal_can_frame_t *f);

/* Wait up to timeout_ms (>= 0) for one frame into f. HAL_OK, HAL_ERR_EMPTY
 * (timeout) or HAL_ERR_IO. Error and remote frames are skipped as HAL_ERR_EMPTY. */
int can_raw_recv(int fd, int timeout_ms, hal_can_frame_t *f);

void can_raw_close(int fd);

#endif /* CAN_RAW_H */
