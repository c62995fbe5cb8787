/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "sil_lib.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sil_cli.h"

#ifndef BRAKESIM_VERSION
#define BRAKESIM_VERSION "unknown"
#endif

int brakesim_api_version(void)
{
    return BRAKESIM_API_VERSION;
}

const char *brakesim_version(void)
{
    return BRAKESIM_VERSION;
}

typedef struct {
    FILE *f;
    char *buf;
    size_t len;
} mem_t;

static int mem_open(mem_t *m)
{
    m->buf = NULL;
    m->len = 0;
    m->f = open_memstream(&m->buf, &m->len);
    return m->f != NULL ? 0 : -1;
}

/* Close the stream; its text (NUL-terminated) stays in m->buf. */
static void mem_close(mem_t *m)
{
    if (m->f != NULL) {
        (void)fclose(m->f);
        m->f = NULL;
    }
}

int brakesim_run(int argc, char **argv, int want_trace, brakesim_result_t *r)
{
    memset(r, 0, sizeof *r);
    mem_t summary = {0};
    mem_t trace = {0};
    mem_t out = {0};
    mem_t diag = {0};
    if (mem_open(&summary) != 0 || mem_open(&out) != 0 || mem_open(&diag) != 0 ||
        (want_trace != 0 && mem_open(&trace) != 0)) {
        mem_close(&summary);
        mem_close(&out);
        mem_close(&diag);
        mem_close(&trace);
        free(summary.buf);
        free(out.buf);
        free(diag.buf);
        free(trace.buf);
        snprintf(r->err, sizeof r->err, "sil: out of memory for the run's output");
        r->status = 2;
        return r->status;
    }
    sil_cli_io_t io = {
        .out = out.f,
        .diag = diag.f,
        .err = r->err,
        .err_len = sizeof r->err,
        .summary = summary.f,
        .trace = trace.f,
        .progress = false,
        .calib_crc32 = &r->calib_crc32,
    };
    r->status = sil_cli_run(argc, argv, &io);
    mem_close(&summary);
    mem_close(&out);
    mem_close(&diag);
    mem_close(&trace);
    r->out = out.buf;
    r->diag = diag.buf;
    if (r->status == 0) {
        r->summary = summary.buf;
        r->summary_len = summary.len;
        r->trace = trace.buf;
        r->trace_len = trace.len;
    } else {
        free(summary.buf);
        free(trace.buf);
        r->calib_crc32 = 0;
    }
    return r->status;
}

void brakesim_result_free(brakesim_result_t *r)
{
    if (r == NULL) {
        return;
    }
    free(r->summary);
    free(r->trace);
    free(r->out);
    free(r->diag);
    r->summary = NULL;
    r->trace = NULL;
    r->out = NULL;
    r->diag = NULL;
}
