/* SPDX-License-Identifier: MIT */
#define _DEFAULT_SOURCE
#include "host_random.h"

#include <sys/random.h>
#include <sys/types.h>

int host_random_fill(uint8_t *out, size_t n)
{
    if (out == NULL) {
        return HOST_RANDOM_ERR;
    }
    size_t got = 0u;
    while (got < n) {
        const ssize_t r = getrandom(&out[got], n - got, 0);
        if (r <= 0) {
            return HOST_RANDOM_ERR;
        }
        got += (size_t)r;
    }
    return HOST_RANDOM_OK;
}
