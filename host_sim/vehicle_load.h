/* SPDX-License-Identifier: MIT */
/*
 * Vehicle selection for the host SIL, once at start-up: a NAME from the
 * generated registry (tables/generated/vehicles.h), a calibration image
 * (`.cal`, the text `tools/gen_tables.py --image` writes), or a calibration
 * source file, which is compiled into a temporary image by running the
 * generator (python: $BRAKE_PYTHON, else <root>/build/venv/bin/python3 if
 * present, else python3; <root> = the checkout, see vehicle_load_root()).
 * Whatever the route, brake_ctrl_init() and plant_init() must accept the
 * result. Called by the SIL runners and build/host/bench at start-up.
 */
#ifndef VEHICLE_LOAD_H
#define VEHICLE_LOAD_H

#include <stddef.h>
#include <stdio.h>

#include "brake_calib.h"
#include "plant_params.h"

#define VEHICLE_LOAD_OK 0
#define VEHICLE_LOAD_ERR_NOT_FOUND (-1)
#define VEHICLE_LOAD_ERR_FORMAT (-2)
#define VEHICLE_LOAD_ERR_GENERATOR (-3)
#define VEHICLE_LOAD_ERR_REJECTED (-4)

#define VEHICLE_LOAD_NAME_LEN 256
#define VEHICLE_LOAD_LINE_MAX 8192   /* longest image line (16 doubles in repr) is ~400 chars */
#define VEHICLE_LOAD_MAX_FIELDS 256  /* calib + plant fields together */
#define VEHICLE_LOAD_GEN_ERR_MAX 2048 /* generator stderr kept */
#define VEHICLE_LOAD_PATH_LEN 4096    /* checkout root and the paths built on it */

#define VEHICLE_LOAD_SETS_MAX 32       /* --set overrides passed to the generator */
#define VEHICLE_LOAD_SOURCE_LEN 1024   /* vehicle_load_t.source, overrides included */

typedef struct {
    brake_calib_t calib;
    plant_params_t plant;
    char name[VEHICLE_LOAD_NAME_LEN]; /* registry name or the path given */
    char source[VEHICLE_LOAD_SOURCE_LEN]; /* the calibration's source: tables/NAME.toml for a registry name,
                                         * else the path given; " --set K=V" appended per override */
} vehicle_load_t;

/* Resolve name_or_path into *v. Returns VEHICLE_LOAD_OK or a negative
 * VEHICLE_LOAD_ERR_* with one line `<file>[:<line>]: <key>: <problem>` in err.
 * Every route checks the result as the VCU does at start (calib_check_image:
 * magic, layout version, length, CRC-32: a hand-edited image is refused)
 * and with brake_ctrl_init; a refusal names the field (calib_check_field). */
int vehicle_load(const char *name_or_path, vehicle_load_t *v, char *err, size_t err_len);

/* As vehicle_load with n overrides sets[i] = "section.key=VALUE" (sil --set;
 * keys as in the TOML), which the generator applies and checks: a registry
 * NAME is compiled from <root>/tables/NAME.toml, a source path as given; a
 * .cal image takes none (VEHICLE_LOAD_ERR_FORMAT). n = 0 is vehicle_load. */
int vehicle_load_with(const char *name_or_path, const char *const *sets, size_t n, vehicle_load_t *v, char *err,
                      size_t err_len);

/* The checkout's root folder into buf[n]: $BRAKE_ROOT if set, else the
 * nearest folder above the running executable (/proc/self/exe) holding
 * tools/gen_tables.py. Returns VEHICLE_LOAD_OK or VEHICLE_LOAD_ERR_NOT_FOUND. */
int vehicle_load_root(char *buf, size_t n);

/* The Python the host programs run their tools with (the generator, the
 * MDF 4 converter): $BRAKE_PYTHON, else <root>/build/venv/bin/python3 when
 * present (written into buf[n]), else "python3". */
const char *vehicle_load_python(const char *root, char *buf, size_t n);

/* Parse a calibration image at image_path; errors name shown_path (the
 * source the image came from). Every field exactly once, counts and ranges
 * checked against calib_field_table. */
int vehicle_load_image(const char *image_path, const char *shown_path, vehicle_load_t *v, char *err,
                       size_t err_len);

/* As vehicle_load_image, from an open stream f (not closed here; the
 * fuzz target tests/fuzz/fuzz_calib_image.c feeds it from memory). */
int vehicle_load_image_stream(FILE *f, const char *shown_path, vehicle_load_t *v, char *err, size_t err_len);

/* After a tool changed calibration fields on purpose (--strategy,
 * --hydraulic, --rear-limit), make v->calib.crc32 match them again; the
 * loaded calibration carries the generator's CRC, which the application
 * checks (app_init). */
void vehicle_load_reseal(vehicle_load_t *v);

#endif /* VEHICLE_LOAD_H */
