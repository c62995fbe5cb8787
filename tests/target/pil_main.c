/* SPDX-License-Identifier: MIT */
/*
 * Processor-in-the-loop image for qemu mps2-an386 (Cortex-M4): the same
 * firmware objects as the VCU, driven from recorded input vectors read over
 * semihosting (formats in pil_format.h). Command line (qemu arg= items):
 *
 *   run IN OUT WORST     init from IN's calibration, brake_ctrl_step() per
 *                        recorded tick, outputs to OUT; the PIL_WORST_MAX
 *                        ticks with the highest SysTick cost (meaningful
 *                        under -icount) with their state before the step to
 *                        WORST
 *   replay IN WORST OUT  restore each WORST state and step it once more,
 *                        outputs to OUT: run under an instruction trace, it
 *                        gives each worst tick's exact instruction count
 *
 * Files move in blocks of PIL_BLOCK_TICKS records: one semihosting trap per
 * block, not per byte.
 */
#include <stddef.h>
#include <string.h>

#include "brake_ctrl.h"
#include "cortexm_regs.h"
#include "pil_format.h"
#include "pil_io.h"
#include "semihost.h"
#include "startup.h"

const char *const pil_io_name = "pil";

#define PIL_BLOCK_TICKS 512u
#define PIL_INPUT_MAX 128u  /* bytes per input record accepted */
#define PIL_CMDLINE_LEN 1024u
#define PIL_ARGS_MAX 4u

typedef struct {
    uint32_t tick;
    uint32_t cost_systick;     /* SysTick counts the step took (25 MHz; 40 instr each under -icount shift=0) */
    brake_ctrl_t state;        /* before the step */
    brake_inputs_t in;
} pil_worst_t;

static brake_calib_t calib;   /* one address for run and replay: snapshots point at it */
static brake_ctrl_t ctrl;
static uint8_t in_block[PIL_BLOCK_TICKS * sizeof(brake_inputs_t)];
static int32_t out_block[PIL_BLOCK_TICKS * PIL_OUT_WORDS];
static pil_worst_t worst[PIL_WORST_MAX];
static uint32_t worst_n;
static char cmdline[PIL_CMDLINE_LEN];

_Static_assert(sizeof(brake_inputs_t) <= PIL_INPUT_MAX, "input record too large");

/* Kept out of line so the caller's address range brackets the step in an
 * instruction trace (tools/pil.py counts from the entry of brake_ctrl_step
 * to the return into this function). */
__attribute__((noinline)) static void measured_step(brake_ctrl_t *st, const brake_inputs_t *in,
                                                     brake_outputs_t *out, uint32_t *cost)
{
    const uint32_t t0 = CM_SYST_CVR;
    const int rc = brake_ctrl_step(st, in, out);
    const uint32_t t1 = CM_SYST_CVR;
    *cost = (t0 - t1) & CM_SYST_MAX; /* down counter, wraps at 2^24 */
    if (rc != BRAKE_OK) {
        pil_io_fail("brake_ctrl_step failed", NULL);
    }
}

/* Header and calibration of an inputs file; leaves h at the first record. */
static int32_t open_inputs(const char *path, pil_in_header_t *hdr)
{
    const int32_t h = semihost_open(path, SEMIHOST_MODE_RB);
    if (h < 0) {
        pil_io_fail("cannot open", path);
    }
    pil_io_read_all(h, hdr, sizeof *hdr, path);
    if (hdr->magic != PIL_IN_MAGIC || hdr->version != PIL_VERSION) {
        pil_io_fail("not a PIL inputs file of this version", path);
    }
    if (hdr->calib_size != sizeof(brake_calib_t) || hdr->input_size != sizeof(brake_inputs_t)) {
        pil_io_fail("struct sizes differ from the host's (layout mismatch)", path);
    }
    pil_io_read_all(h, &calib, sizeof calib, path);
    const uint32_t pad = (4u - (uint32_t)(sizeof calib % 4u)) % 4u;
    if (pad != 0u) {
        uint8_t skip[4];
        pil_io_read_all(h, skip, pad, path);
    }
    if (brake_ctrl_init(&ctrl, &calib) != BRAKE_OK) {
        pil_io_fail("calibration rejected by brake_ctrl_init", path);
    }
    return h;
}

static void keep_worst(uint32_t tick, uint32_t cost, const brake_ctrl_t *before, const brake_inputs_t *in)
{
    uint32_t slot = worst_n;
    if (worst_n == PIL_WORST_MAX) {
        slot = 0u;
        for (uint32_t i = 1u; i < PIL_WORST_MAX; i++) {
            if (worst[i].cost_systick < worst[slot].cost_systick) {
                slot = i;
            }
        }
        if (cost <= worst[slot].cost_systick) {
            return;
        }
    } else {
        worst_n++;
    }
    worst[slot].tick = tick;
    worst[slot].cost_systick = cost;
    worst[slot].state = *before;
    worst[slot].in = *in;
}

static void write_out_header(int32_t h, uint32_t ticks, const char *path)
{
    const pil_out_header_t oh = {PIL_OUT_MAGIC, PIL_VERSION, PIL_OUT_WORDS, ticks};
    pil_io_write_all(h, &oh, sizeof oh, path);
}

