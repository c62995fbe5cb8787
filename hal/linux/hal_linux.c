/* SPDX-License-Identifier: MIT */
/*
 * Linux HAL: monotonic (or lockstep) clock and an absolute-time sleep for
 * the real-time loop, CAN frame queues, stop-lamp and
 * watchdog state for a host ECU process. The transports (hal_lcm.c and
 * hal_socketcan.c) fill the receive queue and drain the transmit queue; the SIL's
 * in-process runner does not link this file.
 */
#define _POSIX_C_SOURCE 200809L

#include <stddef.h>
#include <time.h>

#include "hal.h"
#include "hal_linux.h"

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

void hal_linux_set_time_us(uint32_t now_us)
{
    lockstep = true;
    lockstep_us = now_us;
}

uint64_t hal_linux_mono_ns(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0) {
        return 0u;
    }
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

int hal_linux_sleep_until_ns(uint64_t t_ns)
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
    return (uint32_t)(hal_linux_mono_ns() / 1000u);
}

int hal_can_send(const hal_can_frame_t *frame)
{
    if (frame == NULL) {
        return HAL_ERR_NULL;
    }
    return frame->dlc > HAL_CAN_DLC_MAX ? HAL_ERR_IO : push(&txq, frame);
}

int hal_can_receive(hal_can_frame_t *frame)
{
    return (frame == NULL) ? HAL_ERR_NULL : pop(&rxq, frame);
}

int hal_linux_rx_push(const hal_can_frame_t *f)
{
    return f == NULL ? HAL_ERR_NULL : push(&rxq, f);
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

void hal_brake_lamp_set(bool on)
{
    lamp_on = on;
}

void hal_watchdog_kick(void)
{
    watchdog_kicks++;
}
