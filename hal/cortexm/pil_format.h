/* SPDX-License-Identifier: MIT */
/*
 * Processor-in-the-loop file format, shared by the host recorder
 * (host_sim/pil_record_main.c) and the qemu PIL image (tests/target/pil_main.c),
 * and read by tools/pil.py. All words little-endian (x86-64 and Cortex-M4).
 *
 * Inputs file (PIL_IN_MAGIC): struct pil_in_header_t, then calib_size bytes
 * of the brake_calib_t the host run used (its strategy field included),
 * zero-padded to a multiple of 4, then `ticks` records of input_size bytes:
 * the brake_inputs_t of each tick as raw bytes. Raw structs are valid on both
 * sides because these structs hold only 8/16/32-bit integers and bools,
 * which x86-64 SysV and AAPCS lay out alike; both sizes are in the header
 * and the image rejects a mismatch.
 * Outputs file (PIL_OUT_MAGIC): struct pil_out_header_t, then `ticks`
 * records of PIL_OUT_WORDS int32 words, the fields of PIL_OUT_FIELDS in
 * order (bools and uint8 widened), so padding never enters the comparison.
 * Worst-tick file (PIL_WORST_MAGIC, target only): PIL_WORST_MAX records of
 * {tick, cost, raw brake_ctrl_t before the step, raw brake_inputs_t}.
 */
#ifndef PIL_FORMAT_H
#define PIL_FORMAT_H

#include <stdint.h>

#include "brake_ctrl.h"

#define PIL_IN_MAGIC 0x4E495042u    /* "BPIN" */
#define PIL_OUT_MAGIC 0x554F5042u   /* "BPOU" */
#define PIL_WORST_MAGIC 0x53575042u /* "BPWS" */
#define PIL_VERSION 1u
#define PIL_LABEL_LEN 32u
#define PIL_WORST_MAX 16u           /* worst ticks kept for the exact instruction count */

/* Output fields compared bitwise, in file order (tools/pil.py reads this list). */
#define PIL_OUT_FIELDS(X)                                                                              \
    X(motor_torque_front_mNm)                                                                          \
    X(motor_torque_rear_mNm)                                                                           \
    X(hyd_pressure_front_kPa)                                                                          \
    X(hyd_pressure_rear_kPa)                                                                           \
    X(hyd_push_through)                                                                                \
    X(mode)                                                                                            \
    X(brake_lamp_on)                                                                                   \
    X(z_q15)                                                                                           \
    X(force_demand_N)                                                                                  \
    X(force_regen_front_N)                                                                             \
    X(force_regen_rear_N)                                                                              \
    X(force_hyd_front_N)                                                                               \
    X(force_hyd_rear_N)                                                                                \
    X(curve_i_front_share_q15)                                                                         \
    X(speed_est_mmps)                                                                                  \
    X(diag_flags)                                                                                      \
    X(abs_active_mask)                                                                                 \
    X(abs_cap_kPa[0])                                                                                  \
    X(abs_cap_kPa[1])                                                                                  \
    X(abs_cap_kPa[2])                                                                                  \
    X(abs_cap_kPa[3])                                                                                  \
    X(diag_active_mask)                                                                                \
    X(diag_latched_mask)                                                                               \
    X(diag_occ_id)                                                                                     \
    X(diag_occ_count)                                                                                  \
    X(demand_excluded_mask)                                                                            \
    X(calib_layout_version)                                                                            \
    X(calib_source_hash)

#define PIL_COUNT_FIELD(f) +1
#define PIL_OUT_WORDS (0 PIL_OUT_FIELDS(PIL_COUNT_FIELD))

typedef struct {
    uint32_t magic;       /* PIL_IN_MAGIC */
    uint32_t version;     /* PIL_VERSION */
    uint32_t calib_size;  /* sizeof(brake_calib_t) */
    uint32_t input_size;  /* sizeof(brake_inputs_t) */
    uint32_t ticks;
    uint32_t tick_us;     /* calib->tick_us, for readers */
    char label[PIL_LABEL_LEN]; /* run name, e.g. "udds/curve_i", NUL terminated */
} pil_in_header_t;

typedef struct {
    uint32_t magic;       /* PIL_OUT_MAGIC */
    uint32_t version;
    uint32_t words;       /* PIL_OUT_WORDS */
    uint32_t ticks;
} pil_out_header_t;

/* Widen *out into words[PIL_OUT_WORDS] in PIL_OUT_FIELDS order (bit-exact:
 * int32 fields copied, unsigned and bool fields converted without loss). */
void pil_pack_outputs(const brake_outputs_t *out, int32_t words[]);

#endif /* PIL_FORMAT_H */
