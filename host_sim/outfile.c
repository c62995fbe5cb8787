/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#define _DEFAULT_SOURCE /* realpath */
#include "outfile.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

_Static_assert(OUTFILE_PATH_MAX >= PATH_MAX, "a resolved path must fit");

/* Temporaries to remove on a signal: a slot is marked used only once its
 * path is complete, and the handler only reads, so no lock is needed. */
static char reg_path[OUTFILE_SLOTS][OUTFILE_PATH_MAX + sizeof OUTFILE_TMP_SUFFIX];
static volatile sig_atomic_t reg_used[OUTFILE_SLOTS];

static const int cleanup_signals[] = {SIGINT, SIGTERM, SIGHUP};
static volatile sig_atomic_t forward_pid; /* 0: none; pid_t fits (Linux: int) */

static void on_signal(int sig)
{
    if (forward_pid > 0) {
        (void)kill((pid_t)forward_pid, sig); /* async-signal-safe */
    }
    for (size_t i = 0u; i < OUTFILE_SLOTS; i++) {
        if (reg_used[i] != 0) {
            (void)unlink(reg_path[i]); /* async-signal-safe */
        }
    }
    (void)signal(sig, SIG_DFL);
    (void)raise(sig); /* delivered when the handler returns: the program ends of the signal */
}

void outfile_forward_signal_to(long pid)
{
    forward_pid = (sig_atomic_t)pid;
}

void outfile_cleanup_on_signal(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    (void)sigemptyset(&sa.sa_mask);
    for (size_t i = 0u; i < sizeof cleanup_signals / sizeof cleanup_signals[0]; i++) {
        (void)sigaddset(&sa.sa_mask, cleanup_signals[i]);
    }
    for (size_t i = 0u; i < sizeof cleanup_signals / sizeof cleanup_signals[0]; i++) {
        struct sigaction old;
        /* A signal the caller's parent ignores (nohup) stays ignored. */
        if (sigaction(cleanup_signals[i], NULL, &old) == 0 && old.sa_handler == SIG_IGN) {
            continue;
        }
        (void)sigaction(cleanup_signals[i], &sa, NULL);
    }
}

int outfile_register_tmp(const char *path)
{
    if (strlen(path) >= sizeof reg_path[0]) {
        return -1;
    }
    for (int i = 0; i < OUTFILE_SLOTS; i++) {
        if (reg_used[i] == 0) {
            memcpy(reg_path[i], path, strlen(path) + 1u);
            reg_used[i] = 1;
            return i;
        }
    }
    return -1;
}

void outfile_unregister_tmp(int slot)
{
    if (slot >= 0 && slot < OUTFILE_SLOTS) {
        reg_used[slot] = 0;
    }
}

/* The descriptor a path names by itself: /dev/stdout, /dev/stderr,
 * /dev/fd/N, /proc/self/fd/N; -1 for any other path. Written through a
 * duplicate of it, so a redirected file keeps one offset with this program. */
static int fd_alias(const char *path)
{
    if (strcmp(path, "/dev/stdout") == 0) {
        return STDOUT_FILENO;
    }
    if (strcmp(path, "/dev/stderr") == 0) {
        return STDERR_FILENO;
    }
    const char *digits = NULL;
    if (strncmp(path, "/dev/fd/", 8u) == 0) {
        digits = path + 8;
    } else if (strncmp(path, "/proc/self/fd/", 14u) == 0) {
        digits = path + 14;
    } else {
        return -1;
    }
    char *end = NULL;
    errno = 0;
    const long n = strtol(digits, &end, 10);
    if (end == digits || *end != '\0' || errno != 0 || n < 0 || n > 65535) {
        return -1;
    }
    return (int)n;
}

bool outfile_is_stdout(const char *path)
{
    return strcmp(path, "-") == 0 || fd_alias(path) == STDOUT_FILENO;
}

/* /dev and /proc hold devices and the kernel's magic links (/dev/fd/N,
 * /proc/self/fd/N, resolving to whatever the descriptor is): never renamed
 * over, whatever they resolve to. */
static bool system_path(const char *path)
{
    return strncmp(path, "/dev/", 5u) == 0 || strncmp(path, "/proc/", 6u) == 0;
}

/* What to do with path: OUTFILE_KIND_* into *kind, the file to write
 * (a regular symlink target resolved) into resolved; or OUTFILE_ERR_IO. */
