/* SPDX-License-Identifier: MIT */
/*
 * Entry of the STM32F405/407 VCU image (hal/cortexm/, called by its reset
 * handler): the application loop (app.h) on the calibration in the image's
 * calibration sector (hal/cortexm/stm32f405.ld). Which calibration that is
 * the build decides (`make target VEHICLE=NAME`: the generated calib_NAME,
 * linked alone into the sector and named vcu_calib with --defsym), so the
 * code is the same for every vehicle and the sector can be flashed on its
 * own (`make flash-cal`). app_init checks the sector at start (magic,
 * layout version, length, CRC-32) before anything runs. The board's
 * start-up, sensor scaling and tick live in hal/cortexm/; nothing here is
 * board-specific.
 */
#include "app.h"

/* The calibration sector's brake_calib_t (the linker's --defsym). */
extern const brake_calib_t vcu_calib;

int main(void);

int main(void)
{
    static app_t app; /* static: the ECU state stays off the 2 KiB stack budget */
    if (app_init(&app, &vcu_calib) == (int)BRAKE_OK) {
        (void)app_run(&app); /* returns only if the board stopped ticking */
    }
    /* No watchdog kicks from here on: the safe state is reset with actuators
     * off (a calibration that failed its start-up check included: app.h). */
    for (;;) {
    }
}
