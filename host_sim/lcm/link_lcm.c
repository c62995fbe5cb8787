/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "link_lcm.h"

#include <lcm/lcm.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "brakelink_can_bundle_t.h"
#include "ecu_proc.h"
#include "host_link.h"

#define MAX_FRAMES 64

struct link_lcm {
    lcm_t *lcm;
    int64_t session;
    ecu_proc_t ecu;
    link_plant_t plant;
    int64_t want_tick;
    bool got;
    hal_can_frame_t reply[MAX_FRAMES];
    size_t nreply;
    char url[LINK_LCM_URL_LEN];
    /* Real time (link_rt.h) */
    bool realtime;
    bool ready;                 /* the ECU announced HOST_LINK_LCM_TICK_READY */
    hal_can_frame_t hello[MAX_FRAMES]; /* the frames its READY carried: its start-up synchronisation request */
    size_t nhello;
    bool hello_taken;           /* given to the plant side (authenticated runs) */
    link_rt_t rt;
    bool fresh;                 /* reply holds a reply not unpacked yet */
    int64_t reply_tag;          /* newest plant tick the reply covers */
    brake_outputs_t last_out;   /* the last actuator outputs received */
    uint64_t missed_in_row;
};

/* The HAL frame of an LCM frame. */
static hal_can_frame_t from_lcm(const brakelink_can_frame_t *m)
{
    hal_can_frame_t f = {.id = (uint32_t)m->id, .dlc = (uint8_t)(m->dlc < 0 ? 0 : m->dlc)};
    memcpy(f.data, m->data, sizeof f.data);
    return f;
}

static void on_reply(const lcm_recv_buf_t *rbuf, const char *channel, const brakelink_can_bundle_t *msg, void *user)
{
    (void)rbuf;
    (void)channel;
    link_lcm_t *l = user;
    if (msg->session != l->session) {
        return;
    }
    if (msg->tick == HOST_LINK_LCM_TICK_READY) {
        l->ready = true;
        if (l->nhello == 0) { /* the first READY with frames is kept; repeats carry the same */
            const size_t n = msg->nframes < MAX_FRAMES ? (size_t)(msg->nframes > 0 ? msg->nframes : 0) : MAX_FRAMES;
            for (size_t i = 0; i < n; i++) {
                l->hello[i] = from_lcm(&msg->frames[i]);
            }
            l->nhello = n;
        }
        return;
    }
    if (l->realtime) {
        if (msg->tick < 0) {
            return;
        }
        /* Any reply is the newest actuator command; it answers every open tick <= its tag. */
        l->reply_tag = msg->tick;
        l->fresh = true;
        link_rt_reply(&l->rt, msg->tick, link_rt_now_ns());
    } else if (msg->tick != l->want_tick || l->got) {
        return;
    }
    l->nreply = 0;
    for (int32_t i = 0; i < msg->nframes && l->nreply < MAX_FRAMES; i++) {
        l->reply[l->nreply++] = from_lcm(&msg->frames[i]);
    }
    l->got = true;
}

link_lcm_t *link_lcm_open(const char *url, const char *ecu_path, const char *const *extra_args, int timing,
                          uint32_t tick_us, char *err, size_t err_len)
{
    if (ecu_proc_check(ecu_path, err, err_len) != ECU_PROC_OK) {
        return NULL;
    }
    link_lcm_t *l = calloc(1, sizeof *l);
    if (l == NULL) {
        snprintf(err, err_len, "link: out of memory");
        return NULL;
    }
    const pid_t pid = getpid();
    if (url != NULL) {
        snprintf(l->url, sizeof l->url, "%s", url);
    } else {
        /* A port per process keeps parallel runs apart; ttl=0 keeps packets on this host. */
        snprintf(l->url, sizeof l->url, "udpm://239.255.76.67:%d?ttl=0", 20000 + (int)(pid % 20000));
    }
    l->session = ((int64_t)pid << 24) ^ (int64_t)time(NULL);
    l->realtime = timing == LINK_TIMING_REALTIME;
    if (l->realtime && link_rt_init(&l->rt, tick_us) != LINK_RT_OK) {
        snprintf(err, err_len, "calib.tick_us: must be > 0 for --timing realtime");
        free(l);
        return NULL;
    }
    l->lcm = lcm_create(l->url);
    if (l->lcm == NULL) {
        snprintf(err, err_len, "--lcm-url: cannot open LCM at '%.100s'", l->url);
        free(l);
        return NULL;
    }
    (void)brakelink_can_bundle_t_subscribe(l->lcm, HOST_LINK_LCM_CH_ECU, on_reply, l);

    char session_s[32];
    snprintf(session_s, sizeof session_s, "%lld", (long long)l->session);
    const char *link_args[] = {"--lcm-url", l->url, "--session", session_s, "--timing",
                               l->realtime ? "realtime" : "lockstep", NULL};
    if (ecu_proc_start(&l->ecu, ecu_path, link_args, extra_args, err, err_len) != ECU_PROC_OK) {
        lcm_destroy(l->lcm);
        link_rt_free(&l->rt);
        free(l);
        return NULL;
    }
    return l;
}

