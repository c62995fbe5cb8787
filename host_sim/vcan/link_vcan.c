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
#include "hal_linux.h"

#define MAX_FRAMES 64

struct link_vcan {
    int fd;
    uint32_t session;
    ecu_proc_t ecu;
    bool ready;                      /* the ECU announced its socket */
    link_plant_t plant;
    hal_can_frame_t reply[MAX_FRAMES];
    size_t nreply;
    char ifname[HAL_LINUX_CAN_IFNAME_LEN];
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
    hal_can_frame_t f = {.id = HAL_LINUX_CAN_ID_PLANT_SYNC, .dlc = 8u};
    put_u32(&f.data[0], tick);
    put_u32(&f.data[4], l->session);
    return can_raw_send(l->fd, &f);
}

link_vcan_t *link_vcan_open(const char *ifname, const char *ecu_path, const char *const *extra_args, char *err,
                            size_t err_len)
{
    if (ifname == NULL) {
        ifname = LINK_VCAN_DEFAULT_IF;
    }
    if (strlen(ifname) >= HAL_LINUX_CAN_IFNAME_LEN) {
        snprintf(err, err_len, "--can-if: interface name longer than %u characters", HAL_LINUX_CAN_IFNAME_LEN - 1u);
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
    /* Bind before the ECU starts so its READY sync cannot be missed. */
    l->fd = can_raw_open(ifname);
    if (l->fd < 0) {
        snprintf(err, err_len, "--can-if: cannot open SocketCAN interface '%s' (%s)", ifname,
                 errno != 0 ? strerror(errno) : "no such interface");
        free(l);
        return NULL;
    }
    l->session = ((uint32_t)getpid() << 12) ^ (uint32_t)time(NULL);
    if (l->session >= HAL_LINUX_CAN_TICK_READY) {
        l->session = 1u;
    }
    char session_s[16];
    snprintf(session_s, sizeof session_s, "%lu", (unsigned long)l->session);
    const char *link_args[] = {"--link", "vcan", "--can-if", l->ifname, "--session", session_s, NULL};
    if (ecu_proc_start(&l->ecu, ecu_path, link_args, extra_args, err, err_len) != ECU_PROC_OK) {
        can_raw_close(l->fd);
        free(l);
        return NULL;
    }
    return l;
}

/* Collect the ECU's frames until its sync of want (READY when want is
 * HAL_LINUX_CAN_TICK_READY). LINK_OK or LINK_ERR_PEER with a reason in err. */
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
        if (!f.extended && f.id == HAL_LINUX_CAN_ID_ECU_SYNC) {
            if (f.dlc == 8u && get_u32(&f.data[4]) == l->session && get_u32(&f.data[0]) == want) {
                return LINK_OK;
            }
            continue;
        }
        if (want != HAL_LINUX_CAN_TICK_READY && l->nreply < MAX_FRAMES) {
            l->reply[l->nreply++] = f;
        }
    }
}

int link_vcan_step(void *user, uint64_t tick, const brake_inputs_t *in, brake_outputs_t *out, char *err,
                   size_t err_len)
{
    link_vcan_t *l = user;
    if (!l->ready) {
        if (collect(l, HAL_LINUX_CAN_TICK_READY, tick, err, err_len) != LINK_OK) {
            return LINK_ERR_PEER;
        }
        l->ready = true;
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

int link_vcan_close(link_vcan_t *l)
{
    if (l == NULL) {
        return 0;
    }
    (void)send_sync(l, HAL_LINUX_CAN_TICK_END);
    const int status = ecu_proc_stop(&l->ecu, NULL, NULL);
    can_raw_close(l->fd);
    free(l);
    return status;
}
