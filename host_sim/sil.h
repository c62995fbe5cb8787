/* SPDX-License-Identifier: MIT */
/*
 * Software-in-the-loop core shared by the sil CLI, the closed-loop tests and
 * the bench: one call runs a whole scenario (constant braking strength, with
 * or without the launch phase, or a drive cycle), stepping driver, sensors,
 * brake_ctrl_step() and the plant once per controller tick (calib->tick_us),
 * calling an optional per-tick callback, and fills a summary with the
 * energy figures and invariant counters.
 */
#ifndef SIL_H
#define SIL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "brake_ctrl.h"
#include "cycle.h"
#include "plant.h"

#define SIL_OK 0
#define SIL_ERR_PARAM (-2)
#define SIL_ERR_CALIB (-3)
#define SIL_ERR_CTRL (-4)
#define SIL_ERR_CALLBACK (-5)

#define SIL_SCENARIO_BRAKE_Z 0
#define SIL_SCENARIO_CYCLE 1

#define SIL_MAX_TIME_BRAKE_S 600.0   /* default cap of a constant-z run */
#define SIL_MU_DRY_DEFAULT 0.85      /* the papers' dry road (Ma 2020 Table 4 runs on 0.85): --mu's default on dry */
#define SIL_BOUND_ENV "SIL_BOUND"    /* =exact: the bound by bound_power_W every tick (sil_config_t.bound_exact) */
/* The rear force above curve I the judges tolerate is one step of the
 * pressure request (VCU_HYD_REQ carries whole kPa) on the larger axle gain
 * (sil_curve_i_tol_N): the controller cannot place the split finer than
 * that, on either axle. */
#define SIL_PRESSURE_STEP_KPA 1.0
/* UN ECE R13-H for M1 (distribution of braking between the axles): the front-before-rear lock order
 * holds from z = 0.15; below it an axle's adhesion utilisation k is bounded by
 * the minimum-braking line z >= 0.10 + 0.7 (k - 0.20). */
/* Wheel lock: turning below (1 - SIL_LOCK_SLIP) of the car's speed while
 * the car moves faster than SIL_LOCK_V_MIN_MPS (the ABS's own lower limit). */
#define SIL_LOCK_SLIP 0.9
#define SIL_LOCK_V_MIN_MPS 1.0
#define SIL_R13H_Z_ORDER 0.15
#define SIL_R13H_K_MIN 0.20          /* the line's adhesion at and below z = SIL_R13H_Z_MIN */
#define SIL_R13H_Z_MIN 0.10
#define SIL_R13H_K_COEFF 0.7
#define SIL_NAME_LEN 256
/* A cycle run did not follow its cycle when it drove more than
 * SIL_TRACE_SHORTFALL_MAX_PCT of the target distance short, or its speed
 * missed the target by more than SIL_TRACE_MISS_RMS_MAX_MPS RMS: both limits
 * are the product owner's, so that a run whose car cannot drive its cycle
 * is not presented as a result for that cycle. */
#define SIL_TRACE_SHORTFALL_MAX_PCT 2.0
#define SIL_TRACE_MISS_RMS_MAX_MPS 1.0

/* Optional replacement of the in-process brake_ctrl_step call (the CAN links,
 * link.h): tick k's inputs in, the controller's outputs out. Returns 0, or
 * non-zero with a one-line reason in err to stop the run with SIL_ERR_CTRL. */
typedef int (*sil_ctrl_fn)(void *user, uint64_t tick, const brake_inputs_t *in, brake_outputs_t *out, char *err,
                           size_t err_len);

/* Sensor and actuator faults the SIL injects (sil --fault), the inputs side
 * of the diagnostics table (firmware/diag.h); CAN-level faults are the
 * links' (link.h). Sensor faults change what the controller is told;
 * actuator faults (inv-*, motor-*-gain, hyd-*-gain) change what the plant
 * delivers and tell the controller nothing (inv-* excepted: an inverter
 * reports its own fault). */
