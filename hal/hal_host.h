/* SPDX-License-Identifier: MIT */
/*
 * Board set-up of the host ECU process (build/host/brake_ecu), the Linux
 * counterpart of the VCU's board.h: its start-up (host_sim/ecu/
 * brake_ecu_main.c) opens one transport to the plant, chooses the timing and
 * installs a per-tick hook, then runs the application loop
 * (firmware/app/app.h), whose hal_tick_wait()/hal_tick_done() the Linux HAL
 * (hal/linux/hal_linux.c) implements on them:
 * - lockstep: each tick is one plant message for tick k, at time k x tick_us,
 *   answered by one reply;
 * - real time: a period of tick_us on CLOCK_MONOTONIC, the first half a
 *   period after the first plant frames; each takes whatever frames arrived
 *   and tags its reply with the newest plant tick taken.
 * The loop ends (HAL_ERR_STOPPED) at the plant's end of run, when the stop
 * query says so (a signal), after idle_s without plant frames, or on a transport
 * error; hal_host_stop_reason() says which.
 */
#ifndef HAL_HOST_H
#define HAL_HOST_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal.h"

/* Why the loop ended (hal_host_stop_reason). */
#define HAL_HOST_RUNNING 0
#define HAL_HOST_STOP_END 1      /* end of run from the plant, or the stop query said so */
#define HAL_HOST_STOP_IDLE 2     /* no plant frames for idle_s */
#define HAL_HOST_STOP_RX 3       /* receive failed */
#define HAL_HOST_STOP_TX 4       /* publishing a reply (or READY) failed */

#define HAL_HOST_IDLE_S_MAX 3600u

/* Called by hal_tick_done() before the reply goes out, with the plant tick
 * the reply is tagged with and the plant ticks taken since the last tick
 * (1 in lockstep; 0 or more in real time). */
typedef void (*hal_host_tick_hook_t)(void *user, int64_t plant_tick, uint32_t new_ticks);

/* Open LCM at url (udpm://...?ttl=0) for run session as the transport.
 * HAL_OK, HAL_ERR_NULL or HAL_ERR_IO. */
int hal_host_open_lcm(const char *url, int64_t session);

/* Open a CAN_RAW socket on ifname for run session as the transport and
 * announce the ECU (HOST_LINK_CAN_TICK_READY, host_link.h). HAL_OK, HAL_ERR_NULL or HAL_ERR_IO. */
int hal_host_open_can(const char *ifname, uint32_t session);

/* The node's freshness reservation (hal_fv_load / hal_fv_store) lives in
 * the file path (hal/linux/fv_file.h), locked for this run. HAL_OK, or
 * HAL_ERR_IO with one line naming the file in err. Without it the ECU has
 * no store (HAL_ERR_CHANNEL) and cannot authenticate. */
int hal_host_fv_file_open(const char *path, char *err, size_t err_len);

/* Serve XCP on UDP at host:port (an IPv4 address, 127.0.0.1 in tests): the
 * socket is bound now, and each datagram from the tool (XCP on Ethernet:
 * 2-byte length, 2-byte counter, packet) reaches hal_xcp_receive; replies go
 * to the latest sender. HAL_OK or HAL_ERR_IO (with a reason in err). */
int hal_host_open_xcp_udp(const char *host, uint16_t port, char *err, size_t err_len);

/* Close the transport opened by hal_host_open_* (and the freshness file);
 * harmless if none. */
void hal_host_close(void);

/* Timing of the ticks: real time or lockstep (the default), and the idle
 * limit idle_s (1..HAL_HOST_IDLE_S_MAX s). HAL_OK or HAL_ERR_RANGE. */
int hal_host_timing_set(bool realtime, uint32_t idle_s);

/* Per-tick hook (may be NULL: none) and its user pointer. */
void hal_host_tick_hook_set(hal_host_tick_hook_t hook, void *user);

/* Asked during each wait whether to end the loop (true: end it), e.g. "a
 * SIGTERM came": the start-up keeps the signal flag, the HAL only reads it.
 * NULL: never. */
typedef bool (*hal_host_stop_query_t)(void);
void hal_host_stop_query_set(hal_host_stop_query_t query);

/* HAL_HOST_RUNNING or the HAL_HOST_STOP_* that ended the loop. */
int hal_host_stop_reason(void);

/* Real time: periods that began a period or more late (the schedule skipped ahead). */
uint64_t hal_host_overruns(void);

/* Real time: the start-up tells whether the process got SCHED_FIFO
 * (hal/rt_sched.h). Only then is the host a real-time target: a period
 * that ends after its deadline is then an execution fault
 * (HAL_EXEC_TICK_OVERRUN, the same diagnostic as the VCU's); without it a
 * loaded machine's late periods are counted, not acted on. */
void hal_host_rt_granted(bool fifo);

/* Real time, checked in every period: periods whose step and reply ended
 * after the period's end (its deadline), periods that began a period or
 * more late, and the latest end seen, from the start of its period. */
typedef struct {
    bool fifo;
    uint64_t deadline_misses;
    uint64_t overruns;
    uint64_t worst_end_us;
} hal_host_rt_stats_t;
void hal_host_rt_stats(hal_host_rt_stats_t *out);

#endif /* HAL_HOST_H */
