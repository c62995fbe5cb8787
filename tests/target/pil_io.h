/* SPDX-License-Identifier: MIT */
/*
 * Semihosting helpers shared by the qemu Cortex-M4 check images
 * (tests/target/pil_main.c, cmac_pil_main.c): a failure ends the run with
 * one line prefixed by the image's name (pil_io_name, defined by each
 * image), a hard fault is such a failure, whole-buffer reads and writes, a
 * free-running SysTick and the command line split into words.
 */
#ifndef PIL_IO_H
#define PIL_IO_H

#include <stdint.h>

/* The image's name, the prefix of its failure lines ("pil", "cmac-pil"). */
extern const char *const pil_io_name;

/* "<name>: what[: detail]" on the host's stderr and exit 1 (detail may be NULL). */
void pil_io_fail(const char *what, const char *detail) __attribute__((noreturn));

/* v in decimal on the host's console. */
void pil_io_put_u32(uint32_t v);

/* Exactly len bytes from / to the semihosting handle h, else pil_io_fail naming path. */
void pil_io_read_all(int32_t h, void *buf, uint32_t len, const char *path);
void pil_io_write_all(int32_t h, const void *buf, uint32_t len, const char *path);

/* SysTick counting down from 2^24 - 1 at the core clock, no interrupt. */
void pil_io_systick_free_run(void);

/* Split s in place at spaces into at most max words; returns their count. */
uint32_t pil_io_split_args(char *s, const char *argv[], uint32_t max);

#endif /* PIL_IO_H */
