/* SPDX-License-Identifier: MIT */
#define _DEFAULT_SOURCE
#include "can_raw.h"

#include <errno.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

int can_raw_open(const char *ifname)
{
    if (ifname == NULL || strlen(ifname) >= IFNAMSIZ) {
        return HAL_ERR_IO;
    }
    const int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0) {
        return HAL_ERR_IO;
    }
    const int rcvbuf = CAN_RAW_RCVBUF_BYTES;
    (void)setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    const unsigned idx = if_nametoindex(ifname);
    addr.can_ifindex = (int)idx;
    if (idx == 0u || bind(fd, (const struct sockaddr *)&addr, sizeof addr) != 0) {
        (void)close(fd);
        return HAL_ERR_IO;
    }
    return fd;
}

int can_raw_send(int fd, const hal_can_frame_t *f)
{
    if (f == NULL) {
        return HAL_ERR_NULL;
    }
    struct can_frame cf;
    memset(&cf, 0, sizeof cf);
    cf.can_id = f->extended ? ((f->id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (f->id & CAN_SFF_MASK);
    cf.can_dlc = f->dlc > 8u ? 8u : f->dlc;
    memcpy(cf.data, f->data, sizeof cf.data);
    for (;;) {
        const ssize_t n = write(fd, &cf, sizeof cf);
        if (n == (ssize_t)sizeof cf) {
            return HAL_OK;
        }
        if (n < 0 && errno == ENOBUFS) {
            /* Transmit queue full for a moment: wait for room, never drop a lockstep frame. */
            struct pollfd p = {.fd = fd, .events = POLLOUT};
            (void)poll(&p, 1, 10);
            continue;
        }
        if (n < 0 && errno == EINTR) {
            continue;
        }
        return HAL_ERR_IO;
    }
}

int can_raw_recv(int fd, int timeout_ms, hal_can_frame_t *f)
{
    if (f == NULL) {
        return HAL_ERR_NULL;
    }
    struct pollfd p = {.fd = fd, .events = POLLIN};
    const int rc = poll(&p, 1, timeout_ms);
    if (rc == 0 || (rc < 0 && errno == EINTR)) {
        return HAL_ERR_EMPTY;
    }
    if (rc < 0) {
        return HAL_ERR_IO;
    }
    struct can_frame cf;
    const ssize_t n = read(fd, &cf, sizeof cf);
    if (n != (ssize_t)sizeof cf) {
        return HAL_ERR_IO;
    }
    if ((cf.can_id & (CAN_ERR_FLAG | CAN_RTR_FLAG)) != 0u) {
        return HAL_ERR_EMPTY;
    }
    memset(f, 0, sizeof *f);
    f->extended = (cf.can_id & CAN_EFF_FLAG) != 0u;
    f->id = f->extended ? (cf.can_id & CAN_EFF_MASK) : (cf.can_id & CAN_SFF_MASK);
    f->dlc = cf.can_dlc;
    memcpy(f->data, cf.data, sizeof f->data);
    return HAL_OK;
}

void can_raw_close(int fd)
{
    if (fd >= 0) {
        (void)close(fd);
    }
}
