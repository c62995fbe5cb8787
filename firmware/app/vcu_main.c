/* SPDX-License-Identifier: MIT */
/*
 * Entry of the STM32F405/407 VCU image (hal/cortexm/, called by its reset
 * handler): the application loop (app.h) on the calibration generated into
 * the image (calib_ma2020). The board's start-up, sensor scaling and tick
 * live in hal/cortexm/; nothing here is board-specific.
 */
#include "app.h"
#include "calib_ma2020.h"

int main(void);

int main(void)
{
    static app_t app; /* static: the ECU state stays off the 2 KiB stack budget */
    if (app_init(&app, &calib_ma2020) == (int)BRAKE_OK) {
        (void)app_run(&app); /* returns only if the board stopped ticking */
    }
    /* No watchdog kicks from here on: the safe state is reset with actuators off. */
    for (;;) {
    }
}