static void publish(link_lcm_t *l, int64_t tick, const hal_can_frame_t *frames, size_t n)
{
    brakelink_can_frame_t m[LINK_PLANT_MAX_FRAMES];
    for (size_t i = 0; i < n && i < LINK_PLANT_MAX_FRAMES; i++) {
        m[i].id = (int32_t)frames[i].id;
        m[i].dlc = (int8_t)frames[i].dlc;
        memcpy(m[i].data, frames[i].data, sizeof m[i].data);
    }
    brakelink_can_bundle_t b = {.session = l->session, .tick = tick, .nframes = (int32_t)n, .frames = m};
    (void)brakelink_can_bundle_t_publish(l->lcm, HOST_LINK_LCM_CH_PLANT, &b);
}

/* Before tick 0: wait for the ECU's READY (real time), and in an
 * authenticated run for the one carrying its synchronisation request,
 * which the plant side then takes. */
static int await_ready(link_lcm_t *l, char *err, size_t err_len)
{
    int waited_ms = 0;
    const bool keyed = l->plant.auth.enabled;
    while (keyed ? !link_frames_have_sync_request(l->hello, l->nhello) : !l->ready) {
        const int rc = lcm_handle_timeout(l->lcm, LINK_LCM_RESEND_MS);
        if (rc < 0) {
            snprintf(err, err_len, "link: LCM receive failed before tick 0");
            return LINK_ERR_PEER;
        }
        if (rc == 0) {
            waited_ms += LINK_LCM_RESEND_MS;
            if (!ecu_proc_alive(&l->ecu)) {
                snprintf(err, err_len, "link: brake_ecu exited (status %d) before tick 0", l->ecu.status);
                return LINK_ERR_PEER;
            }
            if (waited_ms >= LINK_LCM_GIVE_UP_MS) {
                snprintf(err, err_len, "link: brake_ecu not ready in %d ms%s", LINK_LCM_GIVE_UP_MS,
                         keyed ? " (no synchronisation request)" : "");
                return LINK_ERR_PEER;
            }
        }
    }
    if (keyed && !l->hello_taken) {
        l->hello_taken = true;
        return link_plant_take_sync(&l->plant, l->hello, l->nhello, err, err_len);
    }
    return LINK_OK;
}

/* Real time (link_rt.h): send at tick's deadline, wait for a reply covering
 * it until the next deadline; a miss keeps the last outputs received. */
static int step_realtime(link_lcm_t *l, uint64_t tick, const brake_inputs_t *in, brake_outputs_t *out, char *err,
                         size_t err_len)
{
    if ((!l->ready || (l->plant.auth.enabled && !l->hello_taken)) && await_ready(l, err, err_len) != LINK_OK) {
        return LINK_ERR_PEER;
    }
    hal_can_frame_t rx[LINK_PLANT_MAX_FRAMES];
    const size_t nrx = link_plant_pack(&l->plant, tick, in, rx);
    uint64_t until_ns = 0;
    (void)link_rt_begin_tick(&l->rt, tick, &until_ns);
    l->want_tick = (int64_t)tick;
    publish(l, l->want_tick, rx, nrx);
    const int fd = lcm_get_fileno(l->lcm);
    bool answered = false;
    while (!answered) {
        const int rc = link_rt_wait_fd(fd, until_ns);
        if (rc < 0 || (rc > 0 && lcm_handle(l->lcm) != 0)) {
            snprintf(err, err_len, "link: LCM receive failed at tick %llu", (unsigned long long)tick);
            return LINK_ERR_PEER;
        }
        if (rc == 0) {
            break;
        }
        answered = l->fresh && l->reply_tag >= (int64_t)tick;
    }
    if (answered) {
        l->missed_in_row = 0;
    } else {
        link_rt_miss(&l->rt);
        l->missed_in_row++;
        if (!ecu_proc_alive(&l->ecu)) {
            snprintf(err, err_len, "link: brake_ecu exited (status %d) at tick %llu", l->ecu.status,
                     (unsigned long long)tick);
            return LINK_ERR_PEER;
        }
        if (l->missed_in_row * l->rt.tick_ns >= (uint64_t)LINK_LCM_GIVE_UP_MS * 1000000u) {
            snprintf(err, err_len, "link: no reply from brake_ecu for %d ms at tick %llu", LINK_LCM_GIVE_UP_MS,
                     (unsigned long long)tick);
            return LINK_ERR_PEER;
        }
    }
    if (l->fresh) {
        l->fresh = false;
        const int rc = link_plant_unpack(&l->plant, l->reply, l->nreply, &l->last_out, err, err_len);
        if (rc != LINK_OK) {
            return rc;
        }
    }
    *out = l->last_out;
    return LINK_OK;
}