#define SIL_FAULT_NONE 0
#define SIL_FAULT_MCP_ZERO 1         /* master-cylinder pressure sensor reads 0 (pedal travel does not) */
#define SIL_FAULT_WHEEL_FL_ZERO 2    /* a wheel speed sensor drops out (reads 0): FL, FR, RL, RR */
#define SIL_FAULT_WHEEL_FR_ZERO 3
#define SIL_FAULT_WHEEL_RL_ZERO 4
#define SIL_FAULT_WHEEL_RR_ZERO 5
#define SIL_FAULT_INV_FRONT 6        /* front inverter faults: reports it and gives no torque */
#define SIL_FAULT_INV_REAR 7
#define SIL_FAULT_WHEEL_FL_STUCK 8   /* a wheel speed sensor frozen at its reading at T: FL, FR, RL, RR */
#define SIL_FAULT_WHEEL_FR_STUCK 9
#define SIL_FAULT_WHEEL_RL_STUCK 10
#define SIL_FAULT_WHEEL_RR_STUCK 11
#define SIL_FAULT_PEDAL_A_HIGH 12    /* brake pedal travel sensor reads full travel (1000 permille) */
#define SIL_FAULT_PEDAL_A_ZERO 13    /* brake pedal travel sensor reads 0 */
#define SIL_FAULT_MCP_GAIN 14        /* master-cylinder pressure reads VALUE x true (0..SIL_FAULT_GAIN_MAX) */
#define SIL_FAULT_MCP_OFFSET 15      /* master-cylinder pressure reads true + VALUE kPa */
#define SIL_FAULT_MOTOR_FRONT_GAIN 16 /* front motor delivers VALUE x its torque request */
#define SIL_FAULT_MOTOR_REAR_GAIN 17
#define SIL_FAULT_HYD_FRONT_GAIN 18  /* front wheel cylinders get VALUE x the pressure request */
#define SIL_FAULT_HYD_REAR_GAIN 19
#define SIL_FAULT_ACCEL_STUCK 20     /* longitudinal accelerometer frozen at its reading at T */
#define SIL_FAULT_PEDAL_B_HIGH 21    /* second brake pedal travel sensor reads full travel (1000 permille) */
#define SIL_FAULT_PEDAL_B_ZERO 22    /* second brake pedal travel sensor reads 0 */
/* A sensor wire open: its voltage leaves the range, it gives no reading
 * (BRAKE_SENSOR_INVALID; "signal not available" on the bus). */
#define SIL_FAULT_PEDAL_A_OPEN 23
#define SIL_FAULT_PEDAL_B_OPEN 24
#define SIL_FAULT_MCP_OPEN 25
#define SIL_FAULT_KINDS 26           /* number of SIL_FAULT_* ids, NONE included */
#define SIL_FAULT_NAMES                                                                                       \
    "mcp-zero, wheel-fl-zero, wheel-fr-zero, wheel-rl-zero, wheel-rr-zero, inv-front, inv-rear, "           \
    "wheel-fl-stuck, wheel-fr-stuck, wheel-rl-stuck, wheel-rr-stuck, pedal-a-high, pedal-a-zero, "          \
    "pedal-b-high, pedal-b-zero, pedal-a-open, pedal-b-open, mcp-open, "                                    \
    "mcp-gain=G, mcp-offset=KPA, motor-front-gain=G, motor-rear-gain=G, hyd-front-gain=G, hyd-rear-gain=G, " \
    "accel-stuck"
#define SIL_FAULTS_MAX 8             /* --fault options one run combines */
#define SIL_FAULT_SPEC_MAX 64        /* longest KIND[=VALUE]@T[:D] accepted */
#define SIL_FAULT_GAIN_MAX 10.0      /* largest gain VALUE (gains are >= 0) */
#define SIL_FAULT_OFFSET_MAX_KPA 20000.0 /* largest |VALUE| of mcp-offset */
#define SIL_FAULT_TIME_MAX_S 1e6     /* largest T and D */
#define SIL_FAULT_FOREVER_S 1e9      /* duration of a fault without D: to the end of any run */

typedef struct {
    int kind;                        /* SIL_FAULT_* */
    double value;                    /* gain (1) or offset (kPa) of the kinds that take one; NAN otherwise */
    double from_s;                   /* run time the fault starts */
    double to_s;                     /* and ends */
    double duration_s;               /* D as given; NAN: to the end (to_s = from_s + SIL_FAULT_FOREVER_S) */
} sil_fault_t;

