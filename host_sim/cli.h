/* SPDX-License-Identifier: MIT */
/*
 * Command-line helpers shared by the host programs (build/host/sil,
 * build/host/pil_record): strict number parsing for option values. Called
 * once per option at start-up.
 */
#ifndef CLI_H
#define CLI_H

#include <stdbool.h>

/* Parse all of s as a finite double into *out; false (and *out untouched)
 * for an empty string, trailing characters, overflow, inf or nan. */
bool cli_parse_double(const char *s, double *out);

/* Parse all of s as a whole decimal number in lo .. hi into *out; false
 * (and *out untouched) otherwise. */
bool cli_parse_long(const char *s, long lo, long hi, long *out);

#endif /* CLI_H */
