/* SPDX-License-Identifier: MIT */
/*
 * Linux HAL of the host ECU process: the control tick (hal_tick_* over the
 * transport, timing and hook set through hal/hal_host.h: lockstep per plant
 * message, or real time on CLOCK_MONOTONIC with an absolute-time sleep), the
 * lockstep or monotonic clock, CAN frame queues, stop-lamp and watchdog state. The transports
 * (hal_lcm.c and hal_socketcan.c) fill the receive queue and drain the
 * transmit queue; the SIL's in-process runner does not link this file.
 */
#define _POSIX_C_SOURCE 200809L

#include <stddef.h>
#include <time.h>

#include "fv_file.h"
#include "host_random.h"

#include "hal.h"
#include "hal_host.h"
#include "hal_linux.h"

#define WAIT_MS 1000           /* lockstep: one wait for plant frames, counted towards idle_s */
#define READY_REPEAT_MS 20     /* real time over LCM: READY again until the first plant frames */
#define NS_PER_US 1000u
#define NS_PER_S 1000000000u
#define MS_PER_S 1000u

#define LINK_NONE 0
#define LINK_LCM 1
#define LINK_CAN 2

typedef struct {
    hal_can_frame_t f[HAL_LINUX_QUEUE_LEN];
    unsigned head;
    unsigned count;
} queue_t;

static bool lamp_on;
static uint32_t watchdog_kicks;
static bool lockstep;
static uint32_t lockstep_us;
static queue_t rxq;
static queue_t txq;

static int transport = LINK_NONE;
static bool timing_realtime;
static uint32_t idle_limit_s = 10u;
static uint32_t tick_period_us;
static hal_host_stop_query_t stop_query;
static int stop_reason = HAL_HOST_RUNNING;
static hal_host_tick_hook_t tick_hook;
static void *tick_hook_user;
static int64_t plant_tick = -1;   /* the plant tick this tick's reply is tagged with */
static uint32_t new_ticks;        /* plant ticks taken since the last tick */
static bool rt_started;           /* real time: the first plant frames came */
static uint64_t tick_ns;
static uint64_t next_ns;          /* real time: start of the next period */
static uint64_t last_plant_ns;    /* real time: when plant ticks last came */
static uint64_t overruns;
static uint64_t deadline_misses;  /* real time: periods that ended after their deadline */
static uint64_t worst_end_ns;     /* real time: latest end of a period's work, from its start */
static bool rt_fifo;              /* real time with SCHED_FIFO: a deadline miss is an execution fault */
static bool tick_late;            /* a deadline miss not yet reported by hal_exec_faults */
static bool rx_lost;              /* a received frame found the receive queue full */
static bool tx_lost;              /* a frame to send found the transmit queue full */

static int push(queue_t *q, const hal_can_frame_t *f)
{
    if (q->count >= HAL_LINUX_QUEUE_LEN) {
        return HAL_ERR_BUSY;
    }
    q->f[(q->head + q->count) % HAL_LINUX_QUEUE_LEN] = *f;
    q->count++;
    return HAL_OK;
}

static int pop(queue_t *q, hal_can_frame_t *f)
{
    if (q->count == 0u) {
        return HAL_ERR_EMPTY;
    }
    *f = q->f[q->head];
    q->head = (q->head + 1u) % HAL_LINUX_QUEUE_LEN;
    q->count--;
    return HAL_OK;
}

static void set_time_us(uint32_t now_us)
{
    lockstep = true;
    lockstep_us = now_us;
}

static uint64_t mono_ns(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0) {
        return 0u;
    }
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

/* Sleep until the absolute CLOCK_MONOTONIC time t_ns; HAL_OK, or
 * HAL_ERR_BUSY when a signal woke it early. */
static int sleep_until_ns(uint64_t t_ns)
{
    const struct timespec ts = {.tv_sec = (time_t)(t_ns / 1000000000u), .tv_nsec = (long)(t_ns % 1000000000u)};
    return clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == 0 ? HAL_OK : HAL_ERR_BUSY;
}

uint32_t hal_time_now_us(void)
{
    if (lockstep) {
        return lockstep_us;
    }
    /* Wraps at 2^32 us as the HAL contract says; unsigned arithmetic. */
    return (uint32_t)(mono_ns() / NS_PER_US);
}

