/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "link_vcan.h"

#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "can_raw.h"
#include "ecu_proc.h"
#include "host_link.h"

#define MAX_FRAMES 64

struct link_vcan {
    int fd;
    uint32_t session;
    ecu_proc_t ecu;
    bool ready;                      /* the ECU announced its socket */
    link_plant_t plant;
    hal_can_frame_t reply[MAX_FRAMES];
    size_t nreply;
    char ifname[HOST_LINK_CAN_IFNAME_LEN];
    /* Real time (link_rt.h) */
    bool realtime;
    link_rt_t rt;
    hal_can_frame_t coll[MAX_FRAMES]; /* ECU frames since its last sync */
    size_t ncoll;
    bool fresh;                       /* reply holds a complete reply not unpacked yet */
    int64_t reply_tag;                /* newest plant tick the reply covers */
    brake_outputs_t last_out;         /* the last actuator outputs received */
    uint64_t missed_in_row;
};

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

static int send_sync(link_vcan_t *l, uint32_t tick)
{
    hal_can_frame_t f = {.id = HOST_LINK_CAN_ID_PLANT_SYNC, .dlc = 8u};
    put_u32(&f.data[0], tick);
    put_u32(&f.data[4], l->session);
    return can_raw_send(l->fd, &f);
}

link_vcan_t *link_vcan_open(const char *ifname, const char *ecu_path, const char *const *extra_args, int timing,
                            uint32_t tick_us, char *err, size_t err_len)
{
    if (ifname == NULL) {
        ifname = LINK_VCAN_DEFAULT_IF;
    }
    if (strlen(ifname) >= HOST_LINK_CAN_IFNAME_LEN) {
        snprintf(err, err_len, "--can-if: interface name longer than %u characters", HOST_LINK_CAN_IFNAME_LEN - 1u);
        return NULL;
    }
    if (ecu_proc_check(ecu_path, err, err_len) != ECU_PROC_OK) {
        return NULL;
    }
    link_vcan_t *l = calloc(1, sizeof *l);
    if (l == NULL) {
        snprintf(err, err_len, "link: out of memory");
        return NULL;
    }
    snprintf(l->ifname, sizeof l->ifname, "%s", ifname);
    l->realtime = timing == LINK_TIMING_REALTIME;
    if (l->realtime && link_rt_init(&l->rt, tick_us) != LINK_RT_OK) {
        snprintf(err, err_len, "calib.tick_us: must be > 0 for --timing realtime");
        free(l);
        return NULL;
    }
    /* Bind before the ECU starts so its READY sync cannot be missed. */
    l->fd = can_raw_open(ifname);
    if (l->fd < 0) {
        snprintf(err, err_len, "--can-if: cannot open SocketCAN interface '%s' (%s)", ifname,
                 errno != 0 ? strerror(errno) : "no such interface");
        free(l);
        return NULL;
    }
    l->session = ((uint32_t)getpid() << 12) ^ (uint32_t)time(NULL);
    if (l->session >= HOST_LINK_CAN_TICK_READY) {
        l->session = 1u;
    }
    char session_s[16];
    snprintf(session_s, sizeof session_s, "%lu", (unsigned long)l->session);
    const char *link_args[] = {"--link", "vcan", "--can-if", l->ifname, "--session", session_s,
                               "--timing", l->realtime ? "realtime" : "lockstep", NULL};
    if (ecu_proc_start(&l->ecu, ecu_path, link_args, extra_args, err, err_len) != ECU_PROC_OK) {
        can_raw_close(l->fd);
        link_rt_free(&l->rt);
        free(l);
        return NULL;
    }
    return l;
}

/* Collect the ECU's frames until its sync of want (READY when want is
 * HOST_LINK_CAN_TICK_READY). LINK_OK or LINK_ERR_PEER with a reason in err. */