int link_lcm_step(void *user, uint64_t tick, const brake_inputs_t *in, brake_outputs_t *out, char *err,
                  size_t err_len)
{
    link_lcm_t *l = user;
    if (l->realtime) {
        return step_realtime(l, tick, in, out, err, err_len);
    }
    if (l->plant.auth.enabled && !l->hello_taken && await_ready(l, err, err_len) != LINK_OK) {
        return LINK_ERR_PEER;
    }
    hal_can_frame_t rx[LINK_PLANT_MAX_FRAMES];
    const size_t nrx = link_plant_pack(&l->plant, tick, in, rx);
    l->want_tick = (int64_t)tick;
    l->got = false;
    int waited_ms = 0;
    publish(l, l->want_tick, rx, nrx);
    while (!l->got) {
        const int rc = lcm_handle_timeout(l->lcm, LINK_LCM_RESEND_MS);
        if (rc < 0) {
            snprintf(err, err_len, "link: LCM receive failed at tick %llu", (unsigned long long)tick);
            return LINK_ERR_PEER;
        }
        if (rc == 0) {
            waited_ms += LINK_LCM_RESEND_MS;
            if (!ecu_proc_alive(&l->ecu)) {
                snprintf(err, err_len, "link: brake_ecu exited (status %d) at tick %llu", l->ecu.status,
                         (unsigned long long)tick);
                return LINK_ERR_PEER;
            }
            if (waited_ms >= LINK_LCM_GIVE_UP_MS) {
                snprintf(err, err_len, "link: no reply from brake_ecu for tick %llu in %d ms",
                         (unsigned long long)tick, LINK_LCM_GIVE_UP_MS);
                return LINK_ERR_PEER;
            }
            /* Lost or early (ECU not yet subscribed): the ECU answers a repeat without stepping. */
            publish(l, l->want_tick, rx, nrx);
        }
    }
    return link_plant_unpack(&l->plant, l->reply, l->nreply, out, err, err_len);
}

link_plant_t *link_lcm_plant(link_lcm_t *l)
{
    return l == NULL ? NULL : &l->plant;
}

int link_lcm_rt_finish(link_lcm_t *l)
{
    if (l == NULL || !l->realtime) {
        return LINK_RT_ERR_PARAM;
    }
    const uint64_t until_ns = link_rt_now_ns() + (uint64_t)LINK_RT_FINISH_MS * 1000000u;
    const int fd = lcm_get_fileno(l->lcm);
    while (link_rt_open(&l->rt)) {
        const int rc = link_rt_wait_fd(fd, until_ns);
        if (rc <= 0 || lcm_handle(l->lcm) != 0) {
            break;
        }
    }
    return LINK_RT_OK;
}

int link_lcm_rt_stats(const link_lcm_t *l, link_rt_stats_t *s)
{
    if (l == NULL || s == NULL || !l->realtime) {
        return LINK_RT_ERR_PARAM;
    }
    return link_rt_stats(&l->rt, s);
}

/* End-of-run message (tick -1), repeated while the ECU has not exited. */
static void publish_end(void *user)
{
    publish(user, -1, NULL, 0);
}

int link_lcm_close(link_lcm_t *l)
{
    if (l == NULL) {
        return 0;
    }
    const int status = ecu_proc_stop(&l->ecu, publish_end, l);
    lcm_destroy(l->lcm);
    link_rt_free(&l->rt);
    free(l);
    return status;
}