int hal_can_send(const hal_can_frame_t *frame)
{
    if (frame == NULL) {
        return HAL_ERR_NULL;
    }
    if (frame->dlc > HAL_CAN_DLC_MAX && frame->dlc != HAL_CAN_FD_LEN_MAX) {
        return HAL_ERR_IO;
    }
    const int rc = push(&txq, frame);
    if (rc != HAL_OK) {
        tx_lost = true;
    }
    return rc;
}

int hal_can_receive(hal_can_frame_t *frame)
{
    return (frame == NULL) ? HAL_ERR_NULL : pop(&rxq, frame);
}

int hal_linux_rx_push(const hal_can_frame_t *f)
{
    if (f == NULL) {
        return HAL_ERR_NULL;
    }
    const int rc = push(&rxq, f);
    if (rc != HAL_OK) {
        rx_lost = true;
    }
    return rc;
}

/* The queues' losses, the SocketCAN counters and, with SCHED_FIFO, a
 * period that ended after its deadline. Without SCHED_FIFO the host is no
 * real-time target: its late periods are counted (hal_host_rt_stats) but
 * are no execution fault, or a loaded build machine would put every
 * real-time run into the safe state. */
uint32_t hal_exec_faults(void)
{
    uint32_t f = 0u;
    if (tick_late) {
        f |= HAL_EXEC_TICK_OVERRUN;
        tick_late = false;
    }
    if (rx_lost) {
        f |= HAL_EXEC_RX_OVERFLOW;
    }
    if (tx_lost) {
        f |= HAL_EXEC_TX_ERROR;
    }
    rx_lost = false;
    tx_lost = false;
    if (transport == LINK_CAN) {
        f |= hal_linux_can_exec_faults();
    }
    return f;
}

int hal_linux_tx_take(hal_can_frame_t *f)
{
    return f == NULL ? HAL_ERR_NULL : pop(&txq, f);
}

int hal_adc_read_mV(uint8_t ch, int32_t *out_mV)
{
    (void)ch;
    return (out_mV == NULL) ? HAL_ERR_NULL : HAL_ERR_CHANNEL;
}

/* The host process has no local sensors: the demand comes over the link. */
int hal_demand_read(int32_t *pedal_permille, int32_t *pedal_b_permille, int32_t *master_cyl_pressure_kPa)
{
    return (pedal_permille == NULL || pedal_b_permille == NULL || master_cyl_pressure_kPa == NULL) ? HAL_ERR_NULL
                                                                                                 : HAL_ERR_CHANNEL;
}

void hal_brake_lamp_set(bool on)
{
    lamp_on = on;
}

void hal_watchdog_kick(void)
{
    watchdog_kicks++;
}

/* Frame authentication's services: the freshness file (hal_host.h) and the
 * kernel's random source. */
static fv_file_t fv_store = {.lock_fd = -1};
static uint32_t fv_loaded;

int hal_host_fv_file_open(const char *path, char *err, size_t err_len)
{
    return fv_file_open(&fv_store, path, &fv_loaded, err, err_len) == FV_FILE_OK ? HAL_OK : HAL_ERR_IO;
}

int hal_fv_load(uint32_t *fv)
{
    if (fv == NULL) {
        return HAL_ERR_NULL;
    }
    if (fv_store.lock_fd < 0) {
        return HAL_ERR_CHANNEL;
    }
    *fv = fv_loaded;
    return HAL_OK;
}

int hal_fv_store(uint32_t fv)
{
    if (fv_store.lock_fd < 0) {
        return HAL_ERR_CHANNEL;
    }
    if (fv_file_store(&fv_store, fv, NULL, 0u) != FV_FILE_OK) {
        return HAL_ERR_IO;
    }
    fv_loaded = fv;
    return HAL_OK;
}

int hal_random_fill(uint8_t *out, uint32_t n)
{
    if (out == NULL) {
        return HAL_ERR_NULL;
    }
    return host_random_fill(out, n) == HOST_RANDOM_OK ? HAL_OK : HAL_ERR_IO;
}