static int classify(const char *path, int *kind, char *resolved, size_t n, char *err, size_t err_len)
{
    if (outfile_is_stdout(path)) {
        *kind = OUTFILE_KIND_STDOUT;
        snprintf(resolved, n, "%s", path);
        return OUTFILE_OK;
    }
    if (strlen(path) >= n) {
        snprintf(err, err_len, "%.64s...: path too long", path);
        return OUTFILE_ERR_IO;
    }
    snprintf(resolved, n, "%s", path);
    struct stat ls;
    if (lstat(path, &ls) != 0) {
        if (errno == ENOENT) {
            *kind = OUTFILE_KIND_ATOMIC;
            return OUTFILE_OK;
        }
        snprintf(err, err_len, "%.900s: cannot write (%s)", path, strerror(errno));
        return OUTFILE_ERR_IO;
    }
    struct stat st = ls;
    if (system_path(path) && !S_ISDIR(ls.st_mode)) {
        *kind = OUTFILE_KIND_IN_PLACE;
        return OUTFILE_OK;
    }
    if (S_ISLNK(ls.st_mode)) {
        if (stat(path, &st) != 0) {
            /* Dangling: written through the link, which creates its target. */
            *kind = OUTFILE_KIND_IN_PLACE;
            return OUTFILE_OK;
        }
        if (S_ISREG(st.st_mode)) {
            char buf[PATH_MAX];
            if (realpath(path, buf) == NULL) {
                snprintf(err, err_len, "%.900s: cannot resolve the symlink (%s)", path, strerror(errno));
                return OUTFILE_ERR_IO;
            }
            snprintf(resolved, n, "%s", buf);
            *kind = OUTFILE_KIND_ATOMIC;
            return OUTFILE_OK;
        }
    }
    if (S_ISDIR(st.st_mode)) {
        snprintf(err, err_len, "%.900s: cannot write (is a directory)", path);
        return OUTFILE_ERR_IO;
    }
    if (S_ISSOCK(st.st_mode)) {
        snprintf(err, err_len, "%.900s: cannot write (is a socket)", path);
        return OUTFILE_ERR_IO;
    }
    *kind = S_ISREG(st.st_mode) ? OUTFILE_KIND_ATOMIC : OUTFILE_KIND_IN_PLACE;
    return OUTFILE_OK;
}

int outfile_check(const char *path, char *err, size_t err_len)
{
    int kind = OUTFILE_KIND_ATOMIC;
    char resolved[OUTFILE_PATH_MAX];
    if (classify(path, &kind, resolved, sizeof resolved, err, err_len) != OUTFILE_OK) {
        return OUTFILE_ERR_IO;
    }
    if (kind == OUTFILE_KIND_STDOUT) {
        return OUTFILE_OK;
    }
    if (kind == OUTFILE_KIND_IN_PLACE) {
        struct stat st;
        if (stat(path, &st) == 0 && access(path, W_OK) != 0) {
            snprintf(err, err_len, "%.900s: cannot write (%s)", path, strerror(errno));
            return OUTFILE_ERR_IO;
        }
        return OUTFILE_OK;
    }
    char tmp[OUTFILE_PATH_MAX + sizeof OUTFILE_TMP_SUFFIX];
    snprintf(tmp, sizeof tmp, "%s%s", resolved, OUTFILE_TMP_SUFFIX);
    const int slot = outfile_register_tmp(tmp);
    const int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    const int saved = errno;
    if (fd >= 0) {
        (void)close(fd);
        (void)unlink(tmp);
    }
    outfile_unregister_tmp(slot);
    if (fd < 0) {
        snprintf(err, err_len, "%.900s: cannot create (%s)", tmp, strerror(saved));
        return OUTFILE_ERR_IO;
    }
    return OUTFILE_OK;
}

int outfile_open(outfile_t *o, const char *path, char *err, size_t err_len)
{
    *o = (outfile_t){.f = NULL, .kind = OUTFILE_KIND_ATOMIC, .slot = -1, .finished = false, .committed = false};
    if (classify(path, &o->kind, o->path, sizeof o->path, err, err_len) != OUTFILE_OK) {
        return OUTFILE_ERR_IO;
    }
    if (o->kind == OUTFILE_KIND_STDOUT) {
        o->f = stdout;
        return OUTFILE_OK;
    }
    if (o->kind == OUTFILE_KIND_IN_PLACE && fd_alias(o->path) >= 0) {
        const int fd = fcntl(fd_alias(o->path), F_DUPFD_CLOEXEC, 3);
        o->f = fd >= 0 ? fdopen(fd, "w") : NULL;
        if (o->f == NULL) {
            snprintf(err, err_len, "%.900s: cannot write (%s)", o->path, strerror(errno));
            if (fd >= 0) {
                (void)close(fd);
            }
            return OUTFILE_ERR_IO;
        }
        return OUTFILE_OK;
    }
    if (o->kind == OUTFILE_KIND_IN_PLACE) {
        struct stat st;
        const bool exists = stat(o->path, &st) == 0;
        /* A device or FIFO is neither created nor truncated; a dangling link's target is created. */
        const int flags = O_WRONLY | O_NOCTTY | O_CLOEXEC | (exists ? 0 : (O_CREAT | O_TRUNC));
        const int fd = open(o->path, flags, 0666);
        if (fd < 0) {
            snprintf(err, err_len, "%.900s: cannot write (%s)", o->path, strerror(errno));
            return OUTFILE_ERR_IO;
        }
        o->f = fdopen(fd, "w");
        if (o->f == NULL) {
            snprintf(err, err_len, "%.900s: cannot write (%s)", o->path, strerror(errno));
            (void)close(fd);
            return OUTFILE_ERR_IO;
        }
        return OUTFILE_OK;
    }
    snprintf(o->tmp, sizeof o->tmp, "%s%s", o->path, OUTFILE_TMP_SUFFIX);
    o->slot = outfile_register_tmp(o->tmp);
    o->f = fopen(o->tmp, "w");
    if (o->f == NULL) {
        snprintf(err, err_len, "%.900s: cannot create (%s)", o->tmp, strerror(errno));
        outfile_unregister_tmp(o->slot);
        o->slot = -1;
        return OUTFILE_ERR_IO;
    }
    /* A replaced file keeps its permissions. */
    struct stat st;
    if (stat(o->path, &st) == 0) {
        (void)fchmod(fileno(o->f), st.st_mode & 07777u);
    }
    return OUTFILE_OK;
}

