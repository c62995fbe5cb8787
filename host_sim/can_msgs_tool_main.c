/* SPDX-License-Identifier: MIT */
/*
 * build/host/can_msgs_tool: firmware's pack/unpack (firmware/can_msgs.h) on
 * the command line, for tests/tools/test_can_dbc.py to compare with cantools
 * and dbc/brake.dbc. Reads lines on stdin, one answer line each on stdout:
 *   pack NAME COUNTER SIGNAL=VALUE ...   ->  16 hex digits (the 8 payload bytes)
 *   unpack NAME HEX16                    ->  SIGNAL=VALUE ... [crc_ok=0|1]
 * NAME and SIGNAL are the DBC's message and signal names; values are raw
 * integers. A bad line gives `error: <reason>` and exit status 2 at the end.
 */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "can_msgs.h"
#include "e2e.h"

#define LINE_MAX_LEN 1024
#define EXIT_BAD 2

static brake_inputs_t in;
static brake_outputs_t out;
static can_msgs_e2e_counters_t cnt;

/* K_CAP: int32 in kPa whose raw signal counts ABS_CAP_STEP_kPa (DBC scale 4);
 * K_TQ: int32 in mNm whose raw signal counts CAN_MSGS_TORQUE_ACTUAL_STEP_mNm (scale 256). */
typedef enum { K_I32, K_BOOL, K_U8, K_U32, K_CAP, K_U16, K_TQ } kind_t;
typedef struct {
    const char *msg;
    const char *sig;
    kind_t kind;
    void *p;
} sig_ref_t;

typedef struct {
    const char *msg;
    bool tx;
    unsigned idx;
} msg_ref_t;

static const msg_ref_t msgs[] = {
    {"DRIVER_DEMAND", false, CAN_MSGS_RX_DRIVER_DEMAND},
    {"INV_FRONT_STATUS", false, CAN_MSGS_RX_INV_FRONT_STATUS},
    {"INV_REAR_STATUS", false, CAN_MSGS_RX_INV_REAR_STATUS},
    {"BMS_LIMITS", false, CAN_MSGS_RX_BMS_LIMITS},
    {"BMS_STATE", false, CAN_MSGS_RX_BMS_STATE},
    {"WHEEL_SPEEDS_F", false, CAN_MSGS_RX_WHEEL_SPEEDS_F},
    {"WHEEL_SPEEDS_R", false, CAN_MSGS_RX_WHEEL_SPEEDS_R},
    {"ESC_ACCEL", false, CAN_MSGS_RX_ESC_ACCEL},
    {"ESC_HYD_PRESSURE", false, CAN_MSGS_RX_ESC_HYD_PRESSURE},
    {"VCU_MOTOR_REQ", true, CAN_MSGS_TX_VCU_MOTOR_REQ},
    {"VCU_HYD_REQ", true, CAN_MSGS_TX_VCU_HYD_REQ},
    {"VCU_STATUS", true, CAN_MSGS_TX_VCU_STATUS},
    {"VCU_BRAKE_LAMP", true, CAN_MSGS_TX_VCU_BRAKE_LAMP},
    {"VCU_ABS_REQ", true, CAN_MSGS_TX_VCU_ABS_REQ},
    {"VCU_DIAG_FORCES", true, CAN_MSGS_TX_VCU_DIAG_FORCES},
    {"VCU_DIAG_SPEED", true, CAN_MSGS_TX_VCU_DIAG_SPEED},
    {"VCU_CALIB_ID", true, CAN_MSGS_TX_VCU_CALIB_ID},
    {"VCU_E2E_COUNTERS", true, CAN_MSGS_TX_VCU_E2E_COUNTERS},
    {"VCU_DIAG_FAULTS", true, CAN_MSGS_TX_VCU_DIAG_FAULTS},
};

