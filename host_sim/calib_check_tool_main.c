/* SPDX-License-Identifier: MIT */
/*
 * build/host/calib_check_tool: the firmware's own checks of a calibration
 * (firmware/calib_check.h) on the bytes of one brake_calib_t, for the
 * generator (tools/gen_tables.py runs it on every calibration it compiles,
 * so a value the firmware would refuse is refused where it is written) and
 * for a dump of the VCU image's calibration sector. Usage:
 *   calib_check_tool FILE      (FILE: sizeof(brake_calib_t) bytes, '-' for stdin)
 * One line on stdout, first failure only:
 *   ok                          image and contents accepted      exit 0
 *   image magic|layout|length|crc   calib_check_image failed     exit 1
 *   field OFFSET                calib_check_field refused the member at
 *                               byte OFFSET of brake_calib_t     exit 1
 *   error: <reason>             unreadable input or wrong size   exit 2
 * The struct is read byte for byte, as the firmware holds it in flash.
 */
#include <stdio.h>
#include <string.h>

#include "brake_calib.h"
#include "calib_check.h"

#define EXIT_REFUSED 1
#define EXIT_BAD 2

static const char *image_fault_name(uint8_t fault)
{
    switch (fault) {
    case CALIB_IMAGE_MAGIC:
        return "magic";
    case CALIB_IMAGE_LAYOUT:
        return "layout";
    case CALIB_IMAGE_LENGTH:
        return "length";
    default:
        return "crc";
    }
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fputs("error: usage: calib_check_tool FILE (the bytes of one brake_calib_t, - for stdin)\n", stdout);
        return EXIT_BAD;
    }
    FILE *f = (strcmp(argv[1], "-") == 0) ? stdin : fopen(argv[1], "rb");
    if (f == NULL) {
        printf("error: cannot open %s\n", argv[1]);
        return EXIT_BAD;
    }
    static brake_calib_t calib;
    unsigned char extra;
    const size_t got = fread(&calib, 1u, sizeof calib, f);
    const size_t more = fread(&extra, 1u, 1u, f);
    if (f != stdin) {
        (void)fclose(f);
    }
    if (got != sizeof calib || more != 0u) {
        printf("error: expected %zu bytes (sizeof(brake_calib_t)), got %s%zu\n", sizeof calib,
               more != 0u ? "more than " : "", got);
        return EXIT_BAD;
    }
    const uint8_t fault = calib_check_image(&calib);
    if (fault != CALIB_IMAGE_OK) {
        printf("image %s\n", image_fault_name(fault));
        return EXIT_REFUSED;
    }
    uint32_t at = CALIB_CHECK_FIELD_NONE;
    if (calib_check_field(&calib, &at) != BRAKE_OK) {
        printf("field %u\n", (unsigned)at);
        return EXIT_REFUSED;
    }
    puts("ok");
    return 0;
}
