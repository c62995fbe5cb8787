/* SPDX-License-Identifier: MIT */
/*
 * Random bytes on a Linux host (the kernel's getrandom): the nonces of the
 * freshness synchronisation, for the ECU process's hal_random_fill and the
 * plant side of the SIL's links alike.
 */
#ifndef HOST_RANDOM_H
#define HOST_RANDOM_H

#include <stddef.h>
#include <stdint.h>

#define HOST_RANDOM_OK 0
#define HOST_RANDOM_ERR (-1)

/* n random bytes into out. HOST_RANDOM_OK, or HOST_RANDOM_ERR (out NULL, or
 * the kernel gave none). */
int host_random_fill(uint8_t *out, size_t n);

#endif /* HOST_RANDOM_H */
