/* SPDX-License-Identifier: MIT */
/*
 * Private header of the Linux HAL (hal/linux/ only): the frame queues behind
 * hal_can_send/hal_can_receive (hal_linux.c) and the two transports that
 * fill and drain them for the host ECU process: LCM (hal_lcm.c), one LCM
 * message per direction and tick carrying the CAN frames of dbc/brake.dbc
 * (lcm/brake_link.lcm), or SocketCAN (hal_socketcan.c), the same frames as
 * raw CAN_RAW frames on an interface (vcan0 in the VM of tools/vcan_vm.py),
 * each tick closed by a sync frame. The wire constants are public
 * (hal/host_link.h, shared with the plant); the process's start-up
 * uses hal/hal_host.h, never this header.
 */
#ifndef HAL_LINUX_H
#define HAL_LINUX_H

#include <stdbool.h>
#include <stdint.h>

#include "hal.h"
#include "host_link.h"

/* Frames per direction between two ticks. The host is no real-time target:
 * a real-time ECU on a loaded machine (or in an emulated guest) can start a
 * period tens of milliseconds late and then finds every plant frame since;
 * 1024 frames hold over half a second of the 9 frames a plant tick sends,
 * so only a link that really loses frames raises HAL_EXEC_RX_OVERFLOW. */
#define HAL_LINUX_QUEUE_LEN 1024u
#define HAL_LINUX_END 1              /* a transport's wait/take: the plant ended the run */

/* Transport side of the queues: queue a received frame for hal_can_receive
 * (HAL_OK or HAL_ERR_BUSY when full); take a frame hal_can_send queued
 * (HAL_OK or HAL_ERR_EMPTY). */
int hal_linux_rx_push(const hal_can_frame_t *f);
int hal_linux_tx_take(hal_can_frame_t *f);

/* Open LCM at url (udpm://...?ttl=0) for run session. Returns HAL_OK or HAL_ERR_IO. */
int hal_linux_lcm_open(const char *url, int64_t session);

/* Wait up to timeout_ms for the plant's frames of the next tick; queue them
 * for hal_can_receive and set *tick. A repeat of the last tick (the plant
 * re-sent it) is answered again with the last reply and not passed on.
 * Returns HAL_OK, HAL_ERR_EMPTY (timeout), HAL_LINUX_END or HAL_ERR_IO. */
int hal_linux_lcm_wait(int timeout_ms, int64_t *tick);

/* Publish every frame hal_can_send queued as tick's reply. HAL_OK or HAL_ERR_IO. */
int hal_linux_lcm_publish(int64_t tick);

/* Real time: publish HOST_LINK_LCM_TICK_READY. HAL_OK or HAL_ERR_IO. */
int hal_linux_lcm_ready(void);

/* Publish the frames hal_can_send queued before the first tick (the
 * start-up's synchronisation request) in a READY bundle; every later READY
 * (hal_linux_lcm_ready) carries them again until the first tick. HAL_OK or
 * HAL_ERR_IO. hal_linux_lcm_has_hello: whether there are such frames. */
int hal_linux_lcm_hello(void);
bool hal_linux_lcm_has_hello(void);

/* Real time: without waiting, queue the frames of every plant bundle that
 * arrived since the last call (newer ticks only); *new_ticks gets their
 * number and *tick the newest (untouched if none). HAL_OK, HAL_LINUX_END or
 * HAL_ERR_IO. */
int hal_linux_lcm_take(int64_t *tick, uint32_t *new_ticks);

void hal_linux_lcm_close(void);

/* Close the XCP socket (hal_xcp_udp.c); harmless if none. */
void hal_linux_xcp_close(void);

/* Send the frames hal_can_send queued before the first tick, then the
 * READY sync again. HAL_OK or HAL_ERR_IO. */
int hal_linux_can_hello(void);

/* Open a CAN_RAW socket on interface ifname for run session and announce
 * HOST_LINK_CAN_TICK_READY. Returns HAL_OK or HAL_ERR_IO. */
int hal_linux_can_open(const char *ifname, uint32_t session);

/* Like hal_linux_lcm_wait: queue the frames received before the plant's sync
 * of the next tick; HAL_OK, HAL_ERR_EMPTY (timeout), HAL_LINUX_END or HAL_ERR_IO. */
int hal_linux_can_wait(int timeout_ms, int64_t *tick);

/* Send every frame hal_can_send queued, then the ECU sync of tick. HAL_OK or HAL_ERR_IO. */
int hal_linux_can_publish(int64_t tick);

/* Real time: like hal_linux_lcm_take, for every frame and plant sync the
 * socket holds now (*new_ticks: plant syncs of newer ticks). */
int hal_linux_can_take(int64_t *tick, uint32_t *new_ticks);

/* HAL_EXEC_RX_OVERFLOW, _TX_ERROR (new since the last call) and _BUS_OFF
 * (while it lasts) from the socket's counters (can_raw.h). */
uint32_t hal_linux_can_exec_faults(void);

void hal_linux_can_close(void);

#endif /* HAL_LINUX_H */
