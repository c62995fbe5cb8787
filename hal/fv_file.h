/* SPDX-License-Identifier: MIT */
/*
 * A host node's non-volatile freshness reservation (firmware/secoc.h) in a
 * file: one line "brake-secoc-freshness-reservation N\n", N the highest
 * freshness value the node's senders may use. The file is replaced
 * atomically (a temporary beside it, fsync, rename, fsync of the folder),
 * so a crash leaves the old or the new value, never half of one. A
 * "<file>.lock" beside it is held (flock) while the node runs: two runs
 * never use the same reservation, which would let one's frames be
 * replayed into the other.
 */
#ifndef FV_FILE_H
#define FV_FILE_H

#include <stddef.h>
#include <stdint.h>

#define FV_FILE_OK 0
#define FV_FILE_ERR (-1)
#define FV_FILE_PATH_LEN 4096u
#define FV_FILE_HEADER "brake-secoc-freshness-reservation"

typedef struct {
    int lock_fd;                  /* -1 when closed */
    char path[FV_FILE_PATH_LEN];
} fv_file_t;

/* Lock path's reservation and read it into *fv (0 for a file that does not
 * exist yet). FV_FILE_OK, or FV_FILE_ERR with one line naming the file
 * (and the field) in err: in use by another run, unreadable, malformed. */
int fv_file_open(fv_file_t *f, const char *path, uint32_t *fv, char *err, size_t err_len);

/* Store fv durably. FV_FILE_OK or FV_FILE_ERR with a line in err. */
int fv_file_store(fv_file_t *f, uint32_t fv, char *err, size_t err_len);

/* Release the lock (the value stays stored). */
void fv_file_close(fv_file_t *f);

#endif /* FV_FILE_H */
