/* SPDX-License-Identifier: MIT */
/*
 * Output files of the host programs (the SIL's summary and traces): a plain
 * regular file, or one not there yet, is written to `<path>.tmp` and renamed
 * over the target when complete, so a reader never sees half a file and a
 * failed run leaves the old one; a device or FIFO, or a symlink to one, is
 * written in place (never replaced); a symlink to a regular file is followed
 * and its target replaced atomically, so the link stays; anything under
 * /dev or /proc is written in place, /dev/fd/N (/dev/stderr, /proc/self/fd/N)
 * through descriptor N itself; "-", /dev/stdout and /dev/fd/1 are standard
 * output. Opened once before a run, committed or aborted once after it. The
 * temporaries in use are registered for outfile_cleanup_on_signal(): SIGINT,
 * SIGTERM or SIGHUP removes them and the program dies of the signal.
 */
#ifndef OUTFILE_H
#define OUTFILE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <sys/types.h>

#define OUTFILE_OK 0
#define OUTFILE_ERR_IO (-1)
#define OUTFILE_PATH_MAX 4096
#define OUTFILE_TMP_SUFFIX ".tmp"
#define OUTFILE_SLOTS 8              /* temporaries open at once in one program */

#define OUTFILE_KIND_ATOMIC 0        /* temp + rename */
#define OUTFILE_KIND_IN_PLACE 1      /* device, FIFO, symlink to one, dangling symlink */
#define OUTFILE_KIND_STDOUT 2        /* "-" */

typedef struct {
    FILE *f;                         /* NULL: not open */
    int kind;                        /* OUTFILE_KIND_* */
    int slot;                        /* registry slot of tmp, -1: none */
    bool finished;                   /* outfile_finish done: written whole, tmp closed */
    bool committed;                  /* in place (renamed, or complete in place) */
    char path[OUTFILE_PATH_MAX];     /* the file written at commit (a symlink's target when ATOMIC) */
    char tmp[OUTFILE_PATH_MAX + sizeof OUTFILE_TMP_SUFFIX];
} outfile_t;

/* True for "-" and the names of descriptor 1 (/dev/stdout, /dev/fd/1,
 * /proc/self/fd/1): standard output. */
bool outfile_is_stdout(const char *path);

/* Would outfile_open(path) succeed? Checked before a long run, leaves
 * nothing behind: a new or regular file's folder must take `<path>.tmp`, an
 * existing device or FIFO must be writable (a FIFO is not opened: that waits
 * for a reader). OUTFILE_OK or OUTFILE_ERR_IO with `<path>: <problem>` in err. */
int outfile_check(const char *path, char *err, size_t err_len);

/* Open path for writing as described above. OUTFILE_OK, or OUTFILE_ERR_IO
 * with `<path>: <problem>` in err (a directory, a socket, no permission). */
int outfile_open(outfile_t *o, const char *path, char *err, size_t err_len);

/* An open stream of the caller's as an output (the library's trace): kept
 * as standard output is, flushed at finish, never closed nor renamed. */
void outfile_attach(outfile_t *o, FILE *f);

/* Flush (and fsync a regular file) and put the file in place:
 * outfile_finish, then outfile_place. On failure the temporary is removed
 * and err names the path; an in-place target may then hold part of the
 * output (a device cannot be rolled back). */
int outfile_commit(outfile_t *o, char *err, size_t err_len);

/* The first half of outfile_commit: everything written, flushed and (a
 * file's temporary) fsync'ed and closed, not yet renamed; an in-place or
 * stdout output is complete. On failure as outfile_commit. Several outputs
 * finished first and placed after fail or succeed together: a failed run
 * leaves the old files. */
int outfile_finish(outfile_t *o, char *err, size_t err_len);

/* The second half: rename a finished temporary over the target (nothing to
 * do for an in-place output). On failure the temporary is removed. */
int outfile_place(outfile_t *o, char *err, size_t err_len);

/* For an output another program writes (sil --trace-mf4's converter):
 * classify path as outfile_open does, without opening it. A file's
 * temporary is registered and counts as finished: the child writes the
 * path outfile_child_path() gives, then outfile_place renames it (or
 * outfile_abort removes it). OUTFILE_OK or OUTFILE_ERR_IO as outfile_open. */
int outfile_open_for_child(outfile_t *o, const char *path, char *err, size_t err_len);

/* Where the child is to write: the temporary of a file, else the target. */
const char *outfile_child_path(const outfile_t *o);

/* Close and remove the temporary (error paths). Safe when not open and twice. */
void outfile_abort(outfile_t *o);

/* Remove a committed atomic output again (another output of the same run
 * failed after it); one not committed, in place or on stdout is left. */
void outfile_unlink_committed(const outfile_t *o);


/* Register a temporary path of the caller's (e.g. a file a child program
 * writes) for removal on a signal; returns the slot or -1 when all are in
 * use or the path is too long. */
int outfile_register_tmp(const char *path);

/* Forget a slot of outfile_register_tmp (the file was renamed or removed). */
void outfile_unregister_tmp(int slot);

/* While a child writes one of the outputs (sil --trace-mf4's converter),
 * the handler passes the signal on to it (pid > 0), so that it removes its
 * own temporary and does not finish after this program died; 0: none. */
void outfile_forward_signal_to(long pid);

/* Install the handler for SIGINT, SIGTERM and SIGHUP that unlinks every
 * registered temporary (async-signal-safe) and re-raises the signal with
 * its default action. Call once at start-up. */
void outfile_cleanup_on_signal(void);

#endif /* OUTFILE_H */
