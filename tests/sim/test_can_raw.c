/* SPDX-License-Identifier: MIT */
/*
 * hal/linux/can_raw.c's send never blocks for long: on a descriptor whose
 * queue stays full (here one end of a datagram socket pair nobody reads, so
 * no CAN interface is needed) it waits at most CAN_RAW_SEND_WAIT_MS, drops
 * the frame and counts it; a signal ends the wait at once.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <signal.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "can_raw.h"
#include "unity.h"

static int sv[2] = {-1, -1};

void setUp(void)
{
    TEST_ASSERT_EQUAL_INT(0, socketpair(AF_UNIX, SOCK_DGRAM, 0, sv));
}

void tearDown(void)
{
    (void)close(sv[0]);
    (void)close(sv[1]);
}

static double now_ms(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1000.0 + (double)ts.tv_nsec / 1e6;
}

/* Send until the pair's queue is full (the first refused send). */
static int fill(uint32_t *sent)
{
    const hal_can_frame_t f = {.id = 0x123u, .dlc = 8u};
    for (*sent = 0u; *sent < 100000u; (*sent)++) {
        const int rc = can_raw_send(sv[0], &f);
        if (rc != HAL_OK) {
            return rc;
        }
    }
    return HAL_OK;
}

static void test_can_raw_send_queue_stays_full_dropped_counted_within_bound(void)
{
    can_raw_counters_t c0;
    can_raw_counters(&c0);
    uint32_t sent = 0u;
    const double t0 = now_ms();
    TEST_ASSERT_EQUAL_INT(HAL_ERR_BUSY, fill(&sent));
    const double waited = now_ms() - t0;
    TEST_ASSERT_TRUE(sent > 0u);
    can_raw_counters_t c1;
    can_raw_counters(&c1);
    TEST_ASSERT_EQUAL_UINT32(c0.tx_dropped + 1u, c1.tx_dropped);
    /* the refused frame waited its bound, not more (1 s: far above any
     * scheduling delay, far below "forever") */
    TEST_ASSERT_TRUE(waited >= (double)CAN_RAW_SEND_WAIT_MS - 1.0);
    TEST_ASSERT_TRUE(waited < 1000.0);
}

static void test_can_raw_send_room_again_sends_ok(void)
{
    uint32_t sent = 0u;
    TEST_ASSERT_EQUAL_INT(HAL_ERR_BUSY, fill(&sent));
    char buf[64];
    TEST_ASSERT_TRUE(read(sv[1], buf, sizeof buf) > 0); /* one frame taken: room for one */
    const hal_can_frame_t f = {.id = 0x124u, .dlc = 1u};
    TEST_ASSERT_EQUAL_INT(HAL_OK, can_raw_send(sv[0], &f));
}

static void on_alarm(int sig)
{
    (void)sig;
}

static void test_can_raw_send_signal_during_wait_returns_at_once(void)
{
    uint32_t sent = 0u;
    TEST_ASSERT_EQUAL_INT(HAL_ERR_BUSY, fill(&sent));
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_alarm; /* no SA_RESTART: the wait sees EINTR, as with SIGTERM */
    TEST_ASSERT_EQUAL_INT(0, sigaction(SIGALRM, &sa, NULL));
    /* a signal 1 ms into a wait that would last CAN_RAW_SEND_WAIT_MS */
    timer_t tid;
    struct sigevent sev;
    memset(&sev, 0, sizeof sev);
    sev.sigev_notify = SIGEV_SIGNAL;
    sev.sigev_signo = SIGALRM;
    TEST_ASSERT_EQUAL_INT(0, timer_create(CLOCK_MONOTONIC, &sev, &tid));
    const struct itimerspec its = {.it_value = {.tv_sec = 0, .tv_nsec = 1000000}};
    const hal_can_frame_t f = {.id = 0x125u, .dlc = 8u};
    can_raw_counters_t c0;
    can_raw_counters(&c0);
    const double t0 = now_ms();
    TEST_ASSERT_EQUAL_INT(0, timer_settime(tid, 0, &its, NULL));
    TEST_ASSERT_EQUAL_INT(HAL_ERR_BUSY, can_raw_send(sv[0], &f));
    const double waited = now_ms() - t0;
    (void)timer_delete(tid);
    can_raw_counters_t c1;
    can_raw_counters(&c1);
    TEST_ASSERT_EQUAL_UINT32(c0.tx_dropped + 1u, c1.tx_dropped);
    /* back at the signal, not at the bound (6 ms of slack for a loaded machine) */
    TEST_ASSERT_TRUE(waited >= 0.9);
    TEST_ASSERT_TRUE(waited < (double)CAN_RAW_SEND_WAIT_MS - 3.0);
}

static void test_can_raw_send_null_or_dead_descriptor_errors(void)
{
    TEST_ASSERT_EQUAL_INT(HAL_ERR_NULL, can_raw_send(sv[0], NULL));
    const hal_can_frame_t f = {.id = 0x126u, .dlc = 8u};
    TEST_ASSERT_EQUAL_INT(HAL_ERR_IO, can_raw_send(-1, &f));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_can_raw_send_queue_stays_full_dropped_counted_within_bound);
    RUN_TEST(test_can_raw_send_room_again_sends_ok);
    RUN_TEST(test_can_raw_send_signal_during_wait_returns_at_once);
    RUN_TEST(test_can_raw_send_null_or_dead_descriptor_errors);
    return UNITY_END();
}
