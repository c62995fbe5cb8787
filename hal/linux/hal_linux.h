/* SPDX-License-Identifier: MIT */
/*
 * Linux HAL extras for a host ECU process (build/host/brake_ecu): the
 * lockstep clock, the monotonic clock and absolute-time sleep of the
 * real-time loop, and the frame queues behind hal_can_send/hal_can_receive
 * (hal_linux.c), and the LCM lockstep transport that fills and drains them
 * (hal_lcm.c): one LCM message per direction and tick carrying the CAN frames
 * of dbc/brake.dbc (lcm/brake_link.lcm); or the SocketCAN lockstep transport
 * (hal_socketcan.c): the same frames as raw CAN_RAW frames on an interface
 * (vcan0 in the VM of tools/vcan_vm.py), each tick closed by a sync frame.
 */
#ifndef HAL_LINUX_H
#define HAL_LINUX_H

#include <stdbool.h>
#include <stdint.h>

#include "hal.h"

#define HAL_LINUX_QUEUE_LEN 64u      /* frames per direction between two ticks */
#define HAL_LINUX_END 1              /* hal_linux_lcm_wait: the plant ended the run */

#define HAL_LINUX_LCM_CH_PLANT "BRAKE_PLANT_TX"  /* plant -> ECU frames */
#define HAL_LINUX_LCM_CH_ECU "BRAKE_ECU_TX"      /* ECU -> plant frames */

/* Lockstep: hal_time_now_us() returns now_us from here on (instead of the
 * monotonic clock). */
void hal_linux_set_time_us(uint32_t now_us);

/* Real time (brake_ecu --timing realtime): CLOCK_MONOTONIC in ns, the clock
 * hal_time_now_us() reads when not in lockstep. */
uint64_t hal_linux_mono_ns(void);

/* Sleep until the absolute CLOCK_MONOTONIC time t_ns (clock_nanosleep,
 * TIMER_ABSTIME). HAL_OK, or HAL_ERR_BUSY when a signal woke it early. */
int hal_linux_sleep_until_ns(uint64_t t_ns);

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

/* Plant -> ECU tick -1 ends the run; ECU -> plant HAL_LINUX_LCM_TICK_READY
 * (no frames) says "subscribed, waiting for tick 0" in real time. */
#define HAL_LINUX_LCM_TICK_END (-1)
#define HAL_LINUX_LCM_TICK_READY (-2)

/* Real time: publish HAL_LINUX_LCM_TICK_READY. HAL_OK or HAL_ERR_IO. */
int hal_linux_lcm_ready(void);

/* Real time: without waiting, queue the frames of every plant bundle that
 * arrived since the last call (newer ticks only); *new_ticks gets their
 * number and *tick the newest (untouched if none). HAL_OK, HAL_LINUX_END or
 * HAL_ERR_IO. */
int hal_linux_lcm_take(int64_t *tick, uint32_t *new_ticks);

void hal_linux_lcm_close(void);

/* SocketCAN lockstep: after its frames for tick k the plant sends
 * HAL_LINUX_CAN_ID_PLANT_SYNC, the ECU answers its frames and then
 * HAL_LINUX_CAN_ID_ECU_SYNC. Both: DLC 8, bytes 0-3 tick (little endian,
 * HAL_LINUX_CAN_TICK_END ends the run, HAL_LINUX_CAN_TICK_READY is the ECU's
 * "bound" announcement), bytes 4-7 the run session. The IDs are outside
 * dbc/brake.dbc and never reach the application. One run per interface. */
#define HAL_LINUX_CAN_ID_PLANT_SYNC 0x7F0u
#define HAL_LINUX_CAN_ID_ECU_SYNC 0x7F1u
#define HAL_LINUX_CAN_TICK_END 0xFFFFFFFFu
#define HAL_LINUX_CAN_TICK_READY 0xFFFFFFFEu
#define HAL_LINUX_CAN_IFNAME_LEN 16u  /* IFNAMSIZ */

/* Open a CAN_RAW socket on interface ifname for run session and announce
 * HAL_LINUX_CAN_TICK_READY. Returns HAL_OK or HAL_ERR_IO. */
int hal_linux_can_open(const char *ifname, uint32_t session);

/* Like hal_linux_lcm_wait: queue the frames received before the plant's sync
 * of the next tick; HAL_OK, HAL_ERR_EMPTY (timeout), HAL_LINUX_END or HAL_ERR_IO. */
int hal_linux_can_wait(int timeout_ms, int64_t *tick);

/* Send every frame hal_can_send queued, then the ECU sync of tick. HAL_OK or HAL_ERR_IO. */
int hal_linux_can_publish(int64_t tick);

/* Real time: like hal_linux_lcm_take, for every frame and plant sync the
 * socket holds now (*new_ticks: plant syncs of newer ticks). */
int hal_linux_can_take(int64_t *tick, uint32_t *new_ticks);

void hal_linux_can_close(void);

#endif /* HAL_LINUX_H */
