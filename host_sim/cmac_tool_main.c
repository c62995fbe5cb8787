/* SPDX-License-Identifier: MIT */
/*
 * build/host/cmac_tool: the firmware's AES-128 CMAC (firmware/cmac.h) on the
 * command line, for tests/tools/test_cmac_cross.py to compare with Python
 * cryptography. Reads lines on stdin, one answer line each on stdout:
 *   KEY32 MSGHEX   ->  32 hex digits, the 16-byte MAC of MSGHEX under KEY32
 * KEY32 is 32 hex digits; MSGHEX is 0..CMAC_TOOL_MSG_MAX bytes in hex, "-"
 * for the empty message. A bad line gives `error: <reason>` and exit status 2
 * at the end.
 */
#include <stdio.h>
#include <string.h>

#include "cmac.h"

#define LINE_MAX_LEN 1024
#define CMAC_TOOL_MSG_MAX 256u
#define EXIT_BAD 2

static int hex_nibble(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

/* Parse the hex string s into at most max bytes of out; the byte count, or -1. */
static long parse_hex(const char *s, uint8_t *out, size_t max)
{
    const size_t n = strlen(s);
    if ((n % 2u) != 0u || n / 2u > max) {
        return -1;
    }
    for (size_t i = 0u; i < n / 2u; i++) {
        const int hi = hex_nibble(s[2u * i]);
        const int lo = hex_nibble(s[2u * i + 1u]);
        if (hi < 0 || lo < 0) {
            return -1;
        }
        out[i] = (uint8_t)((hi << 4) | lo);
    }
    return (long)(n / 2u);
}

int main(void)
{
    static cmac_ctx_t ctx;
    char line[LINE_MAX_LEN];
    int status = 0;
    while (fgets(line, sizeof line, stdin) != NULL) {
        line[strcspn(line, "\r\n")] = '\0';
        char *key_hex = strtok(line, " \t");
        char *msg_hex = strtok(NULL, " \t");
        if (key_hex == NULL || msg_hex == NULL || strtok(NULL, " \t") != NULL) {
            printf("error: expected KEY32 MSGHEX\n");
            status = EXIT_BAD;
            continue;
        }
        uint8_t key[AES_KEY_BYTES];
        uint8_t msg[CMAC_TOOL_MSG_MAX];
        const long msg_len = (strcmp(msg_hex, "-") == 0) ? 0 : parse_hex(msg_hex, msg, sizeof msg);
        if (parse_hex(key_hex, key, sizeof key) != (long)AES_KEY_BYTES || msg_len < 0) {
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