static int collect(link_vcan_t *l, uint32_t want, uint64_t tick, char *err, size_t err_len)
{
    int waited_ms = 0;
    l->nreply = 0;
    for (;;) {
        hal_can_frame_t f;
        const int rc = can_raw_recv(l->fd, LINK_VCAN_POLL_MS, &f);
        if (rc == HAL_ERR_IO) {
            snprintf(err, err_len, "link: SocketCAN receive failed on %s at tick %llu", l->ifname,
                     (unsigned long long)tick);
            return LINK_ERR_PEER;
        }
        if (rc == HAL_ERR_EMPTY) {
            waited_ms += LINK_VCAN_POLL_MS;
            if (!ecu_proc_alive(&l->ecu)) {
                snprintf(err, err_len, "link: brake_ecu exited (status %d) at tick %llu", l->ecu.status,
                         (unsigned long long)tick);
                return LINK_ERR_PEER;
            }
            if (waited_ms >= LINK_VCAN_GIVE_UP_MS) {
                snprintf(err, err_len, "link: no reply from brake_ecu on %s for tick %llu in %d ms", l->ifname,
                         (unsigned long long)tick, LINK_VCAN_GIVE_UP_MS);
                return LINK_ERR_PEER;
            }
            continue;
        }
        if (!f.extended && f.id == HOST_LINK_CAN_ID_ECU_SYNC) {
            if (f.dlc == 8u && get_u32(&f.data[4]) == l->session && get_u32(&f.data[0]) == want) {
                return LINK_OK;
            }
            continue;
        }
        if (l->nreply < MAX_FRAMES) {
            l->reply[l->nreply++] = f; /* before READY: the ECU's start-up frames */
        }
    }
}

static int send_tick(link_vcan_t *l, uint64_t tick, const hal_can_frame_t *rx, size_t nrx, char *err,
                     size_t err_len)
{
    for (size_t i = 0; i < nrx; i++) {
        if (can_raw_send(l->fd, &rx[i]) != HAL_OK) {
            snprintf(err, err_len, "link: SocketCAN send failed on %s at tick %llu", l->ifname,
                     (unsigned long long)tick);
            return LINK_ERR_PEER;
        }
    }
    if (send_sync(l, (uint32_t)tick) != HAL_OK) {
        snprintf(err, err_len, "link: SocketCAN send failed on %s at tick %llu", l->ifname, (unsigned long long)tick);
        return LINK_ERR_PEER;
    }
    return LINK_OK;
}

/* Real time: take one frame arriving before until_ns. Returns 1 when it
 * completed a reply (the ECU's sync), 0 for another frame or the deadline
 * (*timed_out set), LINK_ERR_PEER when the socket fails. */
static int rt_receive(link_vcan_t *l, uint64_t until_ns, bool *timed_out)
{
    *timed_out = false;
    const int rc = link_rt_wait_fd(l->fd, until_ns);
    if (rc == 0) {
        *timed_out = true;
        return 0;
    }
    hal_can_frame_t f;
    const int rr = rc < 0 ? HAL_ERR_IO : can_raw_recv(l->fd, 0, &f);
    if (rr == HAL_ERR_EMPTY) {
        return 0;
    }
    if (rr != HAL_OK) {
        return LINK_ERR_PEER;
    }
    if (f.extended || f.id != HOST_LINK_CAN_ID_ECU_SYNC) {
        if (l->ncoll < MAX_FRAMES) {
            l->coll[l->ncoll++] = f;
        }
        return 0;
    }
    if (f.dlc != 8u || get_u32(&f.data[4]) != l->session || get_u32(&f.data[0]) >= HOST_LINK_CAN_TICK_READY) {
        return 0;
    }
    /* A complete reply: the newest actuator command, answering every open tick <= its tag. */
    memcpy(l->reply, l->coll, l->ncoll * sizeof l->coll[0]);
    l->nreply = l->ncoll;
    l->ncoll = 0;
    l->reply_tag = (int64_t)get_u32(&f.data[0]);
    l->fresh = true;
    link_rt_reply(&l->rt, l->reply_tag, link_rt_now_ns());
    return 1;
}

/* Real time (link_rt.h): send at tick's deadline, wait for a complete reply
 * (frames up to the ECU's sync) covering it until the next deadline; a miss
 * keeps the last outputs received. */
