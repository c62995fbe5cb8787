/* SPDX-License-Identifier: MIT */
/*
 * Hydraulic pressure monitor: where the ESC reports its brake circuit
 * pressures (calib->hyd_feedback CALIB_HYD_FEEDBACK_CIRCUIT, ESC_HYD_PRESSURE
 * decoded into brake_inputs_t.hyd_circuit_*_kPa), this module predicts each
 * circuit's pressure from the controller's own requests through the model
 * the rest of the controller uses for the hydraulics (first order with
 * calib->hyd_tau_us, at most calib->hyd_pressure_rate_kPa_per_s), and reports
 * each circuit whose measured pressure lies outside the band around that
 * prediction: a modulator that builds more or less pressure than asked.
 * The sensors sit upstream of the ABS inlet valves, so slip control, which
 * only lowers a wheel's pressure below its circuit's, is not seen and needs
 * no model. Under push-through the circuits follow the driver's
 * master-cylinder pressure (the request is then that pressure); while the
 * demand frame is timed out, or the pressure sensor is outvoted, that
 * reading is not the circuits', so nothing is judged and the model restarts
 * from the measurement. A frame of transport skew is
 * allowed (the prediction of this tick or of the last one may hold); a tick
 * without a new pressure frame is not judged (BRAKE_PRESSURE_UNKNOWN_kPa).
 * Called by monitor_step() (the check) and monitor_report() (the requests
 * that leave this tick); the debounce and latch are the diagnostics
 * table's (DIAG_ID_HYD_PRESSURE).
 */
#ifndef HYD_MON_H
#define HYD_MON_H

#include <stdbool.h>
#include <stdint.h>

#include "brake_calib.h"
#include "brake_io.h"

/* Band around the prediction. Absolute part: the accuracy of an ESC
 * circuit pressure sensor, assumed at +-1.5 % of a 20 MPa span over
 * temperature (the class of piezoresistive brake-pressure sensors; to be
 * replaced by the data sheet of the part fitted), plus the 1 kPa CAN step.
 * Relative part: the model error of a first-order lag standing for the
 * modulator's pressure control (its own tolerance and that of the lag and
 * rate it is calibrated with), taken as 10 % of the predicted pressure.
 * A modulator giving half or 1.5 times its request leaves the band once
 * the wrong pressure exceeds 300 kPa + 10 %: from about 750 kPa of request
 * (0.5 x 750 = 375 > 300 + 37.5) on; below that the lost force is less
 * than 0.35 kN on either calibration's front axle. */
#define HYD_MON_BAND_ABS_kPa 300
#define HYD_MON_BAND_REL_q15 3277 /* 0.10 */

/* Circuit bits of hyd_mon_check's result. */
#define HYD_MON_FRONT (1u << 0)
#define HYD_MON_REAR (1u << 1)
#define HYD_MON_CIRCUITS 2u

typedef struct {
    int32_t cmd_kPa[HYD_MON_CIRCUITS];   /* pressure requests that left last tick (front, rear) */
    int32_t model_kPa[HYD_MON_CIRCUITS]; /* predicted circuit pressure */
    bool push_through;                   /* last tick's outputs pushed the driver's pressure through */
} hyd_mon_t;

/* Reset s: no request, no pressure. */
void hyd_mon_init(hyd_mon_t *s);

/* One step of the modulator model: model_kPa moved toward cmd_kPa over
 * dt_us, first order with calib->hyd_tau_us (1 - exp(-x) as 2x/(2+x), at
 * most 1; the step rounded away from zero so the model reaches the
 * request), the step at most calib->hyd_pressure_rate_kPa_per_s x dt;
 * 64-bit intermediates, saturated. */
int32_t hyd_mon_lag_kPa(const brake_calib_t *calib, int32_t model_kPa, int32_t cmd_kPa, uint32_t dt_us);

/* True if measured_kPa lies outside the band around the predictions
 * [lo_kPa, hi_kPa] (either bound in either order), see HYD_MON_BAND_*. */
bool hyd_mon_deviates(int32_t lo_kPa, int32_t hi_kPa, int32_t measured_kPa);

/* Advance the model by dt_us and judge this tick's measured circuit
 * pressures: HYD_MON_FRONT / _REAR bits of the circuits outside the band;
 * 0 on a vehicle without feedback. mcp_trusted: the master-cylinder
 * pressure sensor is not outvoted (vote.h); pushed through, an untrusted
 * one is not judged against. */
uint8_t hyd_mon_check(const brake_calib_t *calib, hyd_mon_t *s, const brake_inputs_t *in, bool mcp_trusted,
                      uint32_t dt_us);

/* Keep the pressure requests this tick sends (out's; with one circuit,
 * CALIB_HYD_FIXED, the check takes the front one for both) and whether
 * they are pushed through, for the next tick's check. */
void hyd_mon_commit(hyd_mon_t *s, const brake_outputs_t *out);

#endif /* HYD_MON_H */
