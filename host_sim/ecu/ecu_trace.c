/* SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include "ecu_trace.h"

#include "outfile.h"

#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#define WRITER_IDLE_NS 2000000L  /* the writer looks for rows every 2 ms when the ring is empty */
#define PRODUCER_WAIT_NS 100000L /* lockstep, ring full: the loop looks again after 0.1 ms */

static ecu_trace_row_t ring[ECU_TRACE_RING_ROWS];
static atomic_size_t head; /* rows pushed (written by the loop only) */
static atomic_size_t tail; /* rows written out (written by the writer only) */
static atomic_bool stopping;
static atomic_ullong dropped;
static bool is_open;
static bool wait_full;
static FILE *file;      /* out.f while open */
static outfile_t out;   /* a file: FILE.tmp renamed; a device, FIFO or symlink target in place (outfile.h) */
static bool write_failed;
static pthread_t writer;
static char final_path[ECU_TRACE_PATH_LEN];
static char tmp_path[ECU_TRACE_PATH_LEN + 8];

static void nap(long ns)
{
    const struct timespec ts = {.tv_sec = 0, .tv_nsec = ns};
    (void)nanosleep(&ts, NULL);
}

static void write_row(const ecu_trace_row_t *r)
{
    const int n = fprintf(file, "%lu,%lld,%u,%u,%u,%u,%u,%u,%u,%u,%u,%d,%d,%d,%d,%d,%d,%d,%d,%d,%u,%u\n",
                          (unsigned long)r->ecu_time_us, (long long)r->plant_tick, (unsigned)r->plant_ticks_new,
                          (unsigned)r->rx_frames, (unsigned)r->timeout_mask, (unsigned)r->crc_errors,
                          (unsigned)r->counter_errors, (unsigned)r->dlc_errors, (unsigned)r->timeouts,
                          (unsigned)r->unknown_ids, (unsigned)r->mode, (int)r->force_N[0], (int)r->force_N[1],
                          (int)r->force_N[2], (int)r->force_N[3], (int)r->force_N[4], (int)r->motor_torque_mNm[0],
                          (int)r->motor_torque_mNm[1], (int)r->hyd_pressure_kPa[0], (int)r->hyd_pressure_kPa[1],
                          (unsigned)r->hyd_push_through, (unsigned)r->rx_ok_mask);
    if (n < 0) {
        write_failed = true;
    }
}

static void *writer_main(void *arg)
{
    (void)arg;
    for (;;) {
        const size_t h = atomic_load_explicit(&head, memory_order_acquire);
        size_t t = atomic_load_explicit(&tail, memory_order_relaxed);
        if (t == h) {
            if (atomic_load_explicit(&stopping, memory_order_acquire) &&
                atomic_load_explicit(&head, memory_order_acquire) == t) {
                break;
            }
            /* Rows written so far are in the file while the ECU waits. */
            if (fflush(file) != 0) {
                write_failed = true;
            }
            nap(WRITER_IDLE_NS);
            continue;
        }
        while (t != h) {
            write_row(&ring[t % ECU_TRACE_RING_ROWS]);
            t++;
            atomic_store_explicit(&tail, t, memory_order_release);
        }
    }
    return NULL;
}

int ecu_trace_open(const char *path, bool wait_when_full, char *err, size_t err_len)
{
    if (strlen(path) >= sizeof final_path) {
        snprintf(err, err_len, "--trace-csv: path too long");
        return ECU_TRACE_ERR_OPEN;
    }
    snprintf(final_path, sizeof final_path, "%s", path);
    char why[ECU_TRACE_PATH_LEN + 64];
    if (outfile_open(&out, path, why, sizeof why) != OUTFILE_OK) {
        snprintf(err, err_len, "--trace-csv: %.900s", why);
        return ECU_TRACE_ERR_OPEN;
    }
    file = out.f;
    snprintf(tmp_path, sizeof tmp_path, "%s", out.kind == OUTFILE_KIND_ATOMIC ? out.tmp : out.path);
    fputs(ECU_TRACE_HEADER "\n", file);
    atomic_store(&head, 0u);
    atomic_store(&tail, 0u);
    atomic_store(&stopping, false);
    atomic_store(&dropped, 0u);
    write_failed = false;
    wait_full = wait_when_full;
    /* The writer never competes with the loop: normal scheduling, whatever
     * the loop asked for (threads inherit it otherwise). */
    pthread_attr_t attr;
    struct sched_param sp = {.sched_priority = 0};
    int rc = pthread_attr_init(&attr);
    if (rc == 0) {
        (void)pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
        (void)pthread_attr_setschedpolicy(&attr, SCHED_OTHER);
        (void)pthread_attr_setschedparam(&attr, &sp);
        rc = pthread_create(&writer, &attr, writer_main, NULL);
        (void)pthread_attr_destroy(&attr);
    }
    if (rc != 0) {
        outfile_abort(&out);
        file = NULL;
        snprintf(err, err_len, "--trace-csv: cannot start the trace writer (%s)", strerror(rc));
        return ECU_TRACE_ERR_OPEN;
    }
    is_open = true;
    return ECU_TRACE_OK;
}

void ecu_trace_push(const ecu_trace_row_t *row)
{
    if (!is_open) {
        return;
    }
    const size_t h = atomic_load_explicit(&head, memory_order_relaxed);
    while (h - atomic_load_explicit(&tail, memory_order_acquire) >= ECU_TRACE_RING_ROWS) {
        if (!wait_full) {
            atomic_fetch_add_explicit(&dropped, 1u, memory_order_relaxed);
            return;
        }
        nap(PRODUCER_WAIT_NS);
    }
    ring[h % ECU_TRACE_RING_ROWS] = *row;
    atomic_store_explicit(&head, h + 1u, memory_order_release);
}

uint64_t ecu_trace_dropped(void)
{
    return atomic_load(&dropped);
}

int ecu_trace_close(char *err, size_t err_len)
{
    if (!is_open) {
        return ECU_TRACE_OK;
    }
    is_open = false;
    atomic_store_explicit(&stopping, true, memory_order_release);
    (void)pthread_join(writer, NULL);
    file = NULL;
    const unsigned long long lost = atomic_load(&dropped);
    if (write_failed || ferror(out.f) != 0 || lost > 0u) {
        /* Not put in place; a file's rows so far stay in FILE.tmp for the dropped case. */
        const bool closed = fflush(out.f) == 0 && (out.kind == OUTFILE_KIND_STDOUT || fclose(out.f) == 0);
        outfile_unregister_tmp(out.slot);
        out.f = NULL;
        if (write_failed || !closed || lost == 0u) {
            snprintf(err, err_len, "--trace-csv: %.900s: cannot write", final_path);
            return ECU_TRACE_ERR_WRITE;
        }
        snprintf(err, err_len,
                 "--trace-csv: %llu rows dropped (the trace writer fell behind); the rows kept are in %.900s",
                 lost, tmp_path);
        return ECU_TRACE_ERR_DROPPED;
    }
    char why[ECU_TRACE_PATH_LEN + 64];
    if (outfile_commit(&out, why, sizeof why) != OUTFILE_OK) {
        snprintf(err, err_len, "--trace-csv: %.900s", why);
        return ECU_TRACE_ERR_WRITE;
    }
    return ECU_TRACE_OK;
}
