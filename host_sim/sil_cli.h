/* SPDX-License-Identifier: MIT */
/*
 * The sil command line as a function: build/host/sil's main() and the shared
 * library (sil_lib.h) both call sil_cli_run, so options, checks, error
 * messages and output bytes are the same code. One run per call; the calls
 * of one process do not share state (the statics are reset on every call).
 * Not reentrant: one call at a time per process.
 */
#ifndef SIL_CLI_H
#define SIL_CLI_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

typedef struct {
    FILE *out;      /* the results' lines (the CLI: stdout); NULL: dropped */
    FILE *diag;     /* warnings (the CLI: stderr); NULL: dropped */
    char *err;      /* the error line `sil: ...` without newline; NULL: to stderr with one */
    size_t err_len;
    FILE *summary;  /* also write the summary JSON here, the same bytes as --summary-json; NULL: none */
    FILE *trace;    /* write the trace CSV here when there is no --trace-csv; NULL: none */
    bool progress;  /* the progress line on stderr when it is a terminal */
    uint32_t *calib_crc32; /* out: the CRC-32 of the calibration the run used; NULL: not asked */
} sil_cli_io_t;

/* Run `sil argv[1] .. argv[argc-1]`; returns the CLI's exit status (0, or 2
 * with the error line in io->err or on stderr). */
int sil_cli_run(int argc, char **argv, const sil_cli_io_t *io);

#endif /* SIL_CLI_H */
