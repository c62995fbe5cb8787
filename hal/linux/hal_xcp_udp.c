/* SPDX-License-Identifier: MIT */
/*
 * XCP on UDP for the host ECU process (hal.h hal_xcp_*, hal_host.h
 * hal_host_open_xcp_udp): a non-blocking IPv4 socket bound to the address
 * given with --xcp-udp. XCP on Ethernet frames each packet with a 2-byte
 * length and a 2-byte counter (little endian); a datagram may hold several
 * packets. Replies and DTOs go, one per datagram, to the latest sender, with
 * this slave's own counter (one up per packet sent, so a tool sees a lost
 * DTO as a gap). Addresses: the ELF's, i.e. the pointer less the load
 * offset of the position-independent executable (dl_iterate_phdr's first
 * object is the executable itself).
 */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <link.h>
#include <netinet/in.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "hal.h"
#include "hal_host.h"
#include "hal_linux.h"

#define XCP_UDP_PACKET_MAX 64u /* firmware/xcp.h XCP_PACKET_MAX */
#define XCP_ETH_HEADER 4u
#define DATAGRAM_MAX 1500u

static int sock = -1;
static struct sockaddr_in master;
static bool have_master;
static uint16_t tx_counter;
static uint8_t rx_buf[DATAGRAM_MAX];
static size_t rx_len;
static size_t rx_at;

int hal_host_open_xcp_udp(const char *host, uint16_t port, char *err, size_t err_len)
{
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    if (host == NULL || inet_pton(AF_INET, host, &a.sin_addr) != 1) {
        snprintf(err, err_len, "--xcp-udp: '%.60s' is not an IPv4 address", host != NULL ? host : "");
        return HAL_ERR_IO;
    }
    const int s = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (s < 0) {
        snprintf(err, err_len, "--xcp-udp: socket: %s", strerror(errno));
        return HAL_ERR_IO;
    }
    if (bind(s, (const struct sockaddr *)&a, sizeof a) != 0) {
        snprintf(err, err_len, "--xcp-udp: bind %.60s:%u: %s", host, (unsigned)port, strerror(errno));
        (void)close(s);
        return HAL_ERR_IO;
    }
    sock = s;
    have_master = false;
    tx_counter = 0u;
    rx_len = 0u;
    rx_at = 0u;
    return HAL_OK;
}

void hal_linux_xcp_close(void)
{
    if (sock >= 0) {
        (void)close(sock);
    }
    sock = -1;
}

uint32_t hal_xcp_packet_max(void)
{
    return (sock >= 0) ? XCP_UDP_PACKET_MAX : 0u;
}

int hal_xcp_receive(uint8_t *pkt, uint32_t cap, uint32_t *len)
{
    if (pkt == NULL || len == NULL) {
        return HAL_ERR_NULL;
    }
    if (sock < 0) {
        return HAL_ERR_CHANNEL;
    }
    for (;;) {
        if (rx_at + XCP_ETH_HEADER <= rx_len) {
            const size_t n = (size_t)rx_buf[rx_at] | ((size_t)rx_buf[rx_at + 1u] << 8);
            const size_t at = rx_at + XCP_ETH_HEADER;
            if (n == 0u || at + n > rx_len) {
                rx_len = 0u; /* a malformed rest: drop the datagram's rest */
                rx_at = 0u;
                continue;
            }
            rx_at = at + n;
            if (n > cap) {
                continue; /* longer than any command: dropped */
            }
            memcpy(pkt, &rx_buf[at], n);
            *len = (uint32_t)n;
            return HAL_OK;
        }
        struct sockaddr_in from;
        socklen_t flen = sizeof from;
        const ssize_t r = recvfrom(sock, rx_buf, sizeof rx_buf, 0, (struct sockaddr *)&from, &flen);
        if (r < 0) {
            return (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) ? HAL_ERR_EMPTY : HAL_ERR_IO;
        }
        master = from;
        have_master = true;
        rx_len = (size_t)r;
        rx_at = 0u;
    }
}

int hal_xcp_send(const uint8_t *pkt, uint32_t len)
{
    if (pkt == NULL) {
        return HAL_ERR_NULL;
    }
    if (sock < 0 || !have_master) {
        return HAL_ERR_CHANNEL;
    }
    if (len == 0u || len > XCP_UDP_PACKET_MAX) {
        return HAL_ERR_RANGE;
    }
    uint8_t d[XCP_ETH_HEADER + XCP_UDP_PACKET_MAX];
    d[0] = (uint8_t)(len & 0xFFu);
    d[1] = (uint8_t)(len >> 8);
    d[2] = (uint8_t)(tx_counter & 0xFFu);
    d[3] = (uint8_t)(tx_counter >> 8);
    memcpy(&d[XCP_ETH_HEADER], pkt, len);
    const ssize_t w = sendto(sock, d, XCP_ETH_HEADER + len, 0, (const struct sockaddr *)&master, sizeof master);
    if (w < 0) {
        return (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS) ? HAL_ERR_BUSY : HAL_ERR_IO;
    }
    tx_counter++;
    return HAL_OK;
}

static int first_object(struct dl_phdr_info *info, size_t size, void *data)
{
    (void)size;
    *(uintptr_t *)data = (uintptr_t)info->dlpi_addr;
    return 1; /* the first object is the executable */
}

int hal_xcp_address(const void *p, uint32_t *addr)
{
    if (p == NULL || addr == NULL) {
        return HAL_ERR_NULL;
    }
    static bool have_bias;
    static uintptr_t bias;
    if (!have_bias) {
        (void)dl_iterate_phdr(first_object, &bias);
        have_bias = true;
    }
    const uintptr_t a = (uintptr_t)p - bias;
    if (a > UINT32_MAX) {
        return HAL_ERR_RANGE;
    }
    *addr = (uint32_t)a;
    return HAL_OK;
}
