/* SPDX-License-Identifier: MIT */
/*
 * Command-line helpers shared by the host programs (build/host/sil,
 * build/host/pil_record, build/host/cmac_tool, the key files): strict parsing of
 * option values, numbers and hex. Called
 * once per option at start-up.
 */
#ifndef CLI_H
#define CLI_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Parse all of s as a finite double into *out; false (and *out untouched)
 * for an empty string, trailing characters, overflow, inf or nan. */
bool cli_parse_double(const char *s, double *out);

/* Parse all of s, an even number of hex digits (either case), into at most
 * max bytes of out; the byte count, or -1 (odd length, too long, not hex). */
long cli_parse_hex(const char *s, uint8_t *out, size_t max);

/* Parse all of s as a whole decimal number in lo .. hi into *out; false
 * (and *out untouched) otherwise. */
bool cli_parse_long(const char *s, long lo, long hi, long *out);

#endif /* CLI_H */