static void cmd_run(const char *in_path, const char *out_path, const char *worst_path)
{
    pil_in_header_t hdr;
    const int32_t hin = open_inputs(in_path, &hdr);
    const int32_t hout = semihost_open(out_path, SEMIHOST_MODE_WB);
    if (hout < 0) {
        pil_io_fail("cannot create", out_path);
    }
    write_out_header(hout, hdr.ticks, out_path);
    pil_io_systick_free_run();
    uint32_t max_cost = 0u;
    for (uint32_t done = 0u; done < hdr.ticks;) {
        const uint32_t n = hdr.ticks - done < PIL_BLOCK_TICKS ? hdr.ticks - done : PIL_BLOCK_TICKS;
        pil_io_read_all(hin, in_block, n * (uint32_t)sizeof(brake_inputs_t), in_path);
        for (uint32_t k = 0u; k < n; k++) {
            brake_inputs_t in;
            brake_outputs_t out;
            memcpy(&in, &in_block[k * sizeof(brake_inputs_t)], sizeof in);
            const brake_ctrl_t before = ctrl;
            uint32_t cost = 0u;
            measured_step(&ctrl, &in, &out, &cost);
            pil_pack_outputs(&out, &out_block[k * PIL_OUT_WORDS]);
            keep_worst(done + k, cost, &before, &in);
            if (cost > max_cost) {
                max_cost = cost;
            }
        }
        pil_io_write_all(hout, out_block, n * PIL_OUT_WORDS * (uint32_t)sizeof(int32_t), out_path);
        done += n;
    }
    semihost_close(hin);
    semihost_close(hout);
    const int32_t hw = semihost_open(worst_path, SEMIHOST_MODE_WB);
    if (hw < 0) {
        pil_io_fail("cannot create", worst_path);
    }
    const uint32_t wh[4] = {PIL_WORST_MAGIC, PIL_VERSION, worst_n, (uint32_t)sizeof(pil_worst_t)};
    pil_io_write_all(hw, wh, sizeof wh, worst_path);
    pil_io_write_all(hw, worst, worst_n * (uint32_t)sizeof(pil_worst_t), worst_path);
    semihost_close(hw);
    semihost_puts("pil: ");
    semihost_puts(hdr.label);
    semihost_puts(": ");
    pil_io_put_u32(hdr.ticks);
    semihost_puts(" ticks stepped, max step cost ");
    pil_io_put_u32(max_cost);
    semihost_puts(" SysTick counts\n");
}

static void cmd_replay(const char *in_path, const char *worst_path, const char *out_path)
{
    pil_in_header_t hdr;
    semihost_close(open_inputs(in_path, &hdr));
    const int32_t hw = semihost_open(worst_path, SEMIHOST_MODE_RB);
    if (hw < 0) {
        pil_io_fail("cannot open", worst_path);
    }
    uint32_t wh[4];
    pil_io_read_all(hw, wh, sizeof wh, worst_path);
    if (wh[0] != PIL_WORST_MAGIC || wh[1] != PIL_VERSION || wh[2] > PIL_WORST_MAX ||
        wh[3] != sizeof(pil_worst_t)) {
        pil_io_fail("not a worst-tick file of this image", worst_path);
    }
    worst_n = wh[2];
    pil_io_read_all(hw, worst, worst_n * (uint32_t)sizeof(pil_worst_t), worst_path);
    semihost_close(hw);
    const int32_t hout = semihost_open(out_path, SEMIHOST_MODE_WB);
    if (hout < 0) {
        pil_io_fail("cannot create", out_path);
    }
    write_out_header(hout, worst_n, out_path);
    pil_io_systick_free_run();
    for (uint32_t i = 0u; i < worst_n; i++) {
        brake_outputs_t out;
        uint32_t cost = 0u;
        ctrl = worst[i].state;
        measured_step(&ctrl, &worst[i].in, &out, &cost);
        pil_pack_outputs(&out, &out_block[i * PIL_OUT_WORDS]);
    }
    pil_io_write_all(hout, out_block, worst_n * PIL_OUT_WORDS * (uint32_t)sizeof(int32_t), out_path);
    semihost_close(hout);
}

/* Split cmdline in place at spaces; returns the number of words. */
int main(void)
{
    const char *argv[PIL_ARGS_MAX] = {NULL, NULL, NULL, NULL};
    if (semihost_cmdline(cmdline, sizeof cmdline) != SEMIHOST_OK) {
        pil_io_fail("no semihosting command line", NULL);
    }
    const uint32_t argc = pil_io_split_args(cmdline, argv, PIL_ARGS_MAX);
    if (argc == 4u && strcmp(argv[0], "run") == 0) {
        cmd_run(argv[1], argv[2], argv[3]);
    } else if (argc == 4u && strcmp(argv[0], "replay") == 0) {
        cmd_replay(argv[1], argv[2], argv[3]);
    } else {
        pil_io_fail("usage", "run IN OUT WORST | replay IN WORST OUT");
    }
    semihost_exit(true);
}