static const sig_ref_t sigs[] = {
    {"DRIVER_DEMAND", "master_cyl_pressure_kPa", K_I32, &in.master_cyl_pressure_kPa},
    {"DRIVER_DEMAND", "brake_pedal_permille", K_I32, &in.brake_pedal_permille},
    {"DRIVER_DEMAND", "accel_pedal_permille", K_I32, &in.accel_pedal_permille},
    {"DRIVER_DEMAND", "brake_pedal_b_permille", K_I32, &in.brake_pedal_b_permille},
    {"INV_FRONT_STATUS", "motor_speed_rpm", K_I32, &in.motor_speed_front_rpm},
    {"INV_FRONT_STATUS", "motor_regen_avail_mNm", K_I32, &in.motor_regen_avail_front_mNm},
    {"INV_FRONT_STATUS", "motor_fault", K_BOOL, &in.motor_fault_front},
    {"INV_FRONT_STATUS", "motor_torque_actual_mNm", K_TQ, &in.motor_torque_actual_front_mNm},
    {"INV_REAR_STATUS", "motor_speed_rpm", K_I32, &in.motor_speed_rear_rpm},
    {"INV_REAR_STATUS", "motor_regen_avail_mNm", K_I32, &in.motor_regen_avail_rear_mNm},
    {"INV_REAR_STATUS", "motor_fault", K_BOOL, &in.motor_fault_rear},
    {"INV_REAR_STATUS", "motor_torque_actual_mNm", K_TQ, &in.motor_torque_actual_rear_mNm},
    {"BMS_LIMITS", "bms_charge_power_limit_W", K_I32, &in.bms_charge_power_limit_W},
    {"BMS_LIMITS", "bms_charge_current_limit_mA", K_I32, &in.bms_charge_current_limit_mA},
    {"BMS_STATE", "bms_pack_voltage_mV", K_I32, &in.bms_pack_voltage_mV},
    {"BMS_STATE", "bms_soc_permille", K_I32, &in.bms_soc_permille},
    {"WHEEL_SPEEDS_F", "wheel_speed_fl_mradps", K_I32, &in.wheel_speed_mradps[BRAKE_WHEEL_FL]},
    {"WHEEL_SPEEDS_F", "wheel_speed_fr_mradps", K_I32, &in.wheel_speed_mradps[BRAKE_WHEEL_FR]},
    {"WHEEL_SPEEDS_R", "wheel_speed_rl_mradps", K_I32, &in.wheel_speed_mradps[BRAKE_WHEEL_RL]},
    {"WHEEL_SPEEDS_R", "wheel_speed_rr_mradps", K_I32, &in.wheel_speed_mradps[BRAKE_WHEEL_RR]},
    {"ESC_ACCEL", "accel_long_mmps2", K_I32, &in.accel_long_mmps2},
    {"ESC_HYD_PRESSURE", "circuit_pressure_front_kPa", K_I32, &in.hyd_circuit_front_kPa},
    {"ESC_HYD_PRESSURE", "circuit_pressure_rear_kPa", K_I32, &in.hyd_circuit_rear_kPa},
    {"VCU_MOTOR_REQ", "motor_torque_front_mNm", K_I32, &out.motor_torque_front_mNm},
    {"VCU_MOTOR_REQ", "motor_torque_rear_mNm", K_I32, &out.motor_torque_rear_mNm},
    {"VCU_HYD_REQ", "hyd_pressure_front_kPa", K_I32, &out.hyd_pressure_front_kPa},
    {"VCU_HYD_REQ", "hyd_pressure_rear_kPa", K_I32, &out.hyd_pressure_rear_kPa},
    {"VCU_HYD_REQ", "hyd_push_through", K_BOOL, &out.hyd_push_through},
    {"VCU_STATUS", "mode", K_U8, &out.mode},
    {"VCU_STATUS", "diag_flags", K_U32, &out.diag_flags},
    {"VCU_STATUS", "z_q15", K_I32, &out.z_q15},
    {"VCU_STATUS", "force_demand_N", K_I32, &out.force_demand_N},
    {"VCU_BRAKE_LAMP", "brake_lamp_on", K_BOOL, &out.brake_lamp_on},
    {"VCU_ABS_REQ", "abs_active_mask", K_U8, &out.abs_active_mask},
    {"VCU_ABS_REQ", "abs_cap_fl_kPa", K_CAP, &out.abs_cap_kPa[BRAKE_WHEEL_FL]},
    {"VCU_ABS_REQ", "abs_cap_fr_kPa", K_CAP, &out.abs_cap_kPa[BRAKE_WHEEL_FR]},
    {"VCU_ABS_REQ", "abs_cap_rl_kPa", K_CAP, &out.abs_cap_kPa[BRAKE_WHEEL_RL]},
    {"VCU_ABS_REQ", "abs_cap_rr_kPa", K_CAP, &out.abs_cap_kPa[BRAKE_WHEEL_RR]},
    {"VCU_DIAG_FORCES", "force_regen_front_N", K_I32, &out.force_regen_front_N},
    {"VCU_DIAG_FORCES", "force_regen_rear_N", K_I32, &out.force_regen_rear_N},
    {"VCU_DIAG_FORCES", "force_hyd_front_N", K_I32, &out.force_hyd_front_N},
    {"VCU_DIAG_FORCES", "force_hyd_rear_N", K_I32, &out.force_hyd_rear_N},
    {"VCU_DIAG_SPEED", "speed_est_mmps", K_I32, &out.speed_est_mmps},
    {"VCU_DIAG_SPEED", "curve_i_front_share_q15", K_I32, &out.curve_i_front_share_q15},
    {"VCU_E2E_COUNTERS", "rx_crc_errors", K_U32, &cnt.crc_errors},
    {"VCU_E2E_COUNTERS", "rx_counter_errors", K_U32, &cnt.counter_errors},
    {"VCU_E2E_COUNTERS", "rx_dlc_errors", K_U32, &cnt.dlc_errors},
    {"VCU_E2E_COUNTERS", "rx_timeouts", K_U32, &cnt.timeouts},
    {"VCU_E2E_COUNTERS", "rx_unknown_ids", K_U32, &cnt.unknown_ids},
    {"VCU_E2E_COUNTERS", "rx_timeout_mask", K_U16, &cnt.timeout_mask},
    {"VCU_DIAG_FAULTS", "diag_active_mask", K_U32, &out.diag_active_mask},
    {"VCU_DIAG_FAULTS", "diag_latched_mask", K_U32, &out.diag_latched_mask},
    {"VCU_DIAG_FAULTS", "diag_occ_id", K_U8, &out.diag_occ_id},
    {"VCU_DIAG_FAULTS", "diag_occ_count", K_U16, &out.diag_occ_count},
    {"VCU_CALIB_ID", "calib_source_hash", K_U32, &out.calib_source_hash},
    {"VCU_CALIB_ID", "calib_layout_version", K_U16, &out.calib_layout_version},
};