/* SIL_FAULT_* of a name (without =VALUE), or -1. */
int sil_fault_kind(const char *name);

/* Name of SIL_FAULT_* kind (without =VALUE), or NULL for NONE and unknown ids. */
const char *sil_fault_name(int kind);

/* Parse spec "KIND[=VALUE]@T[:D]" (T >= 0 s, D > 0 s, both <= SIL_FAULT_TIME_MAX_S)
 * into *f. Returns SIL_OK, or SIL_ERR_PARAM with a one-line `<problem>` in err
 * (unknown kind, missing, extra or bad VALUE, bad time). */
int sil_fault_parse(const char *spec, sil_fault_t *f, char *err, size_t err_len);

/* What the SIL saw of one injected fault: the first diagnostic whose active
 * bit (brake_outputs_t.diag_active_mask) rose at or after the fault's start. */
typedef struct {
    int detected_id;                 /* DIAG_ID_*, or -1: none rose */
    double t_detect_s;               /* controller time of that tick; NAN when none */
    double curve_i_violation_actual_after_detect_s; /* curve_i_violation_actual_s counted from t_detect_s on */
} sil_fault_result_t;

/* Name of DIAG_ID_* id ("DIAG_ID_WHEEL_SPEED_LOST"), or NULL if unknown. */
const char *sil_diag_name(unsigned id);

typedef struct {
    const brake_calib_t *calib;      /* controller calibration (validated by brake_ctrl_init) */
    const plant_params_t *plant;     /* the plant's truth */
    const char *vehicle;             /* name for the summary */
    const char *calib_source;        /* the calibration's source for the summary (vehicle_load_t.source), or NULL */
    const char *strategy;            /* name of calib->strategy (SIL_STRATEGY_NAMES), or NULL */
    int scenario;                    /* SIL_SCENARIO_* */
    double z;                        /* constant-z: braking strength 0..1 */
    double v0_kmh;                   /* constant-z: speed at brake start */
    bool launch;                     /* constant-z: accelerate from rest to v0 first */
    double ramp_s;                   /* constant-z: pedal apply time (DRIVER_RAMP_S; 0 = step) */
    const cycle_t *cycle;            /* cycle scenario */
    const char *cycle_name;
    double mu;
    int tyre_model;                  /* PLANT_TYRE_MAGIC (0, the default) or PLANT_TYRE_MF52 */
    const char *surface;             /* road surface of the tyre's Magic Formula shape: "dry", "wet", "snow"
                                      * (sil_main puts its shape in the plant's tyre_B, _C, _E); NULL: dry */
    double mu_left;                  /* > 0: adhesion of the left wheels (FL, RL) instead of mu */
    double mu_right;                 /* > 0: adhesion of the right wheels (FR, RR) instead of mu */
    double soc0;                     /* 0..1 */
    bool battery_temp_set;           /* battery_temp_C given; else PLANT_BATTERY_TEMP_DEFAULT_C */
    double battery_temp_C;           /* initial pack and ambient temperature (plant_set_battery_temp) */
    bool motor_temp_set;             /* motor_temp_C given; else the coolant temperature */
    double motor_temp_C;             /* initial motor and inverter temperature (plant_set_motor_temp) */
    double grade_pct;
    double max_time_s;               /* <= 0: default (cycle length, or SIL_MAX_TIME_BRAKE_S) */
    double plant_substep_s;          /* <= 0: the plant's (PLANT_SUBSTEP_S, calm ticks PLANT_CALM_SUBSTEP_S);
                                        > 0: every tick in substeps of it (plant_set_substep) */
    bool with_bound;                 /* integrate the recovery bound (bound.h) */
    bool bound_exact;                /* the bound by the exact optimisation every tick, not the table
                                        (also with SIL_BOUND_ENV=exact in the environment; for checks) */
    sil_fault_t faults[SIL_FAULTS_MAX]; /* sensor/actuator faults to inject, in command-line order */
    size_t fault_count;              /* 0..SIL_FAULTS_MAX */
    bool link_demand_stop;           /* a demand-stop link fault (link.h) starts at link_demand_stop_tick */
    uint64_t link_demand_stop_tick;
    sil_ctrl_fn ctrl;                /* NULL: brake_ctrl_step in process; else the link's exchange */
    void *ctrl_user;
} sil_config_t;