int outfile_open_for_child(outfile_t *o, const char *path, char *err, size_t err_len)
{
    *o = (outfile_t){.f = NULL, .kind = OUTFILE_KIND_ATOMIC, .slot = -1, .finished = false, .committed = false};
    if (classify(path, &o->kind, o->path, sizeof o->path, err, err_len) != OUTFILE_OK) {
        return OUTFILE_ERR_IO;
    }
    if (o->kind == OUTFILE_KIND_ATOMIC) {
        snprintf(o->tmp, sizeof o->tmp, "%s%s", o->path, OUTFILE_TMP_SUFFIX);
        o->slot = outfile_register_tmp(o->tmp);
        o->finished = true; /* placed by outfile_place once the child wrote it */
    } else {
        o->committed = true; /* the child writes the target itself */
    }
    return OUTFILE_OK;
}

const char *outfile_child_path(const outfile_t *o)
{
    return o->kind == OUTFILE_KIND_ATOMIC ? o->tmp : o->path;
}

void outfile_attach(outfile_t *o, FILE *f)
{
    *o = (outfile_t){.f = f, .kind = OUTFILE_KIND_STDOUT, .slot = -1, .finished = false, .committed = false};
    snprintf(o->path, sizeof o->path, "-");
}

int outfile_finish(outfile_t *o, char *err, size_t err_len)
{
    if (o->f == NULL) {
        return OUTFILE_OK;
    }
    FILE *f = o->f;
    o->f = NULL;
    int bad = ferror(f) || fflush(f) != 0;
    int saved = errno;
    if (o->kind == OUTFILE_KIND_STDOUT) {
        if (bad) {
            snprintf(err, err_len, "-: cannot write standard output (%s)", strerror(saved));
            return OUTFILE_ERR_IO;
        }
        o->finished = true;
        o->committed = true;
        return OUTFILE_OK;
    }
    if (!bad && o->kind == OUTFILE_KIND_ATOMIC && fsync(fileno(f)) != 0) {
        bad = 1;
        saved = errno;
    }
    if (fclose(f) != 0 && !bad) {
        bad = 1;
        saved = errno;
    }
    if (bad) {
        if (o->kind == OUTFILE_KIND_ATOMIC) {
            (void)unlink(o->tmp);
            outfile_unregister_tmp(o->slot);
            o->slot = -1;
        }
        snprintf(err, err_len, "%.900s: cannot write (%s)", o->path, strerror(saved));
        return OUTFILE_ERR_IO;
    }
    o->finished = true;
    o->committed = o->kind != OUTFILE_KIND_ATOMIC;
    return OUTFILE_OK;
}

int outfile_place(outfile_t *o, char *err, size_t err_len)
{
    if (!o->finished || o->committed) {
        return OUTFILE_OK;
    }
    const int rc = rename(o->tmp, o->path);
    const int saved = errno;
    if (rc != 0) {
        (void)unlink(o->tmp);
    }
    outfile_unregister_tmp(o->slot);
    o->slot = -1;
    if (rc != 0) {
        o->finished = false;
        snprintf(err, err_len, "%.900s: cannot write (%s)", o->path, strerror(saved));
        return OUTFILE_ERR_IO;
    }
    o->committed = true;
    return OUTFILE_OK;
}

int outfile_commit(outfile_t *o, char *err, size_t err_len)
{
    if (outfile_finish(o, err, err_len) != OUTFILE_OK) {
        return OUTFILE_ERR_IO;
    }
    return outfile_place(o, err, err_len);
}

void outfile_abort(outfile_t *o)
{
    const bool tmp_left = o->kind == OUTFILE_KIND_ATOMIC && o->finished && !o->committed;
    if (o->f == NULL && !tmp_left) {
        return;
    }
    if (o->f != NULL && o->kind == OUTFILE_KIND_STDOUT) {
        (void)fflush(o->f);
    } else if (o->f != NULL) {
        (void)fclose(o->f);
    }
    o->f = NULL;
    o->finished = false;
    if (o->kind == OUTFILE_KIND_ATOMIC) {
        (void)unlink(o->tmp);
        outfile_unregister_tmp(o->slot);
        o->slot = -1;
    }
}

void outfile_unlink_committed(const outfile_t *o)
{
    if (o->committed && o->kind == OUTFILE_KIND_ATOMIC) {
        (void)unlink(o->path);
    }
}