#define N_MSGS (sizeof msgs / sizeof msgs[0])
#define N_SIGS (sizeof sigs / sizeof sigs[0])

static const msg_ref_t *find_msg(const char *name)
{
    for (size_t i = 0; name != NULL && i < N_MSGS; i++) {
        if (strcmp(msgs[i].msg, name) == 0) {
            return &msgs[i];
        }
    }
    return NULL;
}

static void set_sig(const sig_ref_t *s, long long v)
{
    switch (s->kind) {
    case K_I32:
        *(int32_t *)s->p = (int32_t)v;
        break;
    case K_BOOL:
        *(bool *)s->p = v != 0;
        break;
    case K_U8:
        *(uint8_t *)s->p = (uint8_t)v;
        break;
    case K_CAP:
        *(int32_t *)s->p = (int32_t)(v * ABS_CAP_STEP_kPa);
        break;
    case K_TQ:
        *(int32_t *)s->p = (int32_t)(v * CAN_MSGS_TORQUE_ACTUAL_STEP_mNm);
        break;
    case K_U16:
        *(uint16_t *)s->p = (uint16_t)v;
        break;
    default:
        *(uint32_t *)s->p = (uint32_t)v;
        break;
    }
}

static long long get_sig(const sig_ref_t *s)
{
    switch (s->kind) {
    case K_I32:
        return *(const int32_t *)s->p;
    case K_BOOL:
        return *(const bool *)s->p ? 1 : 0;
    case K_U8:
        return *(const uint8_t *)s->p;
    case K_CAP:
        return *(const int32_t *)s->p / ABS_CAP_STEP_kPa;
    case K_TQ:
        return *(const int32_t *)s->p / CAN_MSGS_TORQUE_ACTUAL_STEP_mNm;
    case K_U16:
        return *(const uint16_t *)s->p;
    default:
        return *(const uint32_t *)s->p;
    }
}

