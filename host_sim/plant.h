/* SPDX-License-Identifier: MIT */
/*
 * Plant simulator: longitudinal body with load transfer, four wheels with a
 * Magic-Formula tyre, one motor per axle behind a gear and an open
 * differential, inverters, a hydraulic friction brake and the battery pack,
 * in SI doubles from plant_params_t. The SIL calls plant_step() once per
 * controller tick with the actuator requests; the plant integrates
 * substeps inside it and keeps a full energy account.
 *
 * Numerics: substep 1 ms by default (5 per 5 ms controller tick), and one
 * substep of the whole tick (PLANT_CALM_SUBSTEP_S) when the tick is calm
 * (plant_tick_is_calm): no wheel under ABS, every wheel's slip within
 * PLANT_CALM_SLIP, far below the tyre's peak, where the tyre slope is
 * positive and the wheel's semi-implicit update below is stable and smooth
 * at any step, settled hydraulics and no motor at its envelope's cut-off
 * (lags and thermal decays are exact exponentials of the step). Recovery,
 * stopping distance and the energy figures agree with a uniform 0.125 ms
 * substep to within 0.1 pp and 0.2 % (tests/sim/test_sil_table4.c checks a
 * stop, tests/sim/test_plant_convergence.py UDDS and NYCC). The wheel spin equation is stiff at low speed
 * (tyre slip stiffness B C D r^2 / (v J) grows as 1/v), so each wheel is
 * advanced semi-implicitly: the tyre force is linearised in the wheel speed
 * (positive slope only; a falling slope past the peak stays explicit) and
 * the linear part is solved implicitly, which is unconditionally stable. The
 * force is linearised in the body speed too, and the body's change over the
 * substep is solved implicitly with the wheels' response to it: the slip
 * does not lag the body by a substep.
 * Slip uses max(|v|, PLANT_V_FLOOR_MPS) as denominator so it stays finite at
 * standstill. The friction brake never reverses a wheel: when a wheel would
 * cross zero it is held at 0 with the friction torque needed (static
 * friction up to the brake's capacity).
 * Every power term is integrated with the mid-substep velocities and the
 * very forces used in the update, so the energy balance closes to rounding.
 * The rotor inertia J_m ratio^2 is lumped onto the axle's two wheels, half
 * each (exact while the two wheels turn alike, as on a uniform road).
 * Known limit: below the slip floor the tyre acts as a viscous contact, so a
 * car held by its brakes on a grade creeps at m g sin / (sum mu Fz B C /
 * v_floor), 1.6 mm/s on 5 % for ma2020.
 * Inverters stay active at zero torque (as at speed in field weakening): the
 * shaft torque follows the request and the motor's iron and mechanical
 * losses are drawn from the battery, P_e = T w + losses, so a run without
 * regen ends with a small net battery discharge.
 * Heat: each motor (winding and stator) and each inverter (power module) is
 * one lumped node over a thermal resistance to the coolant (thermal.h),
 * heated by exactly the motor and inverter losses of the energy account;
 * the losses themselves do not depend on temperature. Each inverter derates
 * its available regen torque (its report and what its motor delivers) by the
 * lower of its motor's and its own factor; drive torque is not derated.
 */
#ifndef PLANT_H
#define PLANT_H

#include <stdbool.h>

#include "plant_params.h"

#define PLANT_OK 0
#define PLANT_ERR_NULL (-1)
#define PLANT_ERR_PARAM (-2)

#define PLANT_AXLES 2
#define PLANT_AXLE_FRONT 0
#define PLANT_AXLE_REAR 1
#define PLANT_WHEELS 4            /* FL, FR, RL, RR as in brake_ctrl.h */

#define PLANT_SUBSTEP_S 0.001     /* default integration substep (plant_set_substep) */
#define PLANT_SUBSTEP_MAX_S 0.005 /* the longest substep plant_set_substep takes: one 5 ms tick */
#define PLANT_CALM_SUBSTEP_S 0.005 /* substep of a calm tick (plant_tick_is_calm): the whole 5 ms tick */
#define PLANT_CALM_SLIP 0.05      /* a calm tick's largest |slip|: under a third of the dry tyre's peak
                                     slip (0.18 for mf_B 10, mf_C 1.9, mf_E 0.97), past which ABS acts */
