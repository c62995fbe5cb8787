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
 * board-specific. A calibration tool reaches the running calibration over XCP
 * on CAN (app_xcp_start; its A2L is build/cortexm/vcu.a2l, `make a2l`, whose
 * addresses are vcu_app's).
 */
#include "app.h"

/* The calibration sector's brake_calib_t (the linker's --defsym). */
extern const brake_calib_t vcu_calib;

int main(void);

/* The GET_ID answer: the A2L's name (tools/gen_a2l.py). */
static const char vcu_a2l_name[] = "vcu";

/* Static: the ECU state stays off the 2 KiB stack budget; file scope: its
 * name is the A2L's symbol for every calibration and measurement address. */
static app_t vcu_app;

int main(void)
{
    if (app_init(&vcu_app, &vcu_calib) == (int)BRAKE_OK) {
        /* Without XCP the controller keeps the linked calibration. */
        (void)app_xcp_start(&vcu_app, vcu_a2l_name, (uint32_t)(sizeof vcu_a2l_name - 1u));
        (void)app_run(&vcu_app); /* returns only if the board stopped ticking */
    }
    /* No watchdog kicks from here on: the safe state is reset with actuators
     * off (a calibration that failed its start-up check included: app.h). */
    for (;;) {
    }
}