static int do_pack(const msg_ref_t *m)
{
    char *tok = strtok(NULL, " \t\n");
    if (tok == NULL) {
        return -1;
    }
    const long counter = strtol(tok, NULL, 10);
    in = (brake_inputs_t){0};
    out = (brake_outputs_t){0};
    cnt = (can_msgs_e2e_counters_t){0};
    while ((tok = strtok(NULL, " \t\n")) != NULL) {
        char *eq = strchr(tok, '=');
        if (eq == NULL) {
            return -1;
        }
        *eq = '\0';
        bool found = false;
        for (size_t i = 0; i < N_SIGS && !found; i++) {
            if (strcmp(sigs[i].msg, m->msg) == 0 && strcmp(sigs[i].sig, tok) == 0) {
                set_sig(&sigs[i], strtoll(eq + 1, NULL, 10));
                found = true;
            }
        }
        if (!found) {
            return -1;
        }
    }
    hal_can_frame_t f;
    const int rc = m->tx ? can_msgs_pack_tx(m->idx, &out, &cnt, (uint8_t)counter, &f)
                         : can_msgs_pack_rx(m->idx, &in, (uint8_t)counter, &f);
    if (rc != (int)BRAKE_OK) {
        return -1;
    }
    for (unsigned i = 0; i < f.dlc; i++) {
        printf("%02x", f.data[i]);
    }
    printf("\n");
    return 0;
}

static int do_unpack(const msg_ref_t *m)
{
    char *hex = strtok(NULL, " \t\n");
    if (hex == NULL || strlen(hex) != 2u * CAN_MSGS_DLC) {
        return -1;
    }
    hal_can_frame_t f = {.id = m->tx ? can_msgs_tx_id(m->idx) : can_msgs_rx_id(m->idx), .dlc = CAN_MSGS_DLC};
    for (unsigned i = 0; i < CAN_MSGS_DLC; i++) {
        char b[3] = {hex[2 * i], hex[2 * i + 1], '\0'};
        f.data[i] = (uint8_t)strtoul(b, NULL, 16);
    }
    in = (brake_inputs_t){0};
    out = (brake_outputs_t){0};
    cnt = (can_msgs_e2e_counters_t){0};
    const int rc = m->tx ? can_msgs_unpack_tx(m->idx, &f, &out, &cnt) : can_msgs_unpack_rx(m->idx, &f, &in);
    if (rc != (int)BRAKE_OK) {
        return -1;
    }
    const char *sep = "";
    for (size_t i = 0; i < N_SIGS; i++) {
        if (strcmp(sigs[i].msg, m->msg) == 0) {
            printf("%s%s=%lld", sep, sigs[i].sig, get_sig(&sigs[i]));
            sep = " ";
        }
    }
    const bool protected_msg = !m->tx || m->idx < CAN_MSGS_TX_PROTECTED;
    if (protected_msg) {
        printf(" alive_counter=%u crc_ok=%d", (unsigned)can_msgs_counter(&f),
               f.data[E2E_BYTE_CRC] == e2e_frame_crc(f.id, f.data, f.dlc) ? 1 : 0);
    }
    printf("\n");
    return 0;
}

int main(void)
{
    char line[LINE_MAX_LEN];
    int status = 0;
    while (fgets(line, sizeof line, stdin) != NULL) {
        char *cmd = strtok(line, " \t\n");
        char *name = strtok(NULL, " \t\n");
        const msg_ref_t *m = find_msg(name);
        int rc = -1;
        if (cmd != NULL && m != NULL) {
            if (strcmp(cmd, "pack") == 0) {
                rc = do_pack(m);
            } else if (strcmp(cmd, "unpack") == 0) {
                rc = do_unpack(m);
            }
        }
        if (rc != 0) {
            printf("error: bad line\n");
            status = EXIT_BAD;
        }
        fflush(stdout);
    }
    return status;
}
