/* SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include "rt_sched.h"

#include <errno.h>
#include <sched.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>

static void append(char *msg, size_t msg_len, const char *part, int err)
{
    const size_t used = strlen(msg);
    if (used + 1u >= msg_len) {
        return;
    }
    (void)snprintf(msg + used, msg_len - used, "%s%s (%s)", used == 0u ? "" : "; ", part, strerror(err));
}

unsigned rt_sched_setup(int priority, int cpu, char *msg, size_t msg_len)
{
    unsigned granted = 0u;
    if (msg == NULL || msg_len == 0u) {
        return 0u;
    }
    msg[0] = '\0';
    if (priority >= RT_SCHED_PRIO_MIN && priority <= RT_SCHED_PRIO_MAX) {
        if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
            granted |= RT_SCHED_LOCKED;
        } else {
            append(msg, msg_len, "memory not locked: mlockall", errno);
        }
        const struct sched_param sp = {.sched_priority = priority};
        if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
            granted |= RT_SCHED_FIFO;
        } else {
            append(msg, msg_len, "no SCHED_FIFO: sched_setscheduler", errno);
        }
    }
    if (cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        if (cpu < CPU_SETSIZE) {
            CPU_SET((size_t)cpu, &set);
        }
        if (cpu < CPU_SETSIZE && sched_setaffinity(0, sizeof set, &set) == 0) {
            granted |= RT_SCHED_CPU;
        } else {
            append(msg, msg_len, "no CPU affinity: sched_setaffinity", cpu < CPU_SETSIZE ? errno : EINVAL);
        }
    }
    return granted;
}