#define PLANT_CALM_DP_KPA 200.0   /* a calm tick's hydraulics: every circuit within this of its request
                                     and every wheel of its circuit (a 40 ms lag then moves < 25 kPa) */
#define PLANT_CALM_ENV_END_SHARE 0.99 /* a calm tick's motors turn at most this share of the envelope's
                                         last speed, where its torque cuts to 0 */
#define PLANT_V_FLOOR_MPS 0.5     /* slip denominator floor */
#define PLANT_TYRE_MAGIC 0        /* plant_set_tyre_model: the Magic Formula at mu F_z (the default) */
#define PLANT_TYRE_MF52 1         /* ... with MF 5.2's load sensitivity and relaxation length */
#define PLANT_TYRE_SHARE_MIN 0.05 /* floor of the load sensitivity's peak and stiffness shares (a backstop
                                     for loads far off the tyre's nominal one) */
#define PLANT_V_ROLL_MPS 0.05     /* rolling resistance fades in linearly below this speed */
/* Pack temperature range the model accepts (sil --battery-temp-c): the
 * automotive -40 .. 60 degC ambient range; the default is the temperature
 * the resistances are quoted at in the shipped calibrations. */
#define PLANT_BATTERY_TEMP_MIN_C (-40.0)
#define PLANT_BATTERY_TEMP_MAX_C 60.0
#define PLANT_BATTERY_TEMP_DEFAULT_C 25.0
#define PLANT_KELVIN_OFFSET 273.15
/* Initial motor and inverter temperatures the model accepts (sil
 * --motor-temp-c): from the automotive -40 degC cold soak to 200 degC, above
 * every derating limit (such a part gives no regen until it cools). */
#define PLANT_MOTOR_TEMP_MIN_C (-40.0)
#define PLANT_MOTOR_TEMP_MAX_C 200.0
#define PLANT_CLUTCH_OPEN_NM 0.05 /* front clutch of a CVT path opens below this torque with none asked */

/* Actuator requests for one tick, SI. */
typedef struct {
    double motor_torque_req_Nm[PLANT_AXLES];   /* shaft torque, > 0 drive, < 0 regen */
    double hyd_pressure_req_kPa[PLANT_AXLES];  /* wheel-cylinder pressure requests */
    bool hyd_push_through;                     /* isolation valves open: both circuits follow driver_mcp_kPa */
    double driver_mcp_kPa;                     /* the driver's master-cylinder pressure (the foot's, not a sensor's) */
    unsigned abs_active_mask;                  /* bit i: wheel i's ABS valves hold it to abs_cap_kPa[i] */
    double abs_cap_kPa[PLANT_WHEELS];
} plant_cmd_t;

/* Energy account, J, integrated every substep (all >= 0 except grade, chem). */
typedef struct {
    double ke_trans_init_J;
    double ke_rot_init_J;        /* wheels + rotors (lumped) */
    double ke_trans_J;           /* current */
    double ke_rot_J;
    double chem_out_J;           /* OCV x I while discharging */
    double chem_in_J;            /* OCV x I while charging */
    double battery_loss_J;       /* I^2 R */
    double inverter_loss_J;
    double motor_loss_J;
    double gear_loss_J;
    double rotor_gear_loss_J;    /* of gear_loss_J, the part on the rotors' inertia torque: not a term of
                                  * the balance, and negative where the rotor's own energy spares the gear
                                  * the motor's torque */
    double friction_brake_J;
    double tyre_slip_J;
    double aero_J;
    double rolling_J;
    double grade_J;              /* potential energy gained (negative downhill) */
    double terminal_in_J;        /* net battery terminal energy in (V I, I > 0 charging) */
    double terminal_charge_J;    /* gross: only the charging part */
    /* Braking at the wheels, for the conventional recovery figure; not terms
     * of the balance. Per substep, with P_patch = sum of tyre fx x v_mid (the
     * tractive power at the contact patches, + propelling) and P_rot the rate
     * of change of the rotating kinetic energy (wheels and lumped rotors):
     * patch_braking_J integrates max(0, -P_patch), wheel_braking_J
     * max(0, -(P_patch + P_rot)), the braking the wheel assemblies must take
     * (as NREL FASTSim's wheel power, which adds the tyre inertia power to the
     * tractive power). P_patch + P_rot = hub power - tyre slip loss, so a
     * coasting wheel with no torque counts nothing. */
    double patch_braking_J;
    double wheel_braking_J;
} plant_energy_t;

