/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#define _GNU_SOURCE /* ppoll */
#include "link_rt.h"

#include <errno.h>
#include <poll.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NS_PER_S 1000000000ull
#define NS_PER_US 1000ull

int link_timing_kind(const char *name)
{
    if (name == NULL) {
        return -1;
    }
    if (strcmp(name, "lockstep") == 0) {
        return LINK_TIMING_LOCKSTEP;
    }
    return strcmp(name, "realtime") == 0 ? LINK_TIMING_REALTIME : -1;
}

int link_rt_init(link_rt_t *rt, uint32_t tick_us)
{
    if (rt == NULL || tick_us == 0u) {
        return LINK_RT_ERR_PARAM;
    }
    *rt = (link_rt_t){.tick_ns = (uint64_t)tick_us * NS_PER_US};
    return LINK_RT_OK;
}

void link_rt_free(link_rt_t *rt)
{
    if (rt != NULL) {
        free(rt->latency_us);
        rt->latency_us = NULL;
        rt->n_latency = 0;
        rt->cap_latency = 0;
    }
}

uint64_t link_rt_now_ns(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * NS_PER_S + (uint64_t)ts.tv_nsec;
}

static struct timespec to_timespec(uint64_t ns)
{
    return (struct timespec){.tv_sec = (time_t)(ns / NS_PER_S), .tv_nsec = (long)(ns % NS_PER_S)};
}

uint64_t link_rt_begin_tick(link_rt_t *rt, uint64_t tick, uint64_t *until_ns)
{
    if (!rt->started) {
        rt->started = true;
        rt->t0_ns = link_rt_now_ns();
        rt->first_tick = tick;
        rt->next_tick = tick;
        rt->oldest_open = tick;
    }
    const uint64_t deadline = rt->t0_ns + (tick - rt->first_tick) * rt->tick_ns;
    const struct timespec ts = to_timespec(deadline);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
    while (rt->next_tick - rt->oldest_open >= LINK_RT_OPEN_TICKS) {
        rt->oldest_open++;
        rt->unanswered++;
    }
    const uint64_t now = link_rt_now_ns();
    rt->sent_ns[tick % LINK_RT_OPEN_TICKS] = now;
    rt->next_tick = tick + 1u;
    *until_ns = deadline + rt->tick_ns;
    return now;
}

static void store(link_rt_t *rt, uint32_t us)
{
    if (rt->n_latency == rt->cap_latency) {
        const size_t cap = rt->cap_latency == 0u ? 4096u : 2u * rt->cap_latency;
        uint32_t *p = realloc(rt->latency_us, cap * sizeof *p);
        if (p == NULL) {
            rt->nomem = true;
            return;
        }
        rt->latency_us = p;
        rt->cap_latency = cap;
    }
    rt->latency_us[rt->n_latency++] = us;
}

void link_rt_reply(link_rt_t *rt, int64_t tag, uint64_t now_ns)
{
    while (tag >= 0 && rt->oldest_open < rt->next_tick && rt->oldest_open <= (uint64_t)tag) {
        const uint64_t sent = rt->sent_ns[rt->oldest_open % LINK_RT_OPEN_TICKS];
        const uint64_t d_us = now_ns > sent ? (now_ns - sent) / NS_PER_US : 0u;
        store(rt, d_us > UINT32_MAX ? UINT32_MAX : (uint32_t)d_us);
        rt->oldest_open++;
    }
}

void link_rt_miss(link_rt_t *rt)
{
    rt->misses++;
}

bool link_rt_open(const link_rt_t *rt)
{
    return rt->started && rt->oldest_open < rt->next_tick;
}

int link_rt_wait_fd(int fd, uint64_t until_ns)
{
    for (;;) {
        const uint64_t now = link_rt_now_ns();
        if (now >= until_ns) {
            return 0;
        }
        const struct timespec left = to_timespec(until_ns - now);
        struct pollfd p = {.fd = fd, .events = POLLIN};
        const int rc = ppoll(&p, 1, &left, NULL);
        if (rc > 0) {
            return (p.revents & POLLIN) != 0 ? 1 : LINK_RT_ERR_IO;
        }
        if (rc < 0 && errno != EINTR) {
            return LINK_RT_ERR_IO;
        }
    }
}

static int cmp_u32(const void *a, const void *b)
{
    const uint32_t x = *(const uint32_t *)a;
    const uint32_t y = *(const uint32_t *)b;
    return (x > y) - (x < y);
}

/* Nearest rank of p_pct of n ticks, 1-based: ceil(p n / 100). */
static int64_t rank_value(const uint32_t *sorted, size_t answered, uint64_t n, unsigned p_pct)
{
    if (n == 0u) {
        return -1;
    }
    uint64_t r = (p_pct * n + 99u) / 100u;
    if (r == 0u) {
        r = 1u;
    }
    return r <= answered ? (int64_t)sorted[r - 1u] : -1;
}

int link_rt_stats(const link_rt_t *rt, link_rt_stats_t *s)
{
    *s = (link_rt_stats_t){.tick_us = (uint32_t)(rt->tick_ns / NS_PER_US), .p50_us = -1, .p99_us = -1,
                           .max_us = -1};
    const uint64_t ticks = rt->started ? rt->next_tick - rt->first_tick : 0u;
    s->ticks = ticks;
    for (size_t i = 0; i < rt->n_latency; i++) {
        const uint32_t bin = rt->latency_us[i] / LINK_RT_HIST_BIN_US;
        s->hist[bin < LINK_RT_HIST_BINS ? bin : LINK_RT_HIST_BINS - 1u]++;
    }
    s->answered = rt->n_latency;
    s->misses = rt->misses;
    s->unanswered = rt->unanswered + (rt->started ? rt->next_tick - rt->oldest_open : 0u);
    if (rt->n_latency == 0u) {
        return rt->nomem ? LINK_RT_ERR_NOMEM : LINK_RT_OK;
    }
    uint32_t *sorted = malloc(rt->n_latency * sizeof *sorted);
    if (sorted == NULL) {
        return LINK_RT_ERR_NOMEM;
    }
    memcpy(sorted, rt->latency_us, rt->n_latency * sizeof *sorted);
    qsort(sorted, rt->n_latency, sizeof *sorted, cmp_u32);
    s->p50_us = rank_value(sorted, rt->n_latency, ticks, 50u);
    s->p99_us = rank_value(sorted, rt->n_latency, ticks, 99u);
    s->max_us = rank_value(sorted, rt->n_latency, ticks, 100u);
    free(sorted);
    return rt->nomem ? LINK_RT_ERR_NOMEM : LINK_RT_OK;
}
