/* SPDX-License-Identifier: MIT */
/*
 * The ECU as a child process of the SIL, shared by the cross-process links
 * (host_sim/lcm/link_lcm.c, host_sim/vcan/link_vcan.c): start
 * build/host/brake_ecu with the link's own arguments plus the run's, tell
 * whether it still runs, and stop it at the end of a run. Called from the
 * links' open/step/close, never per substep.
 */
#ifndef ECU_PROC_H
#define ECU_PROC_H

#include <stdbool.h>
#include <stddef.h>
#include <sys/types.h>

#define ECU_PROC_OK 0
#define ECU_PROC_ERR_EXEC (-1)  /* not an executable */
#define ECU_PROC_ERR_START (-2) /* fork failed, or too many arguments */

#define ECU_PROC_MAX_ARGS 32    /* arguments after the program path, link's and run's together */
#define ECU_PROC_STOP_POLLS 20  /* ecu_proc_stop waits this many polls ... */
#define ECU_PROC_STOP_POLL_MS 100 /* ... of this length before SIGKILL */

typedef struct {
    pid_t pid;
    bool done;   /* exited and reaped */
    int status;  /* exit status once done, -1 if killed by a signal */
} ecu_proc_t;

/* ECU_PROC_OK if ecu_path is executable, else ECU_PROC_ERR_EXEC with a
 * one-line reason naming --ecu in err. */
int ecu_proc_check(const char *ecu_path, char *err, size_t err_len);

/* Start ecu_path with link_args then extra_args (both NULL-terminated; either
 * may be NULL). Returns ECU_PROC_OK, ECU_PROC_ERR_EXEC or ECU_PROC_ERR_START
 * with a one-line reason in err. */
int ecu_proc_start(ecu_proc_t *p, const char *ecu_path, const char *const *link_args,
                   const char *const *extra_args, char *err, size_t err_len);

/* True while the child runs; reaps it and records its status when it ends. */
bool ecu_proc_alive(ecu_proc_t *p);

/* Wait up to ECU_PROC_STOP_POLLS x ECU_PROC_STOP_POLL_MS for the child to
 * exit, calling poke(user) before each poll (may be NULL: e.g. to repeat an
 * end-of-run message), then SIGKILL it. Returns its exit status, or -1 if it
 * had to be killed. */
int ecu_proc_stop(ecu_proc_t *p, void (*poke)(void *user), void *user);

#endif /* ECU_PROC_H */
