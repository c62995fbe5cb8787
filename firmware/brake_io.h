/* SPDX-License-Identifier: MIT */
/*
 * What goes into and comes out of the brake controller once per tick: the
 * wheel order of every per-wheel array (BRAKE_WHEEL_*), the inputs a VCU
 * measures or is told over CAN (brake_inputs_t, with the BRAKE_LOST_* mask
 * the ECU sets from its timeouts) and the actuator requests and diagnostics
 * (brake_outputs_t, with the BRAKE_DIAG_* flags). Filled by the ECU layer
 * (ecu.c) or the SIL, read by brake_ctrl_step() and its stages, packed to
 * CAN by can_msgs.c. Types only.
 */
#ifndef BRAKE_IO_H
#define BRAKE_IO_H

#include <stdbool.h>
#include <stdint.h>

/* Wheel index order in every per-wheel array. */
#define BRAKE_WHEEL_FL 0
#define BRAKE_WHEEL_FR 1
#define BRAKE_WHEEL_RL 2
#define BRAKE_WHEEL_RR 3
#define BRAKE_WHEELS 4
#define BRAKE_WHEELS_FRONT_MASK ((1u << BRAKE_WHEEL_FL) | (1u << BRAKE_WHEEL_FR)) /* bits of the wheel masks */
#define BRAKE_WHEELS_REAR_MASK ((1u << BRAKE_WHEEL_RL) | (1u << BRAKE_WHEEL_RR))

/* Diagnostic flags (bits of brake_outputs_t.diag_flags) */
#define BRAKE_DIAG_CALIB_INVALID (1u << 0)
#define BRAKE_DIAG_MOTOR_FRONT_FAULT (1u << 1)
#define BRAKE_DIAG_MOTOR_REAR_FAULT (1u << 2)
#define BRAKE_DIAG_REGEN_BATTERY_LIMITED (1u << 3)
#define BRAKE_DIAG_REGEN_SPEED_FADE (1u << 4)
#define BRAKE_DIAG_DEMAND_SATURATED (1u << 5)
/* The commanded rear force (regen + hydraulic) exceeds the rear-limit guard
 * (guard.h: curve I, or below z 0.15 the R13-H allowance when
 * calib->rear_limit is CALIB_REAR_LIMIT_R13H) by more than GUARD_TOL_N, at
 * the demanded braking strength or at the commanded one (the larger of the
 * commanded total's and the one the hydraulic stage trimmed at), in every
 * mode. Must never be set. */
#define BRAKE_DIAG_ABOVE_CURVE_I (1u << 6)
#define BRAKE_DIAG_ABS_ACTIVE (1u << 7)    /* a wheel is under ABS slip control */

/* Inputs the layer below lost (brake_inputs_t.inputs_lost_mask): the ECU
 * sets them from its CAN timeouts (ecu.h); their values are then the
 * documented fallbacks. 0 when the inputs come straight from sensors. */
#define BRAKE_LOST_DEMAND (1u << 0)
#define BRAKE_LOST_WHEELS_FRONT (1u << 1)
#define BRAKE_LOST_WHEELS_REAR (1u << 2)
#define BRAKE_LOST_INV_FRONT (1u << 3)
#define BRAKE_LOST_INV_REAR (1u << 4)
#define BRAKE_LOST_BMS (1u << 5)
#define BRAKE_LOST_ACCEL (1u << 6)

/* motor_torque_actual_*_mNm when no status frame came since the last tick
 * (a late frame on a loaded link): the torque monitor does not judge it and
 * the applied-force observer does not take it; a frame that stays away
 * times out (BRAKE_LOST_INV_*). */
#define BRAKE_TORQUE_UNKNOWN_mNm (-INT32_MAX)
/* accel_long_mmps2 when the acceleration is not known: ESC_ACCEL timed out
 * (the ECU sets it, ecu.h), or, inside the controller, the accelerometer
 * found implausible (decel_mon.h). A deceleration beyond any car's: the ABS
 * reference may then fall as fast as calib->abs_decel_max_mmps2 (abs.h). */
#define BRAKE_ACCEL_UNKNOWN_mmps2 (-INT32_MAX)
/* DRIVER_DEMAND is overdue (ECU_DEMAND_OVERDUE_PERIODS without a valid
 * frame) but not yet timed out: its values are still held and braked on,
 * but the accelerator travel drives no more (traction.h). */
#define BRAKE_LOST_DEMAND_OVERDUE (1u << 7)
/* hyd_circuit_*_kPa when the ESC gave no new pressure frame since the last
 * tick (late, timed out, or a vehicle whose ESC does not report its circuit
 * pressures): the hydraulic monitor does not judge it (hyd_mon.h). */
#define BRAKE_PRESSURE_UNKNOWN_kPa (-INT32_MAX)

/* Execution faults of the board and the application
 * (brake_inputs_t.exec_fault_mask): set by the application loop
 * (firmware/app/app.c) from the HAL's execution faults and its own
 * calibration CRC scan; 0 where the controller runs without a board (SIL,
 * PIL). Firmware-side names so the controller never sees hal.h. */
#define BRAKE_EXEC_TICK_OVERRUN (1u << 0) /* a control tick overran or was missed */
#define BRAKE_EXEC_CALIB_CRC (1u << 1)    /* the calibration in flash no longer matches its CRC */
#define BRAKE_EXEC_RX_OVERFLOW (1u << 2)  /* received CAN frames were lost */
#define BRAKE_EXEC_BUS_OFF (1u << 3)      /* the CAN controller is bus-off */
#define BRAKE_EXEC_TX_ERROR (1u << 4)     /* frames could not be sent, or the controller reports transmit errors */