int hal_can_flush(void)
{
    if (transport == LINK_CAN) {
        return hal_linux_can_hello();
    }
    return transport == LINK_LCM ? hal_linux_lcm_hello() : HAL_ERR_IO;
}

int hal_host_open_lcm(const char *url, int64_t session)
{
    if (url == NULL) {
        return HAL_ERR_NULL;
    }
    if (hal_linux_lcm_open(url, session) != HAL_OK) {
        return HAL_ERR_IO;
    }
    transport = LINK_LCM;
    return HAL_OK;
}

int hal_host_open_can(const char *ifname, uint32_t session)
{
    if (ifname == NULL) {
        return HAL_ERR_NULL;
    }
    if (hal_linux_can_open(ifname, session) != HAL_OK) {
        return HAL_ERR_IO;
    }
    transport = LINK_CAN;
    return HAL_OK;
}

void hal_host_close(void)
{
    if (transport == LINK_CAN) {
        hal_linux_can_close();
    } else if (transport == LINK_LCM) {
        hal_linux_lcm_close();
    } else {
        /* nothing open */
    }
    transport = LINK_NONE;
    hal_linux_xcp_close();
    fv_file_close(&fv_store);
}

int hal_host_timing_set(bool realtime, uint32_t idle_s)
{
    if (idle_s < 1u || idle_s > HAL_HOST_IDLE_S_MAX) {
        return HAL_ERR_RANGE;
    }
    timing_realtime = realtime;
    idle_limit_s = idle_s;
    return HAL_OK;
}

void hal_host_tick_hook_set(hal_host_tick_hook_t hook, void *user)
{
    tick_hook = hook;
    tick_hook_user = user;
}

void hal_host_stop_query_set(hal_host_stop_query_t query)
{
    stop_query = query;
}

static bool stop_asked(void)
{
    return stop_query != NULL && stop_query();
}

int hal_host_stop_reason(void)
{
    return stop_reason;
}

uint64_t hal_host_overruns(void)
{
    return overruns;
}

void hal_host_rt_granted(bool fifo)
{
    rt_fifo = fifo;
}

void hal_host_rt_stats(hal_host_rt_stats_t *out)
{
    if (out != NULL) {
        *out = (hal_host_rt_stats_t){.fifo = rt_fifo,
                                     .deadline_misses = deadline_misses,
                                     .overruns = overruns,
                                     .worst_end_us = worst_end_ns / NS_PER_US};
    }
}

/* The opened transport, as one set of calls. */
static int link_wait(int timeout_ms, int64_t *tick)
{
    if (transport == LINK_CAN) {
        return hal_linux_can_wait(timeout_ms, tick);
    }
    return transport == LINK_LCM ? hal_linux_lcm_wait(timeout_ms, tick) : HAL_ERR_IO;
}

static int link_take(int64_t *tick, uint32_t *n)
{
    if (transport == LINK_CAN) {
        return hal_linux_can_take(tick, n);
    }
    return transport == LINK_LCM ? hal_linux_lcm_take(tick, n) : HAL_ERR_IO;
}

static int link_publish(int64_t tick)
{
    if (transport == LINK_CAN) {
        return hal_linux_can_publish(tick);
    }
    return transport == LINK_LCM ? hal_linux_lcm_publish(tick) : HAL_ERR_IO;
}

static int stop(int reason)
{
    stop_reason = reason;
    return HAL_ERR_STOPPED;
}

int hal_tick_start(uint32_t tick_us)
{
    if (tick_us == 0u) {
        return HAL_ERR_RANGE;
    }
    tick_period_us = tick_us;
    tick_ns = (uint64_t)tick_us * NS_PER_US;
    return HAL_OK;
}

/* Lockstep: the next plant message for tick k, at time k x tick_us. */
static int wait_lockstep(void)
{
    uint64_t idle_ms = 0u;
    for (;;) {
        int64_t tick = 0;
        const int rc = link_wait(WAIT_MS, &tick);
        if (stop_asked() || rc == HAL_LINUX_END) {
            return stop(HAL_HOST_STOP_END);
        }
        if (rc == HAL_ERR_EMPTY) {
            /* Before the first tick the start-up frames go out again, in case the plant missed them. */
            if (plant_tick < 0 && transport == LINK_LCM && hal_linux_lcm_has_hello()) {
                (void)hal_linux_lcm_ready();
            }
            idle_ms += (uint64_t)WAIT_MS;
            if (idle_ms >= (uint64_t)idle_limit_s * MS_PER_S) {
                return stop(HAL_HOST_STOP_IDLE);
            }
            continue;
        }
        if (rc != HAL_OK) {
            return stop(HAL_HOST_STOP_RX);
        }
        plant_tick = tick;
        new_ticks = 1u;
        set_time_us((uint32_t)((uint64_t)tick * tick_period_us));
        return HAL_OK;
    }
}

