/* SPDX-License-Identifier: MIT */
/*
 * The SecOC key file of the host programs (build/host/sil --key-file,
 * brake_ecu --key-file): the TOML written by `tools/secoc_keys.py generate`
 * (tools/brakeutil/secoc_keys.py is the reference loader), read strictly:
 *   format = "brake-secoc-keys"
 *   version = 1
 *   [keys]
 *   DRIVER_DEMAND = "<32 hex digits>"   # one per message of dbc/brake.dbc
 * with # comments and blank lines. Every message has exactly one key, no key
 * is all zeros and no two messages share one; anything else is one error
 * line naming the file and the field (`FILE: keys.NAME: ...`). Keys are
 * returned in the firmware's message order (CAN_MSGS_RX_*, CAN_MSGS_TX_*).
 * Start-up only; the key material is the caller's to wipe.
 */
#ifndef KEYFILE_H
#define KEYFILE_H

#include <stddef.h>
#include <stdint.h>

#include "aes.h"
#include "can_msgs.h"

#define KEYFILE_OK 0
#define KEYFILE_ERR (-1)

typedef struct {
    uint8_t rx[CAN_MSGS_RX_COUNT][AES_KEY_BYTES]; /* the messages the VCU receives */
    uint8_t tx[CAN_MSGS_TX_COUNT][AES_KEY_BYTES]; /* the messages the VCU sends */
} keyfile_keys_t;

/* Load path into *out. KEYFILE_OK, or KEYFILE_ERR with one line in err. */
int keyfile_load(const char *path, keyfile_keys_t *out, char *err, size_t err_len);

#endif /* KEYFILE_H */
