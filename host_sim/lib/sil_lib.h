/* SPDX-License-Identifier: MIT */
/*
 * build/host/libbrakesim.so: the sil command line (sil_cli.h) in a shared
 * library, for tools/brakesim/sim.py (ctypes) and the sweeps' Dask workers,
 * which run many cases in one process. Same options, checks, error lines and
 * summary bytes as build/host/sil. One call at a time per process (the
 * Python side holds a lock); nothing carries over from one call to the next.
 */
#ifndef SIL_LIB_H
#define SIL_LIB_H

#include <stddef.h>
#include <stdint.h>

#define BRAKESIM_API_VERSION 1

typedef struct {
    int status;            /* the CLI's exit status: 0, or 2 with err set */
    char *summary;         /* the summary JSON (what --summary-json writes), NUL-terminated; NULL on error */
    size_t summary_len;
    char *trace;           /* the trace CSV (what --trace-csv writes) when asked for; else NULL */
    size_t trace_len;
    char *out;             /* the lines the CLI prints on stdout */
    char *diag;            /* the warnings the CLI prints on stderr ("sil: warning: ...") */
    uint32_t calib_crc32;  /* the calibration the run used (after --strategy etc.), its CRC-32 */
    char err[1024];        /* the CLI's error line ("sil: ..."), "" when status is 0 */
} brakesim_result_t;

/* BRAKESIM_API_VERSION, so a caller can refuse a library it does not know. */
int brakesim_api_version(void);

/* The software version the library was built from (git describe). */
const char *brakesim_version(void);

/* Run `sil argv[1] ..`: argv[0] is the program's path (the --link ECU
 * default is looked up beside it). want_trace: return the trace CSV in
 * r->trace when argv has no --trace-csv. Returns r->status. Release r's
 * buffers with brakesim_result_free. */
int brakesim_run(int argc, char **argv, int want_trace, brakesim_result_t *r);

void brakesim_result_free(brakesim_result_t *r);

#endif /* SIL_LIB_H */
