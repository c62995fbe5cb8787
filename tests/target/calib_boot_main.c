/* SPDX-License-Identifier: MIT */
/*
 * build/host/calib_boot: the VCU image's start-up (app_init, firmware/app/)
 * on the bytes of a calibration sector, on the fake board of tests/fakes/:
 * what the image would do with that sector at reset. For
 * tests/tools/test_calib_sector.py, which cuts the sector out of vcu.elf.
 *   calib_boot FILE   ->  one line:
 *   fault=<ok|magic|layout|length|crc> rc=<app_init> push_through=<0|1>
 *   exec_active=<0|1> exec_latched=<0|1> calib_invalid=<0|1> tick_started=<n> kicks=<n>
 * Exit 0 when the line was printed, 2 on unreadable input.
 */
#include <stdio.h>

#include "app.h"
#include "brake_io.h"
#include "diag.h"
#include "fake_hal.h"

static const char *const fault_names[] = {"ok", "magic", "layout", "length", "crc"};

int main(int argc, char **argv)
{
    if (argc != 2) {
        fputs("usage: calib_boot FILE\n", stderr);
        return 2;
    }
    FILE *f = fopen(argv[1], "rb");
    static brake_calib_t calib;
    if (f == NULL || fread(&calib, 1u, sizeof calib, f) != sizeof calib) {
        fprintf(stderr, "calib_boot: cannot read %zu bytes from %s\n", sizeof calib, argv[1]);
        if (f != NULL) {
            (void)fclose(f);
        }
        return 2;
    }
    (void)fclose(f);
    fake_hal_reset();
    static app_t app;
    const int rc = app_init(&app, &calib);
    const unsigned fault = app.calib_fault;
    printf("fault=%s rc=%d push_through=%d exec_active=%d exec_latched=%d calib_invalid=%d tick_started=%u kicks=%u\n",
           fault < sizeof fault_names / sizeof fault_names[0] ? fault_names[fault] : "?", rc,
           app.out.hyd_push_through ? 1 : 0, (app.out.diag_active_mask & DIAG_BIT(DIAG_ID_EXEC)) != 0u ? 1 : 0,
           (app.out.diag_latched_mask & DIAG_BIT(DIAG_ID_EXEC)) != 0u ? 1 : 0,
           (app.out.diag_flags & BRAKE_DIAG_CALIB_INVALID) != 0u ? 1 : 0, (unsigned)fake_hal.tick_start_calls,
           (unsigned)fake_hal.kicks);
    return 0;
}
