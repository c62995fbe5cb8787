/* SPDX-License-Identifier: MIT */
#define _DEFAULT_SOURCE
#include "can_raw.h"

#include <errno.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#define NS_PER_MS 1000000
#define CMSG_WORDS 8u /* 64 bytes of ancillary data: the SO_RXQ_OVFL count needs 24 */

static can_raw_counters_t counters;

static int64_t mono_ms(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0) {
        return 0;
    }
    return (int64_t)ts.tv_sec * 1000 + (int64_t)(ts.tv_nsec / NS_PER_MS);
}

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
    /* The kernel tells each read how many frames it dropped, and delivers
     * the controller's error frames: both are counted, never silently lost. */
    const int on = 1;
    (void)setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on);
    const can_err_mask_t err_mask = CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_BUSERROR |
                                    CAN_ERR_RESTARTED;
    (void)setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask);
    /* CAN FD frames too (the authenticated frames are 16 bytes); on an
     * interface without CAN FD (MTU 16) they then fail to send, classic
     * frames work as before. */
    (void)setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on);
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
    /* A classic frame up to 8 bytes, a CAN FD frame (bit-rate switched) above. */
    struct canfd_frame cf;
    if (f->dlc > sizeof f->data) {
        return HAL_ERR_IO;
    }
    memset(&cf, 0, sizeof cf);
    cf.can_id = f->extended ? ((f->id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (f->id & CAN_SFF_MASK);
    cf.len = f->dlc;
    const bool fd_frame = f->dlc > CAN_MAX_DLEN;
    if (fd_frame) {
        cf.flags = CANFD_BRS;
    }
    memcpy(cf.data, f->data, f->dlc);
    const size_t size = fd_frame ? CANFD_MTU : CAN_MTU; /* struct can_frame is the first CAN_MTU bytes */
    const int64_t deadline_ms = mono_ms() + CAN_RAW_SEND_WAIT_MS;
    for (;;) {
        const ssize_t n = send(fd, &cf, size, MSG_DONTWAIT);
        if (n == (ssize_t)size) {
            return HAL_OK;
        }
        if (n < 0 && (errno == ENOBUFS || errno == EAGAIN)) {
            /* Queue full: wait for room, but only so long; a signal (SIGTERM
             * asking the process to stop) ends the wait at once. */
            const int64_t left_ms = deadline_ms - mono_ms();
            struct pollfd p = {.fd = fd, .events = POLLOUT};
            if (left_ms <= 0 || (poll(&p, 1, (int)left_ms) < 0 && errno == EINTR)) {
                counters.tx_dropped++;
                return HAL_ERR_BUSY;
            }
            continue;
        }
        if (n < 0 && errno == EINTR) {
            counters.tx_dropped++;
            return HAL_ERR_BUSY;
        }
        return HAL_ERR_IO;
    }
}

/* Classify one error frame (linux/can/error.h). */
static void count_error_frame(const struct can_frame *cf)
{
    counters.error_frames++;
    const canid_t cls = cf->can_id & CAN_ERR_MASK;
    if ((cls & CAN_ERR_BUSOFF) != 0u) {
        counters.bus_off = true;
    }
    if ((cls & CAN_ERR_RESTARTED) != 0u) {
        counters.bus_off = false;
    }
    bool tx = (cls & CAN_ERR_TX_TIMEOUT) != 0u;
    if ((cls & CAN_ERR_CRTL) != 0u) {
        const uint8_t c = cf->data[1];
        tx = tx || (c & (CAN_ERR_CRTL_TX_OVERFLOW | CAN_ERR_CRTL_TX_WARNING | CAN_ERR_CRTL_TX_PASSIVE)) != 0u;
        if ((c & CAN_ERR_CRTL_RX_OVERFLOW) != 0u) {
            counters.rx_errors++;
        }
    }
    if (tx) {
        counters.tx_errors++;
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
    struct canfd_frame cf;
    static uint32_t rxq_dropped_last; /* the kernel's SO_RXQ_OVFL count at the last read */
    struct iovec iov = {.iov_base = &cf, .iov_len = sizeof cf};
    /* Ancillary data buffer, 8-byte aligned as struct cmsghdr needs. */
    uint64_t ctrl[CMSG_WORDS];
    _Static_assert(sizeof ctrl >= CMSG_SPACE(sizeof(uint32_t)), "room for the SO_RXQ_OVFL count");
    struct msghdr msg;
    memset(&msg, 0, sizeof msg);
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = ctrl;
    msg.msg_controllen = sizeof ctrl;
    const ssize_t n = recvmsg(fd, &msg, MSG_DONTWAIT);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
        return HAL_ERR_EMPTY;
    }
    if (n != (ssize_t)CAN_MTU && n != (ssize_t)CANFD_MTU) {
        return HAL_ERR_IO;
    }
    for (struct cmsghdr *c = CMSG_FIRSTHDR(&msg); c != NULL; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
            uint32_t dropped = 0u;
            memcpy(&dropped, CMSG_DATA(c), sizeof dropped);
            counters.rx_dropped += dropped - rxq_dropped_last; /* the kernel's count only goes up */
            rxq_dropped_last = dropped;
        }
    }
    if ((cf.can_id & CAN_ERR_FLAG) != 0u) {
        struct can_frame ef; /* error frames are classic frames */
        memcpy(&ef, &cf, sizeof ef);
        count_error_frame(&ef);
        return HAL_ERR_EMPTY;
    }
    if ((cf.can_id & CAN_RTR_FLAG) != 0u) {
        return HAL_ERR_EMPTY;
    }
    memset(f, 0, sizeof *f);
    f->extended = (cf.can_id & CAN_EFF_FLAG) != 0u;
    f->id = f->extended ? (cf.can_id & CAN_EFF_MASK) : (cf.can_id & CAN_SFF_MASK);
    /* A CAN FD frame longer than any message of the bus is dropped. */
    if (cf.len > sizeof f->data) {
        return HAL_ERR_EMPTY;
    }
    f->dlc = cf.len;
    memcpy(f->data, cf.data, cf.len);
    return HAL_OK;
}

void can_raw_counters(can_raw_counters_t *out)
{
    if (out != NULL) {
        *out = counters;
    }
}

void can_raw_close(int fd)
{
    if (fd >= 0) {
        (void)close(fd);
    }
}
