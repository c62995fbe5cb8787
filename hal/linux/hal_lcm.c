/* SPDX-License-Identifier: MIT */
/*
 * LCM lockstep transport of the host ECU (hal_linux.h): receives the plant's
 * bundle of CAN frames for tick k on HOST_LINK_LCM_CH_PLANT, queues them, and
 * publishes the ECU's frames for tick k on HOST_LINK_LCM_CH_ECU. In real
 * time the ECU instead takes every bundle that arrived each period
 * (hal_linux_lcm_take) and tags its reply with the newest tick. UDP
 * multicast with ttl=0 keeps every packet on this host.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <lcm/lcm.h>
#include <poll.h>
#include <string.h>

#include "brakelink_can_bundle_t.h"
#include "hal_linux.h"

#define MAX_FRAMES HAL_LINUX_QUEUE_LEN

static lcm_t *lcm;
static int64_t session;
static int64_t last_tick = -1;          /* last tick passed to the application */
static bool have_new;
static int64_t new_tick;
static bool ended;
static brakelink_can_frame_t reply[MAX_FRAMES];
static int32_t reply_n;
static bool have_reply;
static brakelink_can_frame_t hello[MAX_FRAMES]; /* the start-up frames READY carries (hal_linux_lcm_hello) */
static int32_t hello_n;
static bool draining;                   /* hal_linux_lcm_take: every newer bundle is taken */
static uint32_t taken;                  /* bundles taken by the current drain */

static void to_lcm(const hal_can_frame_t *f, brakelink_can_frame_t *m)
{
    m->id = (int32_t)f->id;
    m->dlc = (int8_t)f->dlc;
    memcpy(m->data, f->data, sizeof m->data);
}

static void publish_reply(int64_t tick)
{
    brakelink_can_bundle_t b = {.session = session, .tick = tick, .nframes = reply_n, .frames = reply};
    (void)brakelink_can_bundle_t_publish(lcm, HOST_LINK_LCM_CH_ECU, &b);
}

static void on_bundle(const lcm_recv_buf_t *rbuf, const char *channel, const brakelink_can_bundle_t *msg, void *user)
{
    (void)rbuf;
    (void)channel;
    (void)user;
    if (msg->session != session || (have_new && !draining)) {
        return;
    }
    if (msg->tick == HOST_LINK_LCM_TICK_END) {
        ended = true;
        return;
    }
    if (msg->tick < 0 || (draining && msg->tick <= last_tick)) {
        return;
    }
    if (msg->tick <= last_tick) {
        /* The plant did not get our reply: send it again, do not step twice. */
        if (msg->tick == last_tick && have_reply) {
            publish_reply(last_tick);
        }
        return;
    }
    for (int32_t i = 0; i < msg->nframes; i++) {
        const brakelink_can_frame_t *m = &msg->frames[i];
        hal_can_frame_t f = {.id = (uint32_t)m->id, .extended = false,
                             .dlc = (uint8_t)(m->dlc < 0 ? 0 : m->dlc)};
        _Static_assert(sizeof f.data == sizeof m->data, "the LCM frame carries the HAL frame's bytes");
        memcpy(f.data, m->data, sizeof f.data);
        (void)hal_linux_rx_push(&f);
    }
    new_tick = msg->tick;
    have_new = true;
    if (draining) {
        last_tick = msg->tick;
        taken++;
    }
}

int hal_linux_lcm_open(const char *url, int64_t run_session)
{
    lcm = lcm_create(url);
    if (lcm == NULL) {
        return HAL_ERR_IO;
    }
    session = run_session;
    return brakelink_can_bundle_t_subscribe(lcm, HOST_LINK_LCM_CH_PLANT, on_bundle, NULL) != NULL ? HAL_OK
                                                                                                   : HAL_ERR_IO;
}

int hal_linux_lcm_wait(int timeout_ms, int64_t *tick)
{
    if (lcm == NULL || tick == NULL) {
        return HAL_ERR_NULL;
    }
    have_new = false;
    while (!have_new && !ended) {
        const int rc = lcm_handle_timeout(lcm, timeout_ms);
        if (rc < 0) {
            return HAL_ERR_IO;
        }
        if (rc == 0) {
            return HAL_ERR_EMPTY;
        }
    }
    if (ended) {
        return HAL_LINUX_END;
    }
    *tick = new_tick;
    last_tick = new_tick;
    return HAL_OK;
}

int hal_linux_lcm_publish(int64_t tick)
{
    if (lcm == NULL) {
        return HAL_ERR_NULL;
    }
    hal_can_frame_t f;
    reply_n = 0;
    while (reply_n < (int32_t)MAX_FRAMES && hal_linux_tx_take(&f) == HAL_OK) {
        to_lcm(&f, &reply[reply_n++]);
    }
    have_reply = true;
    brakelink_can_bundle_t b = {.session = session, .tick = tick, .nframes = reply_n, .frames = reply};
    return brakelink_can_bundle_t_publish(lcm, HOST_LINK_LCM_CH_ECU, &b) == 0 ? HAL_OK : HAL_ERR_IO;
}

int hal_linux_lcm_ready(void)
{
    if (lcm == NULL) {
        return HAL_ERR_NULL;
    }
    brakelink_can_bundle_t b = {.session = session, .tick = HOST_LINK_LCM_TICK_READY, .nframes = hello_n,
                                .frames = hello};
    return brakelink_can_bundle_t_publish(lcm, HOST_LINK_LCM_CH_ECU, &b) == 0 ? HAL_OK : HAL_ERR_IO;
}

int hal_linux_lcm_hello(void)
{
    if (lcm == NULL) {
        return HAL_ERR_NULL;
    }
    hal_can_frame_t f;
    hello_n = 0;
    while (hello_n < (int32_t)MAX_FRAMES && hal_linux_tx_take(&f) == HAL_OK) {
        to_lcm(&f, &hello[hello_n++]);
    }
    return hal_linux_lcm_ready();
}

bool hal_linux_lcm_has_hello(void)
{
    return hello_n > 0;
}

int hal_linux_lcm_take(int64_t *tick, uint32_t *new_ticks)
{
    if (lcm == NULL || tick == NULL || new_ticks == NULL) {
        return HAL_ERR_NULL;
    }
    const int fd = lcm_get_fileno(lcm);
    int rc = HAL_OK;
    draining = true;
    taken = 0;
    while (!ended) {
        struct pollfd p = {.fd = fd, .events = POLLIN};
        const int n = poll(&p, 1, 0);
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n < 0 || (n > 0 && lcm_handle(lcm) != 0)) {
            rc = HAL_ERR_IO;
            break;
        }
        if (n == 0) {
            break;
        }
    }
    draining = false;
    have_new = false;
    *new_ticks = taken;
    if (taken > 0u) {
        *tick = new_tick;
    }
    return rc != HAL_OK ? rc : (ended ? HAL_LINUX_END : HAL_OK);
}

void hal_linux_lcm_close(void)
{
    if (lcm != NULL) {
        lcm_destroy(lcm);
        lcm = NULL;
    }
}
