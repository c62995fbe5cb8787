/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "fv_file.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#define FV_LINE_MAX 64u /* the header, a space, 10 digits and the newline, with room */

static void say(char *err, size_t err_len, const char *path, const char *why)
{
    if (err != NULL && err_len > 0u) {
        snprintf(err, err_len, "%.3000s: %s", path, why);
    }
}

/* The file's value, or FV_FILE_ERR for anything but exactly one line. */
static int parse(const char *text, size_t n, uint32_t *fv, const char **why)
{
    const size_t h = strlen(FV_FILE_HEADER);
    if (n < h + 2u || memcmp(text, FV_FILE_HEADER, h) != 0 || text[h] != ' ') {
        *why = "not a freshness reservation file (expected \"" FV_FILE_HEADER " N\")";
        return FV_FILE_ERR;
    }
    uint64_t v = 0u;
    size_t i = h + 1u;
    size_t digits = 0u;
    for (; i < n && text[i] >= '0' && text[i] <= '9'; i++) {
        v = (v * 10u) + ((uint64_t)(unsigned char)text[i] - (uint64_t)(unsigned char)'0');
        digits++;
        if (digits > 10u || v > UINT32_MAX) {
            *why = "reservation: not a whole number in 0..4294967295";
            return FV_FILE_ERR;
        }
    }
    if (digits == 0u || i + 1u != n || text[i] != '\n') {
        *why = "reservation: not a whole number in 0..4294967295 ending the line";
        return FV_FILE_ERR;
    }
    *fv = (uint32_t)v;
    return FV_FILE_OK;
}

int fv_file_open(fv_file_t *f, const char *path, uint32_t *fv, char *err, size_t err_len)
{
    if (f == NULL || path == NULL || fv == NULL) {
        return FV_FILE_ERR;
    }
    f->lock_fd = -1;
    if (strlen(path) + 8u >= sizeof f->path) {
        say(err, err_len, "freshness file", "path too long");
        return FV_FILE_ERR;
    }
    snprintf(f->path, sizeof f->path, "%s", path);
    char lock_path[FV_FILE_PATH_LEN + 8u];
    snprintf(lock_path, sizeof lock_path, "%s.lock", path);
    const int lfd = open(lock_path, O_RDWR | O_CREAT | O_CLOEXEC, S_IRUSR | S_IWUSR);
    if (lfd < 0) {
        say(err, err_len, lock_path, strerror(errno));
        return FV_FILE_ERR;
    }
    if (flock(lfd, LOCK_EX | LOCK_NB) != 0) {
        say(err, err_len, path, "in use by another run (each run needs its own freshness file)");
        (void)close(lfd);
        return FV_FILE_ERR;
    }
    const int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0 && errno == ENOENT) {
        *fv = 0u;
        f->lock_fd = lfd;
        return FV_FILE_OK;
    }
    if (fd < 0) {
        say(err, err_len, path, strerror(errno));
        (void)close(lfd);
        return FV_FILE_ERR;
    }
    char text[FV_LINE_MAX + 1u];
    const ssize_t got = read(fd, text, sizeof text);
    (void)close(fd);
    const char *why = "cannot be read";
    if (got < 0 || parse(text, (size_t)got, fv, &why) != FV_FILE_OK) {
        say(err, err_len, path, why);
        (void)close(lfd);
        return FV_FILE_ERR;
    }
    f->lock_fd = lfd;
    return FV_FILE_OK;
}

int fv_file_store(fv_file_t *f, uint32_t fv, char *err, size_t err_len)
{
    if (f == NULL || f->lock_fd < 0) {
        return FV_FILE_ERR;
    }
    char tmp[FV_FILE_PATH_LEN + 32u];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", f->path, (long)getpid());
    const int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, S_IRUSR | S_IWUSR);
    if (fd < 0) {
        say(err, err_len, tmp, strerror(errno));
        return FV_FILE_ERR;
    }
    char line[FV_LINE_MAX];
    const int n = snprintf(line, sizeof line, "%s %lu\n", FV_FILE_HEADER, (unsigned long)fv);
    const bool ok = n > 0 && write(fd, line, (size_t)n) == (ssize_t)n && fsync(fd) == 0;
    if (close(fd) != 0 || !ok || rename(tmp, f->path) != 0) {
        say(err, err_len, f->path, "cannot be written");
        (void)unlink(tmp);
        return FV_FILE_ERR;
    }
    /* The rename itself survives a crash once the folder is synced. */
    char dir[FV_FILE_PATH_LEN];
    snprintf(dir, sizeof dir, "%s", f->path);
    char *slash = strrchr(dir, '/');
    if (slash == NULL) {
        snprintf(dir, sizeof dir, ".");
    } else if (slash == dir) {
        dir[1] = '\0';
    } else {
        *slash = '\0';
    }
    const int dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        (void)fsync(dfd);
        (void)close(dfd);
    }
    return FV_FILE_OK;
}

void fv_file_close(fv_file_t *f)
{
    if (f != NULL && f->lock_fd >= 0) {
        (void)close(f->lock_fd);
        f->lock_fd = -1;
    }
}