/* What the per-tick callback sees: the controller's view and the truth. */
typedef struct {
    uint64_t tick;
    double now_s;                    /* controller time of this tick */
    const brake_inputs_t *in;
    const brake_outputs_t *out;
    const plant_t *plant;            /* state after the tick's plant_step */
    double speed_mps;                /* true speed after the tick */
    double decel_mps2;               /* true deceleration, + braking */
    double brake_force_front_N;      /* applied at the wheels by brakes + drivetrain, + braking */
    double brake_force_rear_N;
    double cmd_force_front_N;        /* the actuator requests as tyre forces (plant gains) */
    double cmd_force_rear_N;
    bool braking;                    /* run is in its braking phase (constant-z) or demand > 0 */
    double z_driver;                 /* the driver's braking strength this tick (sensors_pedals_t) */
} sil_tick_t;

/* Return 0 to continue, non-zero to stop the run with SIL_ERR_CALLBACK. */
typedef int (*sil_tick_fn)(const sil_tick_t *t, void *user);

typedef struct {
    int scenario;
    double z;
    double v0_kmh;
    double mu;
    double mu_left;                  /* adhesion of the left wheels (FL, RL) */
    double mu_right;                 /* adhesion of the right wheels (FR, RR) */
    double soc0;
    double grade_pct;
    bool launch;
    bool stopped;                    /* constant-z: reached DRIVER_STOP_MPS */
    double brake_start_s;
    double v_brake_start_mps;
    double kinetic_energy_J;         /* constant-z: 0.5 m v^2 at brake start; cycle: sum of KE decreases */
    double recovered_energy_J;       /* net battery terminal energy in while braking */
    double recovered_charge_J;       /* gross: charging part only */
    double recovery_pct;             /* recovered / kinetic_energy_J x 100 (the paper's figure on a stop) */
    /* Braking at the wheels (plant_energy_t wheel_braking_J / patch_braking_J,
     * whole run): the conventional (NREL FASTSim) recovery denominator, with
     * the rotating kinetic energy in it as it is in recovered_energy_J. */
    double wheel_braking_energy_J;
    double patch_braking_energy_J;   /* contact patches only, without the rotating part */
    double recovery_of_wheel_braking_pct; /* recovered_energy_J / wheel_braking_energy_J x 100 */
    /* Cycle runs only (NAN on constant-z runs), sampled at the end of every
     * tick, target from cycle_target at the same time: */
    double trace_miss_rms_mps;       /* RMS of (target - actual speed) over the run's duration */
    double trace_miss_max_mps;       /* largest |target - actual speed| */
    double distance_target_m;        /* cycle_distance_m over the run's duration */
    double distance_shortfall_pct;   /* 100 (target - driven) / target */
    bool cycle_followed;             /* within both SIL_TRACE_* limits (false on constant-z runs) */
    double bound_energy_J;           /* recovery bound (bound.h) integrated over the braking ticks */
    double recovery_vs_bound_pct;    /* recovered / bound x 100 */
    double friction_energy_J;        /* while braking */
    double stop_distance_m;          /* constant-z: brake start to stop; cycle: whole distance */
    double duration_s;               /* constant-z: brake start to stop; cycle: whole run */
    double curve_i_violation_s;      /* commanded rear above curve I; ticks with a wheel under ABS
                                      * slip control are not judged (the road sets the split) */
    double curve_i_violation_actual_s; /* applied forces (after lags), moving, sil_curve_i_tol_N */
    double r13h_violation_actual_s;  /* ... and the applied rear beyond the R13-H allowance too */
    double curve_i_excess_actual_max_N; /* largest applied rear force above curve I, moving */
    double curve_i_above_z_actual_max; /* highest applied strength (applied total / m g) with
                                        * the applied rear above curve I, moving, no ABS; 0 when
                                        * never above. R13-H allows above only below 0.15 */
    double r13h_violation_s;         /* commanded rear above both curve I and the R13-H rear
                                      * allowance (sil_r13h_rear_max_N): 0 for every rear limit */
    double max_abs_slip_front;
    double max_abs_slip_rear;
    double energy_balance_error_pct;
    double energy_residual_J;
    double soc_end;
    /* Thermal nodes (plant_t motor_temp_C, inverter_temp_C), [front, rear]:
     * the highest temperature of the run, the initial one included, and the
     * time with either inverter's regen torque thermally derated. */
    double motor_temp_max_C[PLANT_AXLES];
    double inverter_temp_max_C[PLANT_AXLES];
    double regen_derated_s;
    double regen_off_time_s;         /* last tick with regen torque commanded (-1: never) */
    double emergency_s;              /* time in BRAKE_MODE_EMERGENCY */
    double abs_active_s;             /* time with a wheel under ABS slip control */
    double wheel_lock_max_s;         /* longest spell of a wheel locked (SIL_LOCK_*) */
    double yaw_moment_max_Nm;        /* peak |yaw moment| of the left/right tyre force difference, braking */
    double decel_mean_mps2;          /* constant-z: (v at brake start - v at the end) / duration */
    double end_time_s;
    uint32_t diag_flags_seen;        /* OR of every tick's diag_flags */
    uint32_t diag_faults_seen;       /* OR of every tick's diag_active_mask (DIAG_ID_* bits) */
    uint64_t ticks;
    /* DRIVER_DEMAND lost: the first tick whose inputs carry BRAKE_LOST_DEMAND
     * or on which a demand-stop link fault starts (cfg->link_demand_stop);
     * the ECU's own inputs behind a link are not visible here, so the link
     * fault's start stands for them. */
    double t_demand_lost_s;          /* controller time of that tick; NAN: never lost */
    double traction_after_demand_loss_max_Nm; /* largest sum of the positive (traction) motor torque
                                      * commands on any tick from the first one at or after
                                      * t_demand_lost_s on which the controller reports the loss
                                      * (BRAKE_LOST_DEMAND in, DIAG_ID_DEMAND_LOST active out; behind
                                      * a link the timeout); 0 if never lost */
    sil_fault_result_t faults[SIL_FAULTS_MAX]; /* one per cfg->faults[i] */
    plant_energy_t energy;           /* whole run */
} sil_summary_t;

