/* SPDX-License-Identifier: MIT */
#include "keyfile.h"

#include <ctype.h>
#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"

#define LINE_LEN 512
#define FORMAT "brake-secoc-keys"
#define VERSION 1
#define HEX_DIGITS (2 * AES_KEY_BYTES)

static const char *const rx_names[CAN_MSGS_RX_COUNT] = {
    [CAN_MSGS_RX_DRIVER_DEMAND] = "DRIVER_DEMAND",       [CAN_MSGS_RX_INV_FRONT_STATUS] = "INV_FRONT_STATUS",
    [CAN_MSGS_RX_INV_REAR_STATUS] = "INV_REAR_STATUS",   [CAN_MSGS_RX_BMS_LIMITS] = "BMS_LIMITS",
    [CAN_MSGS_RX_BMS_STATE] = "BMS_STATE",               [CAN_MSGS_RX_WHEEL_SPEEDS_F] = "WHEEL_SPEEDS_F",
    [CAN_MSGS_RX_WHEEL_SPEEDS_R] = "WHEEL_SPEEDS_R",     [CAN_MSGS_RX_ESC_ACCEL] = "ESC_ACCEL",
    [CAN_MSGS_RX_ESC_HYD_PRESSURE] = "ESC_HYD_PRESSURE",
};
static const char *const tx_names[CAN_MSGS_TX_COUNT] = {
    [CAN_MSGS_TX_VCU_MOTOR_REQ] = "VCU_MOTOR_REQ",       [CAN_MSGS_TX_VCU_HYD_REQ] = "VCU_HYD_REQ",
    [CAN_MSGS_TX_VCU_STATUS] = "VCU_STATUS",             [CAN_MSGS_TX_VCU_BRAKE_LAMP] = "VCU_BRAKE_LAMP",
    [CAN_MSGS_TX_VCU_ABS_REQ] = "VCU_ABS_REQ",           [CAN_MSGS_TX_VCU_DIAG_FORCES] = "VCU_DIAG_FORCES",
    [CAN_MSGS_TX_VCU_DIAG_SPEED] = "VCU_DIAG_SPEED",     [CAN_MSGS_TX_VCU_E2E_COUNTERS] = "VCU_E2E_COUNTERS",
    [CAN_MSGS_TX_VCU_DIAG_FAULTS] = "VCU_DIAG_FAULTS",
    [CAN_MSGS_TX_VCU_CALIB_ID] = "VCU_CALIB_ID",
};

static char *trim(char *s)
{
    while (isspace((unsigned char)*s)) {
        s++;
    }
    char *end = s + strlen(s);
    while (end > s && isspace((unsigned char)end[-1])) {
        *--end = '\0';
    }
    return s;
}

/* The line without a # comment outside a "..." string. */
static void strip_comment(char *s)
{
    bool in_str = false;
    for (char *p = s; *p != '\0'; p++) {
        if (*p == '"') {
            in_str = !in_str;
        } else if (*p == '#' && !in_str) {
            *p = '\0';
            return;
        }
    }
}

/* A "..." string value: its contents into *out (in place), or NULL. */
static char *quoted(char *v)
{
    const size_t n = strlen(v);
    if (n < 2u || v[0] != '"' || v[n - 1u] != '"') {
        return NULL;
    }
    v[n - 1u] = '\0';
    return v + 1;
}

static int fail(char *err, size_t err_len, const char *path, const char *field, const char *what)
{
    snprintf(err, err_len, "%s: %s%s%s", path, field, field[0] != '\0' ? ": " : "", what);
    return KEYFILE_ERR;
}

/* The messages as one list j: the received ones, then the sent ones. */
#define MESSAGES (CAN_MSGS_RX_COUNT + CAN_MSGS_TX_COUNT)

static const char *name_of(unsigned j)
{
    return j < CAN_MSGS_RX_COUNT ? rx_names[j] : tx_names[j - CAN_MSGS_RX_COUNT];
}

static uint8_t *key_of(keyfile_keys_t *k, unsigned j)
{
    return j < CAN_MSGS_RX_COUNT ? k->rx[j] : k->tx[j - CAN_MSGS_RX_COUNT];
}

/* The message j called name, or MESSAGES. */
static unsigned message_of(const char *name)
{
    unsigned j = 0u;
    while (j < MESSAGES && strcmp(name, name_of(j)) != 0) {
        j++;
    }
    return j;
}

