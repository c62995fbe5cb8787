/* SPDX-License-Identifier: MIT */
/*
 * CMAC check image for qemu mps2-an386 (Cortex-M4): the firmware's AES-128
 * CMAC (firmware/aes.c, cmac.c, the same objects as the VCU's) on cases read
 * over semihosting, for tools/cmac_pil.py to compare with Python cryptography
 * and the host. Command line (qemu arg= items):
 *
 *   mac IN OUT   for each case of IN (key, length, message): its 16-byte MAC
 *                to OUT, and cmac_verify() of that MAC (whole, and with its
 *                first bit flipped) checked on the target; then the cost of
 *                an 8-byte message's MAC, verification and a key set-up
 *                with IN's first key, CMAC_PIL_COST_CALLS calls each, as
 *                SysTick counts on the console (instructions under -icount
 *                shift=0: one count per 40)
 *   once IN      one key set-up, one 8-byte MAC and one verification with
 *                IN's first key, each called from its own out-of-line
 *                function: run under an instruction trace, it gives their
 *                exact instruction counts (tools/cmac_pil.py)
 *
 * IN: header {magic CMAC_PIL_IN_MAGIC, version, count, record size}, then
 * count records {key[16], length (u32, <= CMAC_PIL_MSG_MAX), message
 * [CMAC_PIL_MSG_MAX]}; OUT: {magic CMAC_PIL_OUT_MAGIC, count}, then the MACs.
 * All little endian.
 */
#include <stddef.h>
#include <string.h>

#include "cmac.h"
#include "secoc.h"
#include "cortexm_regs.h"
#include "pil_io.h"
#include "semihost.h"
#include "startup.h"

const char *const pil_io_name = "cmac-pil";

#define CMAC_PIL_IN_MAGIC 0x43414D43u  /* "CMAC" */
#define CMAC_PIL_OUT_MAGIC 0x4F414D43u /* "CMAO" */
#define CMAC_PIL_VERSION 1u
#define CMAC_PIL_MSG_MAX 112u
#define CMAC_PIL_BLOCK 64u             /* records per semihosting read */
#define CMAC_PIL_COST_CALLS 1000u
#define CMAC_PIL_FRAME_BYTES 8u        /* one classic CAN payload */
#define CMAC_PIL_SECOC_ID 0x080u       /* DRIVER_DEMAND's identifier, for the SecOC cost */
_Static_assert(CMAC_PIL_FRAME_BYTES == SECOC_PAYLOAD_BYTES, "the SecOC payload is one classic frame");
#define CMAC_PIL_COST_TAG_bits 24u
#define CMAC_PIL_CMDLINE_LEN 512u
#define CMAC_PIL_ARGS_MAX 3u

typedef struct {
    uint8_t key[AES_KEY_BYTES];
    uint32_t len;
    uint8_t msg[CMAC_PIL_MSG_MAX];
} cmac_pil_case_t;

_Static_assert(sizeof(cmac_pil_case_t) == 132u, "record layout of tools/cmac_pil.py");

static cmac_pil_case_t cases[CMAC_PIL_BLOCK];
static uint8_t macs[CMAC_PIL_BLOCK][CMAC_MAC_BYTES];
static cmac_ctx_t ctx;
static char cmdline[CMAC_PIL_CMDLINE_LEN];

/* SysTick counts since t0 (a down counter, wraps at 2^24). */
static uint32_t elapsed(uint32_t t0)
{
    return (t0 - CM_SYST_CVR) & CM_SYST_MAX;
}

static void report(const char *name, uint32_t systick)
{
    semihost_puts("cost ");
    semihost_puts(name);
    semihost_puts(" ");
    pil_io_put_u32(CMAC_PIL_COST_CALLS);
    semihost_puts(" ");
    pil_io_put_u32(systick);
    semihost_puts("\n");
}

/* MAC, verification and key set-up of one 8-byte frame, CMAC_PIL_COST_CALLS
 * times each; kept out of line so the compiler cannot fold the calls. */
