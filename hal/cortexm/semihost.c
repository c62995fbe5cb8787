/* SPDX-License-Identifier: MIT */
#include "semihost.h"

#define SYS_OPEN 0x01u
#define SYS_CLOSE 0x02u
#define SYS_WRITE0 0x04u
#define SYS_WRITE 0x05u
#define SYS_READ 0x06u
#define SYS_GET_CMDLINE 0x15u
#define SYS_EXIT 0x18u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u /* exit status 0 */
#define ADP_STOPPED_RUNTIME_ERROR 0x20023u    /* exit status 1 */

static int32_t call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return (int32_t)r0;
}

int semihost_cmdline(char *buf, uint32_t len)
{
    uint32_t block[2] = {(uint32_t)(uintptr_t)buf, len};
    if (len == 0u || call(SYS_GET_CMDLINE, block) != 0 || block[1] >= len) {
        return SEMIHOST_ERR_ARGS;
    }
    buf[block[1]] = '\0';
    return SEMIHOST_OK;
}

int32_t semihost_open(const char *path, uint32_t mode)
{
    uint32_t n = 0u;
    while (path[n] != '\0') {
        n++;
    }
    const uint32_t block[3] = {(uint32_t)(uintptr_t)path, mode, n};
    const int32_t h = call(SYS_OPEN, block);
    return h < 0 ? SEMIHOST_ERR_IO : h;
}

int32_t semihost_read(int32_t handle, void *buf, uint32_t len)
{
    const uint32_t block[3] = {(uint32_t)handle, (uint32_t)(uintptr_t)buf, len};
    const int32_t not_read = call(SYS_READ, block);
    if (not_read < 0 || (uint32_t)not_read > len) {
        return SEMIHOST_ERR_IO;
    }
    return (int32_t)(len - (uint32_t)not_read);
}

int semihost_write(int32_t handle, const void *buf, uint32_t len)
{
    const uint32_t block[3] = {(uint32_t)handle, (uint32_t)(uintptr_t)buf, len};
    return call(SYS_WRITE, block) == 0 ? SEMIHOST_OK : SEMIHOST_ERR_IO;
}

void semihost_close(int32_t handle)
{
    const uint32_t block[1] = {(uint32_t)handle};
    (void)call(SYS_CLOSE, block);
}

void semihost_puts(const char *s)
{
    (void)call(SYS_WRITE0, s);
}

void semihost_exit(bool ok)
{
    /* AArch32 SYS_EXIT takes the reason code itself in r1, not a block. */
    (void)call(SYS_EXIT, (const void *)(uintptr_t)(ok ? ADP_STOPPED_APPLICATION_EXIT : ADP_STOPPED_RUNTIME_ERROR));
    for (;;) {
        __asm__ volatile("" ::: "memory");
    }
}