/* Real time, before the first tick: wait for the first plant frames (over
 * LCM announcing READY meanwhile); the first period starts half a period
 * after them. */
static int wait_first_frames(void)
{
    const uint64_t idle_ns = (uint64_t)idle_limit_s * NS_PER_S;
    const uint64_t wait_from = mono_ns();
    for (;;) {
        if (transport == LINK_LCM && hal_linux_lcm_ready() != HAL_OK) {
            return stop(HAL_HOST_STOP_TX);
        }
        const int rc = link_wait(READY_REPEAT_MS, &plant_tick);
        if (stop_asked() || rc == HAL_LINUX_END) {
            return stop(HAL_HOST_STOP_END);
        }
        if (rc == HAL_OK) {
            break;
        }
        if (rc != HAL_ERR_EMPTY) {
            return stop(HAL_HOST_STOP_RX);
        }
        if (mono_ns() - wait_from >= idle_ns) {
            return stop(HAL_HOST_STOP_IDLE);
        }
    }
    new_ticks = 1u; /* the first bundle is queued */
    last_plant_ns = mono_ns();
    next_ns = last_plant_ns + tick_ns / 2u;
    rt_started = true;
    return HAL_OK;
}

/* Real time: sleep to the next period, then take whatever arrived. */
static int wait_realtime(void)
{
    if (!rt_started) {
        const int rc = wait_first_frames();
        if (rc != HAL_OK) {
            return rc;
        }
    }
    while (sleep_until_ns(next_ns) != HAL_OK && !stop_asked()) {
    }
    if (stop_asked()) {
        return stop(HAL_HOST_STOP_END);
    }
    uint32_t n = 0u;
    const int rc = link_take(&plant_tick, &n);
    if (rc == HAL_LINUX_END) {
        return stop(HAL_HOST_STOP_END);
    }
    if (rc != HAL_OK) {
        return stop(HAL_HOST_STOP_RX);
    }
    new_ticks += n;
    const uint64_t now_ns = mono_ns();
    if (new_ticks > 0u) {
        last_plant_ns = now_ns;
    } else if (now_ns - last_plant_ns >= (uint64_t)idle_limit_s * NS_PER_S) {
        return stop(HAL_HOST_STOP_IDLE);
    } else {
        /* no plant frames this period, still within idle_s: step on the ECU's own clock */
    }
    return HAL_OK;
}

int hal_tick_wait(void)
{
    if (stop_reason != HAL_HOST_RUNNING) {
        return HAL_ERR_STOPPED;
    }
    return timing_realtime ? wait_realtime() : wait_lockstep();
}

int hal_tick_done(void)
{
    if (tick_hook != NULL) {
        tick_hook(tick_hook_user, plant_tick, new_ticks);
    }
    if (link_publish(plant_tick) != HAL_OK) {
        (void)stop(HAL_HOST_STOP_TX);
        return HAL_ERR_IO;
    }
    if (timing_realtime) {
        new_ticks = 0u;
        const uint64_t after_ns = mono_ns();
        /* This period's work, from its start: past the period's end is a missed deadline. */
        const uint64_t end_ns = after_ns > next_ns ? after_ns - next_ns : 0u;
        worst_end_ns = end_ns > worst_end_ns ? end_ns : worst_end_ns;
        next_ns += tick_ns;
        if (after_ns > next_ns) {
            deadline_misses++;
            tick_late = tick_late || rt_fifo;
        }
        if (after_ns >= next_ns + tick_ns) {
            overruns++;
            next_ns += ((after_ns - next_ns) / tick_ns) * tick_ns;
        }
    }
    return HAL_OK;
}