/* Factors of plant_step that depend only on the substep length and a few
 * parameters: computed once per tick, or reused from the last tick. */
typedef struct {
    double dt;
    double alpha_h;  /* hydraulic first-order lag factor */
    double alpha_v;  /* ABS valve first-order lag factor */
    double alpha_m;  /* motor torque lag factor */
    double cos_t;    /* road grade */
    double sin_t;
    double decay_motor[PLANT_AXLES]; /* thermal nodes' step decay (thermal_decay) */
    double decay_inverter;
    double jw[PLANT_WHEELS];         /* wheel inertia with its half of the axle's rotor reflected
                                      * (wheel_inertia): what the rotating kinetic energy counts */
    double wheel_per_dt[PLANT_WHEELS]; /* the wheel's own inertia / dt */
    double rotor_per_dt[PLANT_WHEELS]; /* half the axle's rotor inertia reflected through the gear,
                                        * 0.5 J_m G^2 / dt: it sits behind the gear's efficiency */
} plant_substep_k_t;

#define PLANT_MEMO_K_FINE 0  /* memo slot of the substep's factors */
#define PLANT_MEMO_K_CALM 1  /* and of the calm substep's */
#define PLANT_MEMO_K_SLOTS 2
#define PLANT_MEMO_K_KEYS 15 /* inputs of plant_substep_k_t: dt, 3 time constants, grade, 3 x (R, C),
                                wheel and rotor inertia, 2 gear ratios */

/* Memos of the hot path (plant.c): each value depends only on its keys and
 * is reused while the keys are bitwise the same, so a run gives the very
 * numbers it gives when everything is recomputed. plant_init clears them. */
typedef struct {
    bool k_valid[PLANT_MEMO_K_SLOTS];    /* [PLANT_MEMO_K_FINE] for the substep, [PLANT_MEMO_K_CALM] the calm one */
    double k_key[PLANT_MEMO_K_SLOTS][PLANT_MEMO_K_KEYS];
    plant_substep_k_t k[PLANT_MEMO_K_SLOTS];
    bool r_valid;                        /* cell resistance temperature factor */
    double r_temp_C;
    double r_activation_K;
    double r_ref_temp_C;
    double r_factor;
    bool cvt_valid;                      /* CVT efficiency at its ratio (front_path_factor) */
    double cvt_key[4];                   /* ratio, peak, underdrive and overdrive drops */
    double cvt_e;
    double mf_tyre[3];                   /* B, C, E the Magic Formula entries below were computed with */
    bool mf_valid[PLANT_WHEELS];         /* Magic Formula and its slope at the wheel's last slip */
    double mf_slip[PLANT_WHEELS];
    double mf_b[PLANT_WHEELS];           /* ... and stiffness factor (the wheel load's) */
    double mf[PLANT_WHEELS];
    double mf_slope[PLANT_WHEELS];
    int env_segment[PLANT_AXLES];        /* envelope segment of the axle's last motor speed (a search hint) */
} plant_memo_t;

