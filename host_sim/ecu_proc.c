/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "ecu_proc.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

int ecu_proc_check(const char *ecu_path, char *err, size_t err_len)
{
    if (access(ecu_path, X_OK) != 0) {
        snprintf(err, err_len, "--ecu: %.200s: not an executable (%s)", ecu_path, strerror(errno));
        return ECU_PROC_ERR_EXEC;
    }
    return ECU_PROC_OK;
}

int ecu_proc_start(ecu_proc_t *p, const char *ecu_path, const char *const *link_args,
                   const char *const *extra_args, char *err, size_t err_len)
{
    if (ecu_proc_check(ecu_path, err, err_len) != ECU_PROC_OK) {
        return ECU_PROC_ERR_EXEC;
    }
    const char *argv[ECU_PROC_MAX_ARGS + 2];
    size_t n = 0;
    argv[n++] = ecu_path;
    const char *const *lists[2] = {link_args, extra_args};
    for (size_t k = 0; k < 2u; k++) {
        for (size_t i = 0; lists[k] != NULL && lists[k][i] != NULL; i++) {
            if (n > ECU_PROC_MAX_ARGS) {
                snprintf(err, err_len, "link: more than %d arguments for %.200s", ECU_PROC_MAX_ARGS, ecu_path);
                return ECU_PROC_ERR_START;
            }
            argv[n++] = lists[k][i];
        }
    }
    argv[n] = NULL;
    *p = (ecu_proc_t){.status = -1};
    fflush(NULL);
    p->pid = fork();
    if (p->pid < 0) {
        snprintf(err, err_len, "link: cannot start %.200s (%s)", ecu_path, strerror(errno));
        return ECU_PROC_ERR_START;
    }
    if (p->pid == 0) {
        execv(ecu_path, (char *const *)argv);
        _exit(127);
    }
    return ECU_PROC_OK;
}

bool ecu_proc_alive(ecu_proc_t *p)
{
    if (p->done) {
        return false;
    }
    int st = 0;
    if (waitpid(p->pid, &st, WNOHANG) == p->pid) {
        p->done = true;
        p->status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
        return false;
    }
    return true;
}

int ecu_proc_stop(ecu_proc_t *p, void (*poke)(void *user), void *user)
{
    for (int k = 0; k < ECU_PROC_STOP_POLLS && ecu_proc_alive(p); k++) {
        if (poke != NULL) {
            poke(user);
        }
        const struct timespec ts = {0, ECU_PROC_STOP_POLL_MS * 1000L * 1000L};
        nanosleep(&ts, NULL);
    }
    if (ecu_proc_alive(p)) {
        kill(p->pid, SIGKILL);
        (void)waitpid(p->pid, NULL, 0);
        return -1;
    }
    return p->status;
}