__attribute__((noinline)) static void measure_costs(const uint8_t key[AES_KEY_BYTES], const uint8_t *frame)
{
    uint8_t mac[CMAC_MAC_BYTES];
    uint8_t tag[CMAC_MAC_BYTES];
    (void)cmac_init(&ctx, key);
    (void)cmac_compute(&ctx, frame, CMAC_PIL_FRAME_BYTES, mac);
    (void)cmac_truncate(mac, CMAC_PIL_COST_TAG_bits, tag);
    pil_io_systick_free_run();
    uint32_t t0 = CM_SYST_CVR;
    for (uint32_t i = 0u; i < CMAC_PIL_COST_CALLS; i++) {
        (void)cmac_compute(&ctx, frame, CMAC_PIL_FRAME_BYTES, mac);
    }
    report("mac_8_bytes", elapsed(t0));
    t0 = CM_SYST_CVR;
    uint32_t bad = 0u;
    for (uint32_t i = 0u; i < CMAC_PIL_COST_CALLS; i++) {
        if (cmac_verify(&ctx, frame, CMAC_PIL_FRAME_BYTES, tag, CMAC_PIL_COST_TAG_bits) != BRAKE_OK) {
            bad++;
        }
    }
    report("verify_8_bytes_24_bits", elapsed(t0));
    t0 = CM_SYST_CVR;
    for (uint32_t i = 0u; i < CMAC_PIL_COST_CALLS; i++) {
        (void)cmac_init(&ctx, key);
    }
    report("init", elapsed(t0));
    if (bad != 0u) {
        pil_io_fail("cost loop: verification failed", NULL);
    }
}

/* Open a cases file and check its header; returns the handle, count in *count. */
static int32_t open_cases(const char *in_path, uint32_t *count)
{
    const int32_t hin = semihost_open(in_path, SEMIHOST_MODE_RB);
    if (hin < 0) {
        pil_io_fail("cannot open", in_path);
    }
    uint32_t hdr[4];
    pil_io_read_all(hin, hdr, sizeof hdr, in_path);
    if (hdr[0] != CMAC_PIL_IN_MAGIC || hdr[1] != CMAC_PIL_VERSION || hdr[3] != sizeof(cmac_pil_case_t)) {
        pil_io_fail("not a CMAC cases file of this version", in_path);
    }
    *count = hdr[2];
    return hin;
}

/* The 8-byte frame of the cost measurements, from the first case's key. */
static void cost_frame(const uint8_t key[AES_KEY_BYTES], uint8_t frame[CMAC_PIL_FRAME_BYTES])
{
    for (uint32_t i = 0u; i < CMAC_PIL_FRAME_BYTES; i++) {
        frame[i] = (uint8_t)(key[i] ^ 0x5Au);
    }
}

/* One call each, out of line: tools/cmac_pil.py counts the instructions from
 * the callee's entry to its return into these functions. The store to a
 * volatile after the call keeps the compiler from turning it into a tail
 * call, which would return past them. */
static volatile int measured_rc;
__attribute__((noinline)) static int measured_init(const uint8_t key[AES_KEY_BYTES])
{
    measured_rc = cmac_init(&ctx, key);
    return measured_rc;
}
__attribute__((noinline)) static int measured_mac(const uint8_t *frame, uint8_t mac[CMAC_MAC_BYTES])
{
    measured_rc = cmac_compute(&ctx, frame, CMAC_PIL_FRAME_BYTES, mac);
    return measured_rc;
}
__attribute__((noinline)) static int measured_verify(const uint8_t *frame, const uint8_t *tag)
{
    measured_rc = cmac_verify(&ctx, frame, CMAC_PIL_FRAME_BYTES, tag, CMAC_PIL_COST_TAG_bits);
    return measured_rc;
}

/* The SecOC layer on the same key and 8-byte payload: one secured frame's
 * trailer made (secoc_protect) and checked (secoc_verify), what the ECU does
 * per sent and per received frame with authentication on. */
static secoc_tx_t measured_tx;
static secoc_rx_t measured_rx;
__attribute__((noinline)) static int measured_protect(const uint8_t *payload, uint8_t trailer[SECOC_TRAILER_BYTES])
{
    measured_rc = secoc_protect(&ctx, &measured_tx, CMAC_PIL_SECOC_ID, payload, trailer);
    return measured_rc;
}
__attribute__((noinline)) static int measured_secoc_verify(const uint8_t *payload,
                                                           const uint8_t trailer[SECOC_TRAILER_BYTES])
{
    measured_rc = secoc_verify(&ctx, &measured_rx, CMAC_PIL_SECOC_ID, payload, trailer);
    return measured_rc;
}

