/* SPDX-License-Identifier: MIT */
/*
 * Entry of the STM32F405/407 VCU image (hal/cortexm/, called by its reset
 * handler): the application loop (app.h) on the calibration generated into
 * the image (calib_ma2020), served to a calibration tool over XCP on CAN
 * (app_xcp_start; its A2L is build/cortexm/vcu.a2l, `make a2l`, whose
 * addresses are vcu_app's). The board's start-up, sensor scaling and tick
 * live in hal/cortexm/; nothing here is board-specific.
 */
#include "app.h"
#include "calib_ma2020.h"

int main(void);

/* The GET_ID answer: the A2L's name (tools/gen_a2l.py). */
static const char vcu_a2l_name[] = "vcu";

/* Static: the ECU state stays off the 2 KiB stack budget; file scope: its
 * name is the A2L's symbol for every calibration and measurement address. */
static app_t vcu_app;

int main(void)
{
    if (app_init(&vcu_app, &calib_ma2020) == (int)BRAKE_OK) {
        /* Without XCP the controller keeps the linked calibration. */
        (void)app_xcp_start(&vcu_app, vcu_a2l_name, (uint32_t)(sizeof vcu_a2l_name - 1u));
        (void)app_run(&vcu_app); /* returns only if the board stopped ticking */
    }
    /* No watchdog kicks from here on: the safe state is reset with actuators off. */
    for (;;) {
    }
}