/* Run cfg to the end. Returns SIL_OK, or a negative SIL_ERR_* with a one-line
 * `<field>: <problem>` message in err. The summary is valid only on SIL_OK.
 * One run at a time per process: the bound's table (bound.h) is static. */
int sil_run(const sil_config_t *cfg, sil_tick_fn cb, void *user, sil_summary_t *summary, char *err,
            size_t err_len);

/* Strategy names of CALIB_STRATEGY_* (the SIL's --strategy and the summary). */
#define SIL_STRATEGY_NAMES "curve_i, efficiency, ideal_motor_first"

/* CALIB_STRATEGY_* of a strategy name, or -1 if unknown (or NULL). */
int sil_strategy_id(const char *name);

/* Largest rear axle force (N) R13-H allows beyond curve I at braking strength z
 * on plant p: 0 from z = SIL_R13H_Z_ORDER on; below it G (1 - s(z)) k_max(z)
 * with k_max = 0.20 + max(0, z - 0.10) / SIL_R13H_K_COEFF. Independent double
 * precision twin of firmware/strategy.h's strategy_rear_r13h_max_N. */
double sil_r13h_rear_max_N(const plant_params_t *p, double z);

/* Name of CALIB_STRATEGY_* id, or NULL if unknown. */
const char *sil_strategy_name(unsigned id);

/* Ideal (curve I) rear share of the total braking force at z, from the
 * plant's geometry: (a - z h_g) / L. */
double sil_curve_i_rear_share(const plant_params_t *p, double z);
/* Tolerance (N) of the curve-I and R13-H judges: SIL_PRESSURE_STEP_KPA on
 * the larger of the plant's two hydraulic gains. */
double sil_curve_i_tol_N(const plant_params_t *p);

#endif /* SIL_H */
