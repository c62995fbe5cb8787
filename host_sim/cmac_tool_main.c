/* SPDX-License-Identifier: MIT */
/*
 * build/host/cmac_tool: the firmware's AES-128 CMAC (firmware/cmac.h) on the
 * command line, for tests/tools/test_cmac_cross.py to compare with Python
 * cryptography. Reads lines on stdin, one answer line each on stdout:
 *   KEY32 MSGHEX   ->  32 hex digits, the 16-byte MAC of MSGHEX under KEY32
 * KEY32 is 32 hex digits; MSGHEX is 0..CMAC_TOOL_MSG_MAX bytes in hex, "-"
 * for the empty message. And the firmware's SecOC layer (firmware/secoc.h):
 *   protect KEY32 ID4 PAYLOAD16 FV8
 *       ->  16 hex digits, the trailer of PAYLOAD16 (8 bytes) of CAN ID ID4
 *           authenticated with freshness value FV8
 *   verify KEY32 LAST8 ID4 PAYLOAD16 TRAILER16
 *       ->  `ok FV8` (accepted by a receiver whose last accepted value was
 *           LAST8, with the value it accepted) or `reject MAC` / `reject FRESHNESS`
 * (IDs and freshness values in hex). A bad line gives `error: <reason>` and
 * exit status 2 at the end.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "cmac.h"
#include "secoc.h"

#define LINE_MAX_LEN 1024
#define CMAC_TOOL_MSG_MAX 256u
#define EXIT_BAD 2

/* A whole hex number of at most 8 digits into *out; false otherwise. */
static bool parse_u32_hex(const char *s, uint32_t *out)
{
    char *end = NULL;
    const size_t n = strlen(s);
    if (n == 0u || n > 8u) {
        return false;
    }
    const unsigned long v = strtoul(s, &end, 16);
    if (*end != '\0' || v > 0xFFFFFFFFul) {
        return false;
    }
    *out = (uint32_t)v;
    return true;
}

static void print_hex(const uint8_t *b, size_t n)
{
    for (size_t i = 0u; i < n; i++) {
        printf("%02x", b[i]);
    }
}

/* The SecOC verbs; the words after the verb in w[0..n). Returns 0, or EXIT_BAD
 * after printing the error line. */
static int secoc_line(cmac_ctx_t *ctx, bool verify, char **w, size_t n)
{
    uint8_t key[AES_KEY_BYTES];
    uint8_t payload[SECOC_PAYLOAD_BYTES];
    uint8_t trailer[SECOC_TRAILER_BYTES];
    uint32_t id = 0u;
    uint32_t fv = 0u;
    const size_t want = verify ? 5u : 4u;
    if (n != want) {
        printf(verify ? "error: expected verify KEY32 LAST8 ID4 PAYLOAD16 TRAILER16\n"
                      : "error: expected protect KEY32 ID4 PAYLOAD16 FV8\n");
        return EXIT_BAD;
    }
    const char *id_hex = verify ? w[2] : w[1];
    const char *payload_hex = verify ? w[3] : w[2];
    const char *fv_hex = verify ? w[1] : w[3];
    if (cli_parse_hex(w[0], key, sizeof key) != (long)AES_KEY_BYTES || !parse_u32_hex(id_hex, &id) || id > 0x7FFu ||
        cli_parse_hex(payload_hex, payload, sizeof payload) != (long)SECOC_PAYLOAD_BYTES || !parse_u32_hex(fv_hex, &fv) ||
        (verify && cli_parse_hex(w[4], trailer, sizeof trailer) != (long)SECOC_TRAILER_BYTES)) {
        printf("error: bad hex\n");
        return EXIT_BAD;
    }
    if (cmac_init(ctx, key) != BRAKE_OK) {
        printf("error: cmac\n");
        return EXIT_BAD;
    }
    if (!verify) {
        if (secoc_trailer(ctx, (uint16_t)id, payload, fv, trailer) != BRAKE_OK) {
            printf("error: secoc\n");
            return EXIT_BAD;
        }
        print_hex(trailer, sizeof trailer);
        printf("\n");
        return 0;
    }
    secoc_rx_t rx = {0};
    secoc_rx_sync(&rx, fv);
    const int rc = secoc_verify(ctx, &rx, (uint16_t)id, payload, trailer);
    if (rc == BRAKE_OK) {
        printf("ok %08lx\n", (unsigned long)rx.fv);
    } else if (rc == BRAKE_ERR_CRYPTO_MAC || rc == BRAKE_ERR_CRYPTO_FRESHNESS) {
        printf("reject %s\n", rc == BRAKE_ERR_CRYPTO_MAC ? "MAC" : "FRESHNESS");
    } else {
        printf("error: secoc\n");
        return EXIT_BAD;
    }
    return 0;
}

int main(void)
{
    static cmac_ctx_t ctx;
    char line[LINE_MAX_LEN];
    int status = 0;
    while (fgets(line, sizeof line, stdin) != NULL) {
        line[strcspn(line, "\r\n")] = '\0';
        if (strncmp(line, "protect ", 8u) == 0 || strncmp(line, "verify ", 7u) == 0) {
            const bool verify = line[0] == 'v';
            char *w[6];
            size_t n = 0u;
            for (char *t = strtok(line, " \t"); t != NULL; t = strtok(NULL, " \t")) {
                if (n < sizeof w / sizeof w[0]) {
                    w[n] = t;
                }
                n++;
            }
            /* More words than w holds: secoc_line refuses the count before reading any. */
            if (secoc_line(&ctx, verify, &w[1], n - 1u) != 0) {
                status = EXIT_BAD;
            }
            continue;
        }
        char *key_hex = strtok(line, " \t");
        char *msg_hex = strtok(NULL, " \t");
        if (key_hex == NULL || msg_hex == NULL || strtok(NULL, " \t") != NULL) {
            printf("error: expected KEY32 MSGHEX\n");
            status = EXIT_BAD;
            continue;
        }
        uint8_t key[AES_KEY_BYTES];
        uint8_t msg[CMAC_TOOL_MSG_MAX];
        const long msg_len = (strcmp(msg_hex, "-") == 0) ? 0 : cli_parse_hex(msg_hex, msg, sizeof msg);
        if (cli_parse_hex(key_hex, key, sizeof key) != (long)AES_KEY_BYTES || msg_len < 0) {
            printf("error: bad hex\n");
            status = EXIT_BAD;
            continue;
        }
        uint8_t mac[CMAC_MAC_BYTES];
        if (cmac_init(&ctx, key) != BRAKE_OK || cmac_compute(&ctx, msg, (size_t)msg_len, mac) != BRAKE_OK) {
            printf("error: cmac\n");
            status = EXIT_BAD;
            continue;
        }
        for (size_t i = 0u; i < sizeof mac; i++) {
            printf("%02x", mac[i]);
        }
        printf("\n");
    }
    cmac_wipe(&ctx);
    return status;
}
