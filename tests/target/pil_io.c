/* SPDX-License-Identifier: MIT */
#include "pil_io.h"

#include <stddef.h>

#include "cortexm_regs.h"
#include "semihost.h"
#include "startup.h"

void pil_io_fail(const char *what, const char *detail)
{
    semihost_puts(pil_io_name);
    semihost_puts(": ");
    semihost_puts(what);
    if (detail != NULL) {
        semihost_puts(": ");
        semihost_puts(detail);
    }
    semihost_puts("\n");
    semihost_exit(false);
}

void startup_isr_hard_fault(void)
{
    pil_io_fail("hard fault", NULL);
}

void pil_io_put_u32(uint32_t v)
{
    char buf[11];
    uint32_t i = sizeof buf - 1u;
    buf[i] = '\0';
    do {
        i--;
        buf[i] = (char)('0' + (char)(v % 10u));
        v /= 10u;
    } while (v != 0u && i > 0u);
    semihost_puts(&buf[i]);
}

void pil_io_read_all(int32_t h, void *buf, uint32_t len, const char *path)
{
    if (semihost_read(h, buf, len) != (int32_t)len) {
        pil_io_fail("short read", path);
    }
}

void pil_io_write_all(int32_t h, const void *buf, uint32_t len, const char *path)
{
    if (semihost_write(h, buf, len) != SEMIHOST_OK) {
        pil_io_fail("write failed", path);
    }
}

void pil_io_systick_free_run(void)
{
    CM_SYST_RVR = CM_SYST_MAX;
    CM_SYST_CVR = 0u;
    CM_SYST_CSR = CM_SYST_CSR_ENABLE | CM_SYST_CSR_CLKSOURCE; /* no interrupt: it only counts */
}

uint32_t pil_io_split_args(char *s, const char *argv[], uint32_t max)
{
    uint32_t n = 0u;
    while (*s != '\0' && n < max) {
        while (*s == ' ') {
            *s = '\0';
            s++;
        }
        if (*s == '\0') {
            break;
        }
        argv[n] = s;
        n++;
        while (*s != '\0' && *s != ' ') {
            s++;
        }
    }
    return n;
}
