/* SPDX-License-Identifier: MIT */
/*
 * SocketCAN lockstep transport of the host ECU (hal_linux.h): raw CAN frames
 * on one interface. Application frames received before the plant's sync frame
 * of tick k are queued for hal_can_receive; after ecu_step the frames
 * hal_can_send queued go out, closed by the ECU's sync frame of tick k. In
 * real time the ECU takes whatever the socket holds each period
 * (hal_linux_can_take) and closes its frames with the newest plant tick.
 */
#define _POSIX_C_SOURCE 200809L

#include <string.h>

#include "can_raw.h"
#include "hal_linux.h"

static int fd = -1;
static uint32_t session;
static int64_t last_tick = -1;   /* last tick passed to the application */

static void put_u32(uint8_t *p, uint32_t v)
{
    for (unsigned i = 0; i < 4u; i++) {
        p[i] = (uint8_t)(v >> (8u * i));
    }
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static int send_sync(uint32_t tick)
{
    hal_can_frame_t f = {.id = HOST_LINK_CAN_ID_ECU_SYNC, .dlc = 8u};
    put_u32(&f.data[0], tick);
    put_u32(&f.data[4], session);
    return can_raw_send(fd, &f);
}

int hal_linux_can_open(const char *ifname, uint32_t run_session)
{
    fd = can_raw_open(ifname);
    if (fd < 0) {
        return HAL_ERR_IO;
    }
    session = run_session;
    return send_sync(HOST_LINK_CAN_TICK_READY);
}

#define TAKE_OTHER 0      /* take_frame: queued, or not ours */
#define TAKE_NEW_TICK 2   /* take_frame: the plant's sync of a newer tick (distinct from HAL_LINUX_END) */
_Static_assert(TAKE_NEW_TICK != HAL_LINUX_END && TAKE_OTHER != HAL_LINUX_END, "take_frame results are distinct");

/* A received frame: application frames are queued; the plant's sync of this
 * session ends the run (HAL_LINUX_END) or, for a newer tick, sets last_tick
 * (TAKE_NEW_TICK); anything else is dropped (TAKE_OTHER). */
static int take_frame(const hal_can_frame_t *f)
{
    if (f->extended || f->id != HOST_LINK_CAN_ID_PLANT_SYNC) {
        (void)hal_linux_rx_push(f);
        return TAKE_OTHER;
    }
    if (f->dlc != 8u || get_u32(&f->data[4]) != session) {
        return TAKE_OTHER;   /* another run's sync: not ours */
    }
    const uint32_t t = get_u32(&f->data[0]);
    if (t == HOST_LINK_CAN_TICK_END) {
        return HAL_LINUX_END;
    }
    if ((int64_t)t <= last_tick) {
        return TAKE_OTHER;
    }
    last_tick = (int64_t)t;
    return TAKE_NEW_TICK;
}

int hal_linux_can_wait(int timeout_ms, int64_t *tick)
{
    if (fd < 0 || tick == NULL) {
        return HAL_ERR_NULL;
    }
    for (;;) {
        hal_can_frame_t f;
        const int rc = can_raw_recv(fd, timeout_ms, &f);
        if (rc != HAL_OK) {
            return rc;
        }
        const int k = take_frame(&f);
        if (k == HAL_LINUX_END) {
            return HAL_LINUX_END;
        }
        if (k == TAKE_NEW_TICK) {
            *tick = last_tick;
            return HAL_OK;
        }
    }
}

int hal_linux_can_take(int64_t *tick, uint32_t *new_ticks)
{
    if (fd < 0 || tick == NULL || new_ticks == NULL) {
        return HAL_ERR_NULL;
    }
    *new_ticks = 0;
    for (;;) {
        hal_can_frame_t f;
        const int rc = can_raw_recv(fd, 0, &f);
        if (rc == HAL_ERR_EMPTY) {
            return HAL_OK;
        }
        if (rc != HAL_OK) {
            return rc;
        }
        const int k = take_frame(&f);
        if (k == HAL_LINUX_END) {
            return HAL_LINUX_END;
        }
        if (k == TAKE_NEW_TICK) {
            (*new_ticks)++;
            *tick = last_tick;
        }
    }
}

/* Every frame hal_can_send queued, then the ECU's sync frame of tag. */
static int send_queued(uint32_t tag)
{
    if (fd < 0) {
        return HAL_ERR_NULL;
    }
    hal_can_frame_t f;
    while (hal_linux_tx_take(&f) == HAL_OK) {
        /* A frame the queue had no room for is dropped and counted
         * (can_raw_counters, a transmit error); only a dead socket ends the run. */
        if (can_raw_send(fd, &f) == HAL_ERR_IO) {
            return HAL_ERR_IO;
        }
    }
    return send_sync(tag);
}

int hal_linux_can_publish(int64_t tick)
{
    return send_queued((uint32_t)tick);
}

int hal_linux_can_hello(void)
{
    return send_queued(HOST_LINK_CAN_TICK_READY);
}

uint32_t hal_linux_can_exec_faults(void)
{
    static can_raw_counters_t seen;
    can_raw_counters_t now;
    can_raw_counters(&now);
    uint32_t f = 0u;
    if (now.rx_dropped != seen.rx_dropped || now.rx_errors != seen.rx_errors) {
        f |= HAL_EXEC_RX_OVERFLOW;
    }
    if (now.tx_dropped != seen.tx_dropped || now.tx_errors != seen.tx_errors) {
        f |= HAL_EXEC_TX_ERROR;
    }
    if (now.bus_off) {
        f |= HAL_EXEC_BUS_OFF;
    }
    seen = now;
    return f;
}

void hal_linux_can_close(void)
{
    can_raw_close(fd);
    fd = -1;
}