typedef struct {
    const plant_params_t *p;
    double mu[PLANT_WHEELS];             /* per-wheel adhesion (split-mu ready) */
    double grade_rad;
    double time_s;

    double v_mps;                        /* true vehicle speed */
    double x_m;
    double accel_mps2;                   /* last substep's dv/dt */
    double w_radps[PLANT_WHEELS];
    double slip[PLANT_WHEELS];           /* (w r - v) / max(|v|, floor) */
    int tyre_model;                      /* PLANT_TYRE_MAGIC or PLANT_TYRE_MF52 (plant_set_tyre_model) */
    double slip_tyre[PLANT_WHEELS];      /* PLANT_TYRE_MF52: the transient slip the tyre force follows,
                                          * lagging slip over the relaxation length (plant_params.h) */
    double fx_N[PLANT_WHEELS];           /* tyre force on the body, + forward */
    double axle_wheel_accel_radps2[PLANT_AXLES]; /* mean angular acceleration of the axle's wheels over the
                                                  * last substep: the direction of the power through the
                                                  * gear once the rotor's inertia torque is counted */
    double fz_N[PLANT_WHEELS];
    double brake_torque_Nm[PLANT_WHEELS];/* friction torque actually applied, + opposes forward */

    double motor_torque_Nm[PLANT_AXLES]; /* actual shaft torque */
    double motor_speed_radps[PLANT_AXLES];
    double motor_power_W[PLANT_AXLES];   /* electrical, + drawn */
    double regen_avail_Nm[PLANT_AXLES];  /* inverter's report: envelope and current limit, x thermal_derate */
    /* Lumped thermal nodes (host_sim/thermal.h), heated by the motor loss and
     * the inverter loss of the energy account, cooled to p->coolant_temp_C. */
    double motor_temp_C[PLANT_AXLES];    /* winding and stator */
    double inverter_temp_C[PLANT_AXLES]; /* power module */
    double thermal_derate[PLANT_AXLES];  /* 0..1: the lower of motor's and inverter's derating */
    double hyd_pressure_kPa[PLANT_AXLES];   /* circuit pressure of each axle */
    double wheel_pressure_kPa[PLANT_WHEELS];/* toward min(circuit, cap) when its ABS acts, else toward the circuit,
                                               at most the valves' apply / release rate */
    double axle_brake_force_N[PLANT_AXLES]; /* brakes + drivetrain at the wheels, + braking */

    double soc;
    double battery_current_A;            /* + charging */
    double battery_voltage_V;            /* terminal */
    double battery_ocv_V;
    double battery_temp_C;               /* lumped pack temperature */
    double ambient_temp_C;               /* what the pack exchanges heat with */
    double inverter_current_A[PLANT_AXLES]; /* DC, + drawn from the battery */

    /* Actuator faults (sil --fault): delivered / requested, 1 when healthy
     * (plant_init). The motor gain acts behind the inverter's own limits (the
     * inverter believes it delivers the request), before the motor's torque
     * envelope; the hydraulic gain scales an axle's circuit pressure request
     * (in PLANT_HYD_FIXED mode too), before the pressure limit. */
    double motor_torque_gain[PLANT_AXLES];
    double hyd_pressure_gain[PLANT_AXLES];

    plant_energy_t e;
    double substep_s;                    /* integration substep, PLANT_SUBSTEP_S unless set */
    double calm_substep_s;               /* of a calm tick: PLANT_CALM_SUBSTEP_S, or substep_s once set */
    plant_memo_t memo;
} plant_t;

/* Check params and set the vehicle rolling at v0_mps (wheels and rotors
 * matching, no torque), battery at soc0 (0..1), uniform mu, grade in %.
 * Returns PLANT_OK, PLANT_ERR_NULL or PLANT_ERR_PARAM. */
/* Change the integration substep (0 < substep_s <= PLANT_SUBSTEP_MAX_S) of every tick,
 * calm or not, for convergence checks: the run is integrated uniformly.
 * Returns PLANT_OK, PLANT_ERR_NULL or PLANT_ERR_PARAM. */
int plant_set_substep(plant_t *pl, double substep_s);

/* The tyre model of the run (plant_init: PLANT_TYRE_MAGIC): PLANT_TYRE_MAGIC,
 * the Magic Formula of tyre_B, _C, _E with peak mu F_z and the force at the
 * wheel's slip, or PLANT_TYRE_MF52, which adds MF 5.2's load sensitivity and
 * longitudinal relaxation length (plant_params.h). Returns PLANT_OK,
 * PLANT_ERR_NULL or PLANT_ERR_PARAM (an unknown model, or MF 5.2 without a
 * nominal load or a relaxation length in the parameters). */
int plant_set_tyre_model(plant_t *pl, int model);

/* The tyre of params p at wheel load fz_N under model (PLANT_TYRE_*): its
 * peak as a share of mu F_z, its Magic Formula stiffness factor, and the
 * share of the way from the transient slip to the wheel's slip that a
 * substep of dt_s at speed vd_mps takes (1: no relaxation). */
void plant_tyre_at_load(const plant_params_t *p, int model, double fz_N, double vd_mps, double dt_s,
                        double *peak_share, double *b, double *lam);

/* True when the next plant_step under cmd may take the calm substep: no
 * wheel under ABS, every wheel's slip (as the plant defines it) within
 * PLANT_CALM_SLIP, no motor within 1 % of its envelope's last speed, and the
 * hydraulics settled (PLANT_CALM_DP_KPA). plant_step keeps the calm substep
 * only if the tick ends calm as well. */
