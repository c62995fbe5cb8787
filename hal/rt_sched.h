/* SPDX-License-Identifier: MIT */
/*
 * Real-time scheduling of a host process (implemented in hal/linux/rt_sched.c):
 * what a real-time loop asks of Linux before it starts, memory locked
 * (mlockall, so no page fault stalls a period), SCHED_FIFO at a priority
 * and, optionally, one CPU. Each part the system refuses (no privilege,
 * RLIMIT_RTPRIO, a CPU not in the set) is left out, named in one line, and
 * the process runs on without it. Shared by the ECU process
 * (host_sim/ecu/brake_ecu_main.c) and the plant side (host_sim/sil_main.c).
 */
#ifndef RT_SCHED_H
#define RT_SCHED_H

#include <stddef.h>

#define RT_SCHED_PRIO_MIN 1
#define RT_SCHED_PRIO_MAX 99
#define RT_SCHED_PRIO_DEFAULT 80 /* above the kernel's threaded IRQs (50), below its watchdogs (99) */
#define RT_SCHED_NO_CPU (-1)
#define RT_SCHED_CPU_MAX 1023 /* the highest CPU number an option accepts (glibc's CPU_SETSIZE is 1024) */

#define RT_SCHED_LOCKED (1u << 0) /* mlockall(MCL_CURRENT | MCL_FUTURE) granted */
#define RT_SCHED_FIFO (1u << 1)   /* SCHED_FIFO at the asked priority granted */
#define RT_SCHED_CPU (1u << 2)    /* affinity to the asked CPU granted */

/* Asks for what priority (RT_SCHED_PRIO_MIN .. RT_SCHED_PRIO_MAX; 0: no
 * SCHED_FIFO and no memory locking) and cpu (>= 0; RT_SCHED_NO_CPU: any)
 * name, for the calling process. Returns the RT_SCHED_* bits granted; when a
 * part asked for is refused, msg (msg_len bytes, always terminated) names
 * each refused part and why, else it is empty. */
unsigned rt_sched_setup(int priority, int cpu, char *msg, size_t msg_len);

#endif /* RT_SCHED_H */