static int parse_line(char *line, const char *path, unsigned lineno, keyfile_keys_t *out, bool *in_keys,
                      bool *have_format, bool *have_version, bool seen[MESSAGES], char *err, size_t err_len)
{
    char field[96];
    strip_comment(line);
    char *s = trim(line);
    if (*s == '\0') {
        return KEYFILE_OK;
    }
    if (*s == '[') {
        if (strcmp(s, "[keys]") != 0 || *in_keys) {
            snprintf(field, sizeof field, "line %u", lineno);
            return fail(err, err_len, path, field, "expected the one [keys] table");
        }
        *in_keys = true;
        return KEYFILE_OK;
    }
    char *eq = strchr(s, '=');
    if (eq == NULL) {
        snprintf(field, sizeof field, "line %u", lineno);
        return fail(err, err_len, path, field, "expected NAME = VALUE");
    }
    *eq = '\0';
    char *name = trim(s);
    char *value = trim(eq + 1);
    if (!*in_keys) {
        if (strcmp(name, "format") == 0) {
            const char *f = quoted(value);
            if (f == NULL || strcmp(f, FORMAT) != 0) {
                return fail(err, err_len, path, "format", "expected \"" FORMAT "\"");
            }
            *have_format = true;
            return KEYFILE_OK;
        }
        if (strcmp(name, "version") == 0) {
            if (strcmp(value, "1") != 0) {
                return fail(err, err_len, path, "version", "expected 1");
            }
            *have_version = true;
            return KEYFILE_OK;
        }
        snprintf(field, sizeof field, "%.80s", name);
        return fail(err, err_len, path, field, "unknown field");
    }
    snprintf(field, sizeof field, "keys.%.80s", name);
    const unsigned j = message_of(name);
    if (j == MESSAGES) {
        return fail(err, err_len, path, field, "not a message of dbc/brake.dbc");
    }
    if (seen[j]) {
        return fail(err, err_len, path, field, "given more than once");
    }
    uint8_t *k = key_of(out, j);
    const char *hex = quoted(value);
    if (hex == NULL || strlen(hex) != (size_t)HEX_DIGITS || cli_parse_hex(hex, k, AES_KEY_BYTES) != (long)AES_KEY_BYTES) {
        return fail(err, err_len, path, field, "expected 32 hex digits in quotes");
    }
    seen[j] = true;
    return KEYFILE_OK;
}

static bool all_zero(const uint8_t *k)
{
    uint8_t acc = 0u;
    for (unsigned b = 0u; b < AES_KEY_BYTES; b++) {
        acc |= k[b];
    }
    return acc == 0u;
}

/* The checks across messages: none missing, no zero key, no key shared. */
static int check_all(keyfile_keys_t *k, const bool seen[MESSAGES], const char *path, char *err, size_t err_len)
{
    char field[96];
    for (unsigned j = 0u; j < MESSAGES; j++) {
        if (!seen[j]) {
            snprintf(field, sizeof field, "keys.%s", name_of(j));
            return fail(err, err_len, path, field, "missing");
        }
    }
    for (unsigned j = 0u; j < MESSAGES; j++) {
        snprintf(field, sizeof field, "keys.%s", name_of(j));
        if (all_zero(key_of(k, j))) {
            return fail(err, err_len, path, field, "an all-zero key");
        }
        for (unsigned i = 0u; i < j; i++) {
            if (memcmp(key_of(k, j), key_of(k, i), AES_KEY_BYTES) == 0) {
                char what[96];
                snprintf(what, sizeof what, "the same key as keys.%s", name_of(i));
                return fail(err, err_len, path, field, what);
            }
        }
    }
    return KEYFILE_OK;
}

int keyfile_load(const char *path, keyfile_keys_t *out, char *err, size_t err_len)
{
    if (path == NULL || out == NULL || err == NULL) {
        return KEYFILE_ERR;
    }
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        char what[160];
        snprintf(what, sizeof what, "cannot read (%s)", strerror(errno));
        return fail(err, err_len, path, "", what);
    }
    keyfile_keys_t k;
    memset(&k, 0, sizeof k);
    bool seen[MESSAGES] = {false};
    bool in_keys = false;
    bool have_format = false;
    bool have_version = false;
    char line[LINE_LEN];
    unsigned lineno = 0u;
    int rc = KEYFILE_OK;
    while (rc == KEYFILE_OK && fgets(line, sizeof line, f) != NULL) {
        lineno++;
        if (strchr(line, '\n') == NULL && !feof(f)) {
            char field[32];
            snprintf(field, sizeof field, "line %u", lineno);
            rc = fail(err, err_len, path, field, "too long");
            break;
        }
        rc = parse_line(line, path, lineno, &k, &in_keys, &have_format, &have_version, seen, err, err_len);
    }
    const bool read_error = ferror(f) != 0;
    (void)fclose(f);
    if (rc == KEYFILE_OK && read_error) {
        rc = fail(err, err_len, path, "", "read error");
    }
    if (rc == KEYFILE_OK && !have_format) {
        rc = fail(err, err_len, path, "format", "missing");
    }
    if (rc == KEYFILE_OK && !have_version) {
        rc = fail(err, err_len, path, "version", "missing");
    }
    if (rc == KEYFILE_OK && !in_keys) {
        rc = fail(err, err_len, path, "keys", "missing");
    }
    if (rc == KEYFILE_OK) {
        rc = check_all(&k, seen, path, err, err_len);
    }
    if (rc == KEYFILE_OK) {
        *out = k;
    }
    memset(&k, 0, sizeof k); /* best effort: the caller's copy is the one in use */
    return rc;
}
