/* SPDX-License-Identifier: MIT */
/*
 * Real-time timing of the plant side of the cross-process links (sil --link
 * lcm|vcan --timing realtime): tick k's deadline is t0 + k x tick_us on
 * CLOCK_MONOTONIC (t0: the first tick), the plant sleeps to it with
 * clock_nanosleep(TIMER_ABSTIME), sends tick k's frames and waits for the
 * ECU's reply at most until tick k+1's deadline. A reply tagged with plant
 * tick T answers every tick <= T still open; its latency is the time from
 * sending that tick's frames to receiving the complete reply. A tick not
 * answered by its next deadline is a deadline miss. Called by the links once
 * per tick and per received reply; host only (heap for the latency record).
 */
#ifndef LINK_RT_H
#define LINK_RT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define LINK_RT_OK 0
#define LINK_RT_ERR_PARAM (-2)
#define LINK_RT_ERR_NOMEM (-3)
#define LINK_RT_ERR_IO (-4)

#define LINK_TIMING_LOCKSTEP 0
#define LINK_TIMING_REALTIME 1
#define LINK_TIMING_NAMES "lockstep, realtime"

/* Open ticks kept for a late reply: an answer later than this many ticks
 * (320 ms at 5 ms) leaves the tick unanswered (counted, latency unknown). */
#define LINK_RT_OPEN_TICKS 64u

typedef struct {
    uint64_t tick_ns;               /* control period */
    uint64_t t0_ns;                 /* deadline of the first tick (monotonic): when it began */
    uint64_t first_tick;
    bool started;
    uint64_t next_tick;             /* ticks begun so far */
    uint64_t oldest_open;           /* oldest tick without an answer */
    uint64_t sent_ns[LINK_RT_OPEN_TICKS]; /* send time of open tick k at k % LINK_RT_OPEN_TICKS */
    uint32_t *latency_us;           /* one per answered tick, in answer order */
    size_t n_latency;
    size_t cap_latency;
    uint64_t misses;                /* ticks not answered by their next deadline */
    uint64_t unanswered;            /* ticks never answered (aged out of the open window) */
    bool nomem;                     /* a latency could not be stored */
} link_rt_t;

#define LINK_RT_HIST_BIN_US 250u
#define LINK_RT_HIST_BINS 41u      /* 0 .. 10 ms in 250 us bins, then 10 ms and more */

typedef struct {
    uint32_t tick_us;
    uint64_t ticks;                 /* ticks begun */
    uint64_t answered;
    uint64_t misses;
    uint64_t unanswered;            /* aged out, plus ticks still open at the end */
    /* Nearest-rank percentiles over every tick begun, an unanswered tick
     * counting as infinitely late; -1 when the rank falls on one (or no tick). */
    int64_t p50_us;
    int64_t p99_us;
    int64_t max_us;
    /* Answered ticks by latency: hist[i] those in [i, i + 1) x
     * LINK_RT_HIST_BIN_US, the last bin everything from
     * (LINK_RT_HIST_BINS - 1) x LINK_RT_HIST_BIN_US on. */
    uint64_t hist[LINK_RT_HIST_BINS];
} link_rt_stats_t;

/* LINK_TIMING_* of a name, or -1 (NULL too). */
int link_timing_kind(const char *name);

/* Reset rt for a tick_us (> 0) period. LINK_RT_OK or LINK_RT_ERR_PARAM. */
int link_rt_init(link_rt_t *rt, uint32_t tick_us);

/* Release the latency record. Safe to call twice. */
void link_rt_free(link_rt_t *rt);

/* CLOCK_MONOTONIC in ns. */
uint64_t link_rt_now_ns(void);

/* Start tick (the next one, 0, 1, ...): sleep until its deadline (t0 = now
 * for tick 0), age out open ticks beyond LINK_RT_OPEN_TICKS and note the
 * send time (returned). *until_ns gets the next tick's deadline: the latest
 * time to wait for this tick's reply. */
uint64_t link_rt_begin_tick(link_rt_t *rt, uint64_t tick, uint64_t *until_ns);

/* A complete reply covering every tick <= tag arrived at now_ns: records the
 * latency of each such open tick (tag < 0: covers none). */
void link_rt_reply(link_rt_t *rt, int64_t tag, uint64_t now_ns);

/* The current tick was not answered by until_ns. */
void link_rt_miss(link_rt_t *rt);

/* True while a begun tick has no answer yet. */
bool link_rt_open(const link_rt_t *rt);

/* How long a link waits at the end of a run for the replies of ticks still
 * open (a miss at the last tick), so that they get a latency too. */
#define LINK_RT_FINISH_MS 200

/* Wait until fd is readable or until_ns (monotonic) passes. Returns 1
 * (readable), 0 (deadline passed) or LINK_RT_ERR_IO. EINTR counts as 0 if
 * the deadline passed, else the wait goes on. */
int link_rt_wait_fd(int fd, uint64_t until_ns);

/* Figures of the run so far (sorts a copy of the record). LINK_RT_OK, or
 * LINK_RT_ERR_NOMEM (for the copy, or a latency lost during the run). */
int link_rt_stats(const link_rt_t *rt, link_rt_stats_t *s);

#endif /* LINK_RT_H */
