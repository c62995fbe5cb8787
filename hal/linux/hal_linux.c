/* SPDX-License-Identifier: MIT */
/*
 * Linux HAL: monotonic clock, stop-lamp and watchdog state for a host ECU
 * process. The SIL runner passes time and I/O to the controller directly and
 * does not link this file; the SocketCAN and LCM transports arrive with the
 * cross-process links (issue 4), until then CAN reports HAL_ERR_IO.
 */
#define _POSIX_C_SOURCE 200809L

#include <stddef.h>
#include <time.h>

#include "hal.h"

static bool lamp_on;
static uint32_t watchdog_kicks;

uint32_t hal_time_now_us(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0) {
        return 0u;
    }
    /* Wraps at 2^32 us as the HAL contract says; unsigned arithmetic. */
    uint64_t us = (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
    return (uint32_t)us;
}

int hal_can_send(const hal_can_frame_t *frame)
{
    return (frame == NULL) ? HAL_ERR_NULL : HAL_ERR_IO;
}

int hal_can_receive(hal_can_frame_t *frame)
{
    return (frame == NULL) ? HAL_ERR_NULL : HAL_ERR_EMPTY;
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
