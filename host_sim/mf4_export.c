/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "mf4_export.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "outfile.h"
#include "vehicle_load.h"

#define ROOT_LEN 4096

/* The last non-empty line of text, without its newline. */
static void last_line(const char *text, char *out, size_t n)
{
    const char *best = NULL;
    size_t best_len = 0u;
    const char *p = text;
    while (*p != '\0') {
        const char *e = strchr(p, '\n');
        const size_t len = e != NULL ? (size_t)(e - p) : strlen(p);
        if (len > 0u) {
            best = p;
            best_len = len;
        }
        p += len + (e != NULL ? 1u : 0u);
    }
    snprintf(out, n, "%.*s", best != NULL ? (int)best_len : 0, best != NULL ? best : "");
}

int mf4_export_run(const char *csv_path, const char *mf4_path, const mf4_export_meta_t *meta, char *err,
                   size_t err_len)
{
    char root[ROOT_LEN];
    if (vehicle_load_root(root, sizeof root) != VEHICLE_LOAD_OK) {
        snprintf(err, err_len, "--trace-mf4: tools/trace_mf4.py not found above this program (set BRAKE_ROOT)");
        return MF4_EXPORT_ERR_TOOL;
    }
    char script[ROOT_LEN + 32];
    snprintf(script, sizeof script, "%s/tools/trace_mf4.py", root);
    if (access(script, R_OK) != 0) {
        snprintf(err, err_len, "--trace-mf4: %.400s not found (BRAKE_ROOT must name the checkout)", script);
        return MF4_EXPORT_ERR_TOOL;
    }
    char pybuf[ROOT_LEN + 64];
    const char *py = vehicle_load_python(root, pybuf, sizeof pybuf);
    char hash[16];
    char crc[16];
    snprintf(hash, sizeof hash, "%08x", (unsigned)meta->source_hash);
    snprintf(crc, sizeof crc, "%08x", (unsigned)meta->calib_crc32);
    int pipefd[2];
    if (pipe(pipefd) != 0) {
        snprintf(err, err_len, "--trace-mf4: pipe failed (%s)", strerror(errno));
        return MF4_EXPORT_ERR_TOOL;
    }
    fflush(NULL);
    const pid_t pid = fork();
    if (pid < 0) {
        close(pipefd[0]);
        close(pipefd[1]);
        snprintf(err, err_len, "--trace-mf4: fork failed (%s)", strerror(errno));
        return MF4_EXPORT_ERR_TOOL;
    }
    if (pid == 0) {
        close(pipefd[0]);
        (void)dup2(pipefd[1], STDERR_FILENO);
        close(pipefd[1]);
        char *const argv[] = {(char *)py, script, (char *)csv_path, (char *)"--out", (char *)mf4_path,
                              (char *)"--vehicle", (char *)meta->vehicle, (char *)"--calib-source-hash", hash,
                              (char *)"--calib-crc32", crc, (char *)"--scenario", (char *)meta->scenario, NULL};
        execvp(py, argv);
        fprintf(stderr, "--trace-mf4: cannot run %s (%s)\n", py, strerror(errno));
        _exit(127);
    }
    close(pipefd[1]);
    outfile_forward_signal_to((long)pid);
    char out[4096];
    size_t used = 0u;
    for (;;) {
        char chunk[512];
        const ssize_t r = read(pipefd[0], chunk, sizeof chunk);
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r <= 0) {
            break;
        }
        size_t take = (size_t)r;
        if (used + take >= sizeof out) {
            /* keep the tail: the error line is last */
            const size_t keep = sizeof out / 2u;
            if (used > keep) {
                memmove(out, out + used - keep, keep);
                used = keep;
            }
            if (take >= sizeof out - used) {
                take = sizeof out - used - 1u;
            }
        }
        memcpy(out + used, chunk, take);
        used += take;
    }
    out[used] = '\0';
    close(pipefd[0]);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    outfile_forward_signal_to(0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        char line[MF4_EXPORT_ERR_MAX];
        last_line(out, line, sizeof line);
        if (line[0] != '\0') {
            snprintf(err, err_len, "%s", line);
        } else {
            snprintf(err, err_len, "--trace-mf4: %.400s failed (status %d)", script, status);
        }
        return MF4_EXPORT_ERR_TOOL;
    }
    return MF4_EXPORT_OK;
}
