/* SPDX-License-Identifier: MIT */
/*
 * build/host/pil_record: runs one SIL scenario (same options and defaults as
 * build/host/sil) and records, for processor-in-the-loop, every tick's
 * brake_inputs_t together with the calibration the run used (inputs file)
 * and the host build's brake_outputs_t (outputs file); formats in
 * hal/cortexm/pil_format.h. Both files are written to *.tmp and renamed.
 * Errors: one line `pil_record: <what>: <problem>`, exit status 2.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "cycle.h"
#include "driver.h"
#include "pil_format.h"
#include "sil.h"
#include "vehicle_load.h"

#define EXIT_USAGE 2
#define ERR_LEN 1024
#define PATH_LEN 4096
#define STRATEGY_ID_MAX 255.0

static const char usage[] =
    "usage: pil_record --inputs FILE --outputs FILE [--label L] [--strategy NAME --strategy-id N]\n"
    "                  [--vehicle NAME|FILE] [--mu MU] [--soc0 SOC]\n"
    "                  (--brake-z Z [--v0-kmh V] [--launch] [--ramp-s S] | --cycle FILE)\n"
    "Runs the SIL scenario and records every tick's controller inputs (with the\n"
    "calibration) and the host controller's outputs for the PIL comparison.\n"
    "--strategy-id is the CALIB_STRATEGY_* value written into the calibration\n"
    "copy; --strategy the name handed to the SIL.\n";

static cycle_t cycle_store;
static vehicle_load_t vehicle_store;

typedef struct {
    FILE *in_f;
    FILE *out_f;
    uint32_t ticks;
    bool io_error;
} rec_ctx_t;

static int fail(const char *msg)
{
    fprintf(stderr, "pil_record: %s\n", msg);
    return EXIT_USAGE;
}

static int on_tick(const sil_tick_t *t, void *user)
{
    rec_ctx_t *c = user;
    int32_t words[PIL_OUT_WORDS];
    pil_pack_outputs(t->out, words);
    if (fwrite(t->in, sizeof *t->in, 1, c->in_f) != 1 || fwrite(words, sizeof words, 1, c->out_f) != 1) {
        c->io_error = true;
        return 1;
    }
    c->ticks++;
    return 0;
}

static bool write_headers(rec_ctx_t *c, const brake_calib_t *calib, const char *label)
{
    pil_in_header_t ih = {
        .magic = PIL_IN_MAGIC,
        .version = PIL_VERSION,
        .calib_size = (uint32_t)sizeof *calib,
        .input_size = (uint32_t)sizeof(brake_inputs_t),
        .ticks = c->ticks,
        .tick_us = calib->tick_us,
        .label = {0},
    };
    snprintf(ih.label, sizeof ih.label, "%s", label);
    static const uint8_t zero[4] = {0, 0, 0, 0};
    const size_t pad = (4u - sizeof *calib % 4u) % 4u;
    pil_out_header_t oh = {PIL_OUT_MAGIC, PIL_VERSION, PIL_OUT_WORDS, c->ticks};
    return fseek(c->in_f, 0L, SEEK_SET) == 0 && fwrite(&ih, sizeof ih, 1, c->in_f) == 1 &&
           fwrite(calib, sizeof *calib, 1, c->in_f) == 1 && (pad == 0u || fwrite(zero, pad, 1, c->in_f) == 1) &&
           fseek(c->out_f, 0L, SEEK_SET) == 0 && fwrite(&oh, sizeof oh, 1, c->out_f) == 1;
}

int main(int argc, char **argv)
{
    char err[ERR_LEN];
    const char *vehicle = "ma2020";
    const char *strategy = "curve_i";
    const char *cycle_path = NULL;
    const char *in_path = NULL;
    const char *out_path = NULL;
    const char *label = "run";
    double z = NAN;
    double v0_kmh = 80.0;
    double mu = 0.85;
    double soc0 = 0.40;
    double ramp_s = DRIVER_RAMP_S;
    double strategy_id = -1.0;
    bool launch = false;

    for (int i = 1; i < argc; i++) {
        const char *opt = argv[i];
        if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) {
            fputs(usage, stdout);
            return 0;
        }
        if (strcmp(opt, "--launch") == 0) {
            launch = true;
            continue;
        }
        const char *str_opts[] = {"--vehicle", "--strategy", "--cycle", "--inputs", "--outputs", "--label"};
        const char **str_dst[] = {&vehicle, &strategy, &cycle_path, &in_path, &out_path, &label};
        const char *num_opts[] = {"--brake-z", "--v0-kmh", "--mu", "--soc0", "--ramp-s", "--strategy-id"};
        double *num_dst[] = {&z, &v0_kmh, &mu, &soc0, &ramp_s, &strategy_id};
        bool known = false;
        for (size_t k = 0; k < sizeof str_opts / sizeof str_opts[0] && !known; k++) {
            if (strcmp(opt, str_opts[k]) == 0) {
                if (i + 1 >= argc) {
                    snprintf(err, sizeof err, "%s: needs a value", opt);
                    return fail(err);
                }
                *str_dst[k] = argv[++i];
                known = true;
            }
        }
        for (size_t k = 0; k < sizeof num_opts / sizeof num_opts[0] && !known; k++) {
            if (strcmp(opt, num_opts[k]) == 0) {
                if (i + 1 >= argc || !cli_parse_double(argv[i + 1], num_dst[k])) {
                    snprintf(err, sizeof err, "%s: needs a finite number", opt);
                    return fail(err);
                }
                i++;
                known = true;
            }
        }
        if (!known) {
            snprintf(err, sizeof err, "%.80s: unknown option (see --help)", opt);
            return fail(err);
        }
    }
    if (in_path == NULL || out_path == NULL) {
        return fail("--inputs/--outputs: both files are required");
    }
    if ((cycle_path != NULL) == !isnan(z)) {
        return fail("--brake-z: give exactly one of --brake-z and --cycle");
    }
    if (strategy_id != -1.0 && !(strategy_id >= 0.0 && strategy_id <= STRATEGY_ID_MAX &&
                                 strategy_id == floor(strategy_id))) {
        return fail("--strategy-id: must be a whole number 0..255");
    }
    if (strlen(in_path) >= PATH_LEN - 8u || strlen(out_path) >= PATH_LEN - 8u) {
        return fail("--inputs: path too long");
    }
    if (vehicle_load(vehicle, &vehicle_store, err, sizeof err) != VEHICLE_LOAD_OK) {
        return fail(err);
    }
    if (strategy_id >= 0.0) {
        vehicle_store.calib.strategy = (uint8_t)strategy_id;
        vehicle_load_reseal(&vehicle_store);
    }
    sil_config_t cfg = {
        .calib = &vehicle_store.calib,
        .plant = &vehicle_store.plant,
        .vehicle = vehicle_store.calib.name[0] != '\0' ? vehicle_store.calib.name : vehicle,
        .strategy = strategy,
        .scenario = cycle_path != NULL ? SIL_SCENARIO_CYCLE : SIL_SCENARIO_BRAKE_Z,
        .z = z,
        .v0_kmh = v0_kmh,
        .launch = launch,
        .ramp_s = ramp_s,
        .cycle = NULL,
        .cycle_name = cycle_path,
        .mu = mu,
        .soc0 = soc0,
    };
    if (cycle_path != NULL) {
        if (cycle_load(cycle_path, &cycle_store, err, sizeof err) != CYCLE_OK) {
            return fail(err);
        }
        cfg.cycle = &cycle_store;
    }
    char in_tmp[PATH_LEN];
    char out_tmp[PATH_LEN];
    snprintf(in_tmp, sizeof in_tmp, "%s.tmp", in_path);
    snprintf(out_tmp, sizeof out_tmp, "%s.tmp", out_path);
    rec_ctx_t ctx = {0};
    ctx.in_f = fopen(in_tmp, "wb");
    ctx.out_f = fopen(out_tmp, "wb");
    if (ctx.in_f == NULL || ctx.out_f == NULL) {
        snprintf(err, sizeof err, "%.900s: cannot create (%s)", ctx.in_f == NULL ? in_tmp : out_tmp, strerror(errno));
        if (ctx.in_f != NULL) {
            fclose(ctx.in_f);
        }
        if (ctx.out_f != NULL) {
            fclose(ctx.out_f);
        }
        (void)unlink(in_tmp);
        (void)unlink(out_tmp);
        return fail(err);
    }
    /* Placeholder headers first; the real ones (with the tick count) at the end. */
    bool ok = write_headers(&ctx, &vehicle_store.calib, label);
    sil_summary_t s;
    int rc = ok ? sil_run(&cfg, on_tick, &ctx, &s, err, sizeof err) : SIL_OK;
    ok = ok && rc == SIL_OK && !ctx.io_error && write_headers(&ctx, &vehicle_store.calib, label);
    ok = (fclose(ctx.in_f) == 0) && ok;
    ok = (fclose(ctx.out_f) == 0) && ok;
    if (ok) {
        ok = rename(in_tmp, in_path) == 0 && rename(out_tmp, out_path) == 0;
    }
    if (!ok) {
        (void)unlink(in_tmp);
        (void)unlink(out_tmp);
        (void)unlink(in_path);
        if (rc != SIL_OK && !ctx.io_error) {
            return fail(err);
        }
        snprintf(err, sizeof err, "%.900s: cannot write the recording", in_path);
        return fail(err);
    }
    printf("pil_record: %s: %u ticks, recovered %.2f kJ (%.2f %%)\n", label, (unsigned)ctx.ticks,
           s.recovered_energy_J / 1e3, s.recovery_pct);
    return 0;
}