static int step_realtime(link_vcan_t *l, uint64_t tick, const brake_inputs_t *in, brake_outputs_t *out, char *err,
                         size_t err_len)
{
    hal_can_frame_t rx[LINK_PLANT_MAX_FRAMES];
    const size_t nrx = link_plant_pack(&l->plant, tick, in, rx);
    uint64_t until_ns = 0;
    (void)link_rt_begin_tick(&l->rt, tick, &until_ns);
    if (send_tick(l, tick, rx, nrx, err, err_len) != LINK_OK) {
        return LINK_ERR_PEER;
    }
    bool answered = false;
    bool timed_out = false;
    while (!answered && !timed_out) {
        const int rc = rt_receive(l, until_ns, &timed_out);
        if (rc < 0) {
            snprintf(err, err_len, "link: SocketCAN receive failed on %s at tick %llu", l->ifname,
                     (unsigned long long)tick);
            return LINK_ERR_PEER;
        }
        answered = rc == 1 && l->reply_tag >= (int64_t)tick;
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
        if (l->missed_in_row * l->rt.tick_ns >= (uint64_t)LINK_VCAN_GIVE_UP_MS * 1000000u) {
            snprintf(err, err_len, "link: no reply from brake_ecu on %s for %d ms at tick %llu", l->ifname,
                     LINK_VCAN_GIVE_UP_MS, (unsigned long long)tick);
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

int link_vcan_step(void *user, uint64_t tick, const brake_inputs_t *in, brake_outputs_t *out, char *err,
                   size_t err_len)
{
    link_vcan_t *l = user;
    if (!l->ready) {
        /* An authenticated ECU's second READY follows its synchronisation request. */
        do {
            if (collect(l, HOST_LINK_CAN_TICK_READY, tick, err, err_len) != LINK_OK) {
                return LINK_ERR_PEER;
            }
        } while (l->plant.auth.enabled && !link_frames_have_sync_request(l->reply, l->nreply));
        if (l->plant.auth.enabled && link_plant_take_sync(&l->plant, l->reply, l->nreply, err, err_len) != LINK_OK) {
            return LINK_ERR_FRAME;
        }
        l->ready = true;
    }
    if (l->realtime) {
        return step_realtime(l, tick, in, out, err, err_len);
    }
    hal_can_frame_t rx[LINK_PLANT_MAX_FRAMES];
    const size_t nrx = link_plant_pack(&l->plant, tick, in, rx);
    for (size_t i = 0; i < nrx; i++) {
        if (can_raw_send(l->fd, &rx[i]) != HAL_OK) {
            snprintf(err, err_len, "link: SocketCAN send failed on %s at tick %llu", l->ifname,
                     (unsigned long long)tick);
            return LINK_ERR_PEER;
        }
    }
    if (send_sync(l, (uint32_t)tick) != HAL_OK) {
        snprintf(err, err_len, "link: SocketCAN send failed on %s at tick %llu", l->ifname, (unsigned long long)tick);
        return LINK_ERR_PEER;
    }
    if (collect(l, (uint32_t)tick, tick, err, err_len) != LINK_OK) {
        return LINK_ERR_PEER;
    }
    return link_plant_unpack(&l->plant, l->reply, l->nreply, out, err, err_len);
}

link_plant_t *link_vcan_plant(link_vcan_t *l)
{
    return l == NULL ? NULL : &l->plant;
}

int link_vcan_rt_finish(link_vcan_t *l)
{
    if (l == NULL || !l->realtime) {
        return LINK_RT_ERR_PARAM;
    }
    const uint64_t until_ns = link_rt_now_ns() + (uint64_t)LINK_RT_FINISH_MS * 1000000u;
    bool timed_out = false;
    while (link_rt_open(&l->rt) && !timed_out) {
        if (rt_receive(l, until_ns, &timed_out) < 0) {
            break;
        }
    }
    return LINK_RT_OK;
}

int link_vcan_rt_stats(const link_vcan_t *l, link_rt_stats_t *s)
{
    if (l == NULL || s == NULL || !l->realtime) {
        return LINK_RT_ERR_PARAM;
    }
    return link_rt_stats(&l->rt, s);
}

int link_vcan_close(link_vcan_t *l)
{
    if (l == NULL) {
        return 0;
    }
    (void)send_sync(l, HOST_LINK_CAN_TICK_END);
    const int status = ecu_proc_stop(&l->ecu, NULL, NULL);
    can_raw_close(l->fd);
    link_rt_free(&l->rt);
    free(l);
    return status;
}