bool plant_tick_is_calm(const plant_t *pl, const plant_cmd_t *cmd);

int plant_init(plant_t *pl, const plant_params_t *p, double v0_mps, double soc0, double mu,
               double grade_pct);

/* Set the road grade (%, + uphill, finite) from the next plant_step on, as
 * plant_init does: a drive cycle with a grade_pct column, every tick. */
void plant_set_grade_pct(plant_t *pl, double grade_pct);

/* Set the pack and the ambient to temp_C (PLANT_BATTERY_TEMP_MIN_C ..
 * PLANT_BATTERY_TEMP_MAX_C; plant_init sets PLANT_BATTERY_TEMP_DEFAULT_C),
 * before the first step. Returns PLANT_OK, PLANT_ERR_NULL or PLANT_ERR_PARAM. */
int plant_set_battery_temp(plant_t *pl, double temp_C);

/* Set both motors and both inverters to temp_C (PLANT_MOTOR_TEMP_MIN_C ..
 * PLANT_MOTOR_TEMP_MAX_C; plant_init sets p->coolant_temp_C), before the
 * first step. Returns PLANT_OK, PLANT_ERR_NULL or PLANT_ERR_PARAM. */
int plant_set_motor_temp(plant_t *pl, double temp_C);

/* Advance dt_s (> 0, a controller tick) under cmd, in whole substeps of at
 * most PLANT_SUBSTEP_S. Returns PLANT_OK or PLANT_ERR_NULL. */
int plant_step(plant_t *pl, const plant_cmd_t *cmd, double dt_s);

/* Peak motor torque (N m, >= 0) at |speed_rpm| for the axle, linear between
 * breakpoints, 0 above the last. */
double plant_env_torque_Nm(const plant_params_t *p, int axle, double speed_rpm);

/* Battery acceptance the BMS reports: charge current limit (A, >= 0) and
 * charge power limit (W) at that current: the lower of the current that
 * takes a cell to cell_v_charge_max and the cap derated by SOC and
 * temperature (plant_charge_derate). */
void plant_bms_limits(const plant_t *pl, double *current_A, double *power_W);

/* Factor 0..1 on the cell charge current cap at soc (0..1) and pack
 * temperature temp_C: linear from 1 at charge_taper_soc to 0 at charge_full_soc, times
 * linear from 0 at charge_temp_min_C to 1 at charge_temp_full_C. */
double plant_charge_derate(const plant_params_t *p, double soc, double temp_C);

/* Cell resistance (ohm) at temp_C (> -273.15), charging when current_A > 0:
 * the cell_r_* figures scaled by exp(cell_r_activation_K (1/T - 1/T_ref)). */
double plant_cell_resistance_ohm(const plant_params_t *p, double temp_C, double current_A);

/* Magic Formula longitudinal force per unit peak (D = 1) at slip k. */
double plant_magic_formula(const plant_params_t *p, double k);

/* Loss (W) of axle's motor at shaft torque torque_Nm (> 0 with the rotation:
 * motoring) and speed_radps, from the plant's truth model (empirical or PMSM). */
double plant_motor_loss_W(const plant_params_t *p, int axle, double torque_Nm, double speed_radps);

/* DC current (A, + drawn) of an inverter whose motor side takes p_e_W at bus voltage v_V. */
double plant_inverter_current_A(const plant_params_t *p, double p_e_W, double v_V);

/* Regen shaft torque magnitude (N m) of axle's motor that brakes its wheels
 * with wheel_torque_Nm, through the gear (and the front CVT at cvt_ratio). */
double plant_regen_torque_for_wheel_Nm(const plant_params_t *p, int axle, double wheel_torque_Nm);

/* Wheel-side torque over motor torque x ratio of axle's path for a motor
 * torque torque_Nm, motoring or in regen: the gear's efficiency, and at a
 * CVT front its efficiency and drag (the plant's own model of the path). */
double plant_path_factor(const plant_params_t *p, int axle, double torque_Nm, bool motoring);

/* Energy balance residual (J): initial KE + chemical out - chemical in -
 * every loss - grade potential - current KE. Ideally 0. */
double plant_energy_residual_J(const plant_t *pl);

#endif /* PLANT_H */
