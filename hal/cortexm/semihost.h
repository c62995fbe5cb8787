/* SPDX-License-Identifier: MIT */
/*
 * Arm semihosting calls (BKPT 0xAB on M-profile, operation in r0, argument
 * block in r1) for the qemu PIL image: command line, file open/read/write/
 * close, console text and exit. The debugger or qemu
 * (-semihosting-config enable=on,target=native) performs them on the host.
 * Block transfers only: each call costs a trap into the emulator.
 */
#ifndef SEMIHOST_H
#define SEMIHOST_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define SEMIHOST_OK 0
#define SEMIHOST_ERR_IO (-1)   /* host refused or transferred fewer bytes */
#define SEMIHOST_ERR_ARGS (-2) /* command line missing or too long */

#define SEMIHOST_MODE_RB 1u /* fopen "rb" */
#define SEMIHOST_MODE_WB 5u /* fopen "wb" */

/* Copy the command line (qemu: the arg= items joined by spaces) into buf,
 * NUL terminated. Returns SEMIHOST_OK or SEMIHOST_ERR_ARGS. */
int semihost_cmdline(char *buf, uint32_t len);

/* Open path in mode SEMIHOST_MODE_*; returns a handle >= 0 or SEMIHOST_ERR_IO. */
int32_t semihost_open(const char *path, uint32_t mode);

/* Read up to len bytes; returns the number read (0 at end of file) or SEMIHOST_ERR_IO. */
int32_t semihost_read(int32_t handle, void *buf, uint32_t len);

/* Write all len bytes; returns SEMIHOST_OK or SEMIHOST_ERR_IO. */
int semihost_write(int32_t handle, const void *buf, uint32_t len);

void semihost_close(int32_t handle);

/* Print a NUL-terminated string on the host console. */
void semihost_puts(const char *s);

/* End the emulation: exit status 0 when ok, 1 otherwise. Does not return. */
void semihost_exit(bool ok) __attribute__((noreturn));

#endif /* SEMIHOST_H */