/* A brake-demand sensor (master_cyl_pressure_kPa, brake_pedal_permille,
 * brake_pedal_b_permille) that reports itself broken: its voltage outside
 * its range and margin on the VCU board, "signal not available" on the bus
 * (can_msgs.h). The vote leaves that source out at once (vote.h); a
 * demand with fewer than two valid sources is a lost demand (ecu.h). */
#define BRAKE_SENSOR_INVALID (-1)

/* What a VCU can measure or is told over CAN, once per tick. */
typedef struct {
    uint32_t now_us;                          /* monotonic time of this tick */
    int32_t master_cyl_pressure_kPa;          /* pedal-simulator / master-cylinder pressure, or BRAKE_SENSOR_INVALID */
    int32_t brake_pedal_permille;             /* brake pedal travel, sensor A, 0..1000, or BRAKE_SENSOR_INVALID */
    int32_t brake_pedal_b_permille;           /* brake pedal travel, independent sensor B, 0..1000, or BRAKE_SENSOR_INVALID */
    int32_t accel_pedal_permille;             /* accelerator pedal travel, 0..1000 */
    int32_t wheel_speed_mradps[BRAKE_WHEELS]; /* wheel angular speeds, forward positive */
    int32_t motor_speed_front_rpm;            /* from the front inverter, forward positive */
    int32_t motor_speed_rear_rpm;
    int32_t motor_regen_avail_front_mNm;      /* regen torque the inverter can give now, >= 0 */
    int32_t motor_regen_avail_rear_mNm;
    int32_t motor_torque_actual_front_mNm;    /* shaft torque the inverter reports it delivers: > 0 drive,
                                               * < 0 regen (the sign of the request) */
    int32_t motor_torque_actual_rear_mNm;
    bool motor_fault_front;                   /* inverter reports a fault: no torque */
    bool motor_fault_rear;
    /* The BMS's charge limits are all the controller knows of the battery:
     * they already hold its SOC taper and temperature derating (0 when full
     * or too cold is no regen), so the controller keeps no second battery
     * model; the SOC is carried for logging only (docs/ARCHITECTURE.md). */
    int32_t bms_charge_power_limit_W;         /* charge power the battery accepts now, >= 0 */
    int32_t bms_charge_current_limit_mA;      /* charge current the battery accepts now, >= 0 */
    int32_t bms_pack_voltage_mV;
    int32_t bms_soc_permille;                 /* read by no stage */
    int32_t accel_long_mmps2;                 /* longitudinal accelerometer (ESC sensor cluster): specific
                                               * force, + forward; reads -F_brake/m while braking */
    int32_t hyd_circuit_front_kPa;            /* brake circuit pressures the ESC measures (ESC_HYD_PRESSURE),
                                               * >= 0, or BRAKE_PRESSURE_UNKNOWN_kPa */
    int32_t hyd_circuit_rear_kPa;
    uint8_t inputs_lost_mask;                 /* BRAKE_LOST_* */
    uint8_t exec_fault_mask;                  /* BRAKE_EXEC_* */
    bool auth_rejected;                       /* a received frame failed its authentication since the last tick */
} brake_inputs_t;

/* Actuator requests and diagnostics, once per tick. */
typedef struct {
    int32_t motor_torque_front_mNm;   /* shaft torque request: > 0 drive, < 0 regen */
    int32_t motor_torque_rear_mNm;
    int32_t hyd_pressure_front_kPa;   /* wheel-cylinder pressure requests, >= 0 */
    int32_t hyd_pressure_rear_kPa;
    bool hyd_push_through;            /* hydraulic unit: ignore the requests, open the isolation valves
                                       * (driver's master-cylinder pressure to the wheels, at beta_b) */
    uint8_t mode;                     /* BRAKE_MODE_* (mode.h) */
    bool brake_lamp_on;

    /* Diagnostics */
    int32_t z_q15;                    /* braking strength demanded */
    int32_t force_demand_N;           /* total braking force demanded, z G */
    int32_t force_regen_front_N;      /* commanded regen force at the front tyres */
    int32_t force_regen_rear_N;
    int32_t force_hyd_front_N;        /* commanded hydraulic force at the front tyres */
    int32_t force_hyd_rear_N;
    int32_t curve_i_front_share_q15;  /* ideal front share at z */
    int32_t speed_est_mmps;           /* vehicle speed reference (abs.h) from the wheel speeds */
    uint32_t diag_flags;              /* BRAKE_DIAG_* */

    /* ABS: wheel i gets min(its axle's pressure request, abs_cap_kPa[i]) */
    uint8_t abs_active_mask;          /* bit BRAKE_WHEEL_*: wheel under slip control */
    int32_t abs_cap_kPa[BRAKE_WHEELS];/* cap of the active wheels, hyd_pressure_max otherwise */

    /* Diagnostics (diag.h): faults active and latched, and one fault's
     * occurrence counter per tick in turn (all of them over DIAG_ID_COUNT ticks) */
    uint32_t diag_active_mask;        /* bit DIAG_ID_* (DIAG_BIT); VCU_DIAG_FAULTS carries CAN_MSGS_DIAG_MASK_BITS */
    uint32_t diag_latched_mask;
    uint8_t diag_occ_id;              /* DIAG_ID_* whose counter diag_occ_count is */
    uint16_t diag_occ_count;
    uint8_t demand_excluded_mask;     /* bit VOTE_SRC_* (vote.h): demand source outvoted, until init */
    /* The calibration in use (VCU_CALIB_ID): its source hash and layout
     * version, 0 when there is none (safe outputs). */
    uint16_t calib_layout_version;
    uint32_t calib_source_hash;
} brake_outputs_t;

#endif /* BRAKE_IO_H */
