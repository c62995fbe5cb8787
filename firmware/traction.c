/* SPDX-License-Identifier: MIT */
#include "traction.h"

#include "diag.h"
#include "fxp.h"
#include "limit.h"
#include "mode.h"
#include "torque_mon.h"

bool traction_demand_lost(const brake_inputs_t *in, uint32_t diag_active_mask)
{
    return (in->inputs_lost_mask & (BRAKE_LOST_DEMAND | BRAKE_LOST_DEMAND_OVERDUE)) != 0u ||
           (diag_reactions(diag_active_mask) & DIAG_REACT_TRACTION_OFF) != 0u;
}

int32_t traction_torque_mNm(int32_t accel_permille, int32_t envelope_mNm, bool fault)
{
    if (fault) {
        return 0;
    }
    const int32_t a = fxp_clamp_i32(accel_permille, 0, TRACTION_PEDAL_FULL_permille);
    return fxp_muldiv_round_sat(a, envelope_mNm, TRACTION_PEDAL_FULL_permille);
}

int32_t traction_zeroing_mNm(int32_t model_mNm, uint32_t tau_us, uint32_t dt_us, int32_t envelope_mNm)
{
    if (model_mNm <= 0) {
        return 0;
    }
    return fxp_max_i32(torque_mon_zeroing_mNm(model_mNm, tau_us, dt_us), -fxp_max_i32(envelope_mNm, 0));
}

void traction_tick(const brake_calib_t *calib, const brake_inputs_t *in, brake_tick_t *t)
{
    t->trac_front_mNm = 0;
    t->trac_rear_mNm = 0;
    /* The accelerator travel held from the last DRIVER_DEMAND frame is no
     * longer the driver's: no drive torque from the tick the frame is
     * overdue (before the timeout, so the inverter's torque lag has decayed
     * when the timeout is declared and the car does not speed up after it)
     * until the frames are back and DEMAND_LOST has healed, so a flapping
     * link cannot pulse traction. The brake side waits for the timeout
     * (one lost frame is tolerated) and then holds and pushes through
     * (pushthru.h). */
    if (traction_demand_lost(in, t->diag_active_mask)) {
        /* The inverter's torque lags its request (torque_mon.h): a drive
         * torque that is only cut keeps accelerating the car for about
         * three lags, past the timeout. A request of the opposite sign takes
         * the modelled torque to 0 within one tick, within the motor's
         * envelope; once it is 0 the request is 0 too. Braking torque is
         * the brake side's (hold, push-through). */
        t->trac_front_mNm = traction_zeroing_mNm(t->motor_model_front_mNm, calib->motor_tau_us, t->dt_us,
                                                 limit_envelope_front_mNm(calib, in->motor_speed_front_rpm));
        t->trac_rear_mNm = traction_zeroing_mNm(t->motor_model_rear_mNm, calib->motor_tau_us, t->dt_us,
                                                limit_envelope_rear_mNm(calib, in->motor_speed_rear_rpm));
        return;
    }
    if (t->mode == BRAKE_MODE_DRIVE) {
        t->trac_front_mNm = traction_torque_mNm(in->accel_pedal_permille,
                                                limit_envelope_front_mNm(calib, in->motor_speed_front_rpm),
                                                in->motor_fault_front ||
                                                    (t->diag_active_mask & DIAG_BIT(DIAG_ID_TORQUE_FRONT)) != 0u);
        t->trac_rear_mNm = traction_torque_mNm(in->accel_pedal_permille,
                                               limit_envelope_rear_mNm(calib, in->motor_speed_rear_rpm),
                                               in->motor_fault_rear ||
                                                   (t->diag_active_mask & DIAG_BIT(DIAG_ID_TORQUE_REAR)) != 0u);
    }
}