static void cmd_once(const char *in_path)
{
    uint32_t count = 0u;
    const int32_t hin = open_cases(in_path, &count);
    if (count == 0u) {
        pil_io_fail("no cases", in_path);
    }
    pil_io_read_all(hin, cases, (uint32_t)sizeof(cmac_pil_case_t), in_path);
    semihost_close(hin);
    uint8_t frame[CMAC_PIL_FRAME_BYTES];
    uint8_t mac[CMAC_MAC_BYTES];
    uint8_t tag[CMAC_MAC_BYTES];
    cost_frame(cases[0].key, frame);
    if (measured_init(cases[0].key) != BRAKE_OK || measured_mac(frame, mac) != BRAKE_OK ||
        cmac_truncate(mac, CMAC_PIL_COST_TAG_bits, tag) != BRAKE_OK || measured_verify(frame, tag) != BRAKE_OK) {
        pil_io_fail("once: cmac failed", NULL);
    }
    uint8_t trailer[SECOC_TRAILER_BYTES];
    secoc_tx_sync(&measured_tx, 0u);
    secoc_rx_sync(&measured_rx, 0u);
    if (measured_protect(frame, trailer) != BRAKE_OK || measured_secoc_verify(frame, trailer) != BRAKE_OK) {
        pil_io_fail("once: secoc failed", NULL);
    }
}

static void cmd_mac(const char *in_path, const char *out_path)
{
    uint32_t count = 0u;
    const int32_t hin = open_cases(in_path, &count);
    const int32_t hout = semihost_open(out_path, SEMIHOST_MODE_WB);
    if (hout < 0) {
        pil_io_fail("cannot create", out_path);
    }
    const uint32_t oh[2] = {CMAC_PIL_OUT_MAGIC, count};
    pil_io_write_all(hout, oh, sizeof oh, out_path);
    uint8_t first_key[AES_KEY_BYTES];
    uint8_t frame[CMAC_PIL_FRAME_BYTES];
    for (uint32_t done = 0u; done < count;) {
        const uint32_t n = (count - done < CMAC_PIL_BLOCK) ? count - done : CMAC_PIL_BLOCK;
        pil_io_read_all(hin, cases, n * (uint32_t)sizeof(cmac_pil_case_t), in_path);
        if (done == 0u) {
            memcpy(first_key, cases[0].key, sizeof first_key);
            cost_frame(first_key, frame);
        }
        for (uint32_t k = 0u; k < n; k++) {
            const cmac_pil_case_t *c = &cases[k];
            if (c->len > CMAC_PIL_MSG_MAX) {
                pil_io_fail("message too long", in_path);
            }
            if (cmac_init(&ctx, c->key) != BRAKE_OK || cmac_compute(&ctx, c->msg, c->len, macs[k]) != BRAKE_OK) {
                pil_io_fail("cmac failed", NULL);
            }
            uint8_t flipped[CMAC_MAC_BYTES];
            memcpy(flipped, macs[k], sizeof flipped);
            flipped[0] ^= 0x80u;
            if (cmac_verify(&ctx, c->msg, c->len, macs[k], CMAC_TAG_MAX_bits) != BRAKE_OK ||
                cmac_verify(&ctx, c->msg, c->len, flipped, CMAC_TAG_MIN_bits) != BRAKE_ERR_CRYPTO_MAC) {
                pil_io_fail("cmac_verify disagrees with cmac_compute", NULL);
            }
        }
        pil_io_write_all(hout, macs, n * (uint32_t)CMAC_MAC_BYTES, out_path);
        done += n;
    }
    semihost_close(hin);
    semihost_close(hout);
    if (count > 0u) {
        measure_costs(first_key, frame);
    }
}

/* Split cmdline in place at spaces; returns the number of words. */
int main(void)
{
    const char *argv[CMAC_PIL_ARGS_MAX] = {NULL, NULL, NULL};
    if (semihost_cmdline(cmdline, sizeof cmdline) != SEMIHOST_OK) {
        pil_io_fail("no semihosting command line", NULL);
    }
    const uint32_t argc = pil_io_split_args(cmdline, argv, CMAC_PIL_ARGS_MAX);
    if (argc == 3u && strcmp(argv[0], "mac") == 0) {
        cmd_mac(argv[1], argv[2]);
    } else if (argc == 2u && strcmp(argv[0], "once") == 0) {
        cmd_once(argv[1]);
    } else {
        pil_io_fail("usage", "mac IN OUT | once IN");
    }
    semihost_exit(true);
}
