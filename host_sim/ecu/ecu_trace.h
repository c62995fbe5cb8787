/* SPDX-License-Identifier: MIT */
/*
 * brake_ecu's --trace-csv without I/O in the control loop: each step hands
 * one fixed-size row to a single-producer ring (ecu_trace_push, no lock,
 * no allocation), and a writer thread at normal priority (SCHED_OTHER,
 * whatever the loop's scheduling) formats the rows into FILE.tmp; the file
 * is renamed to FILE when the trace closes with every row written. In
 * lockstep the loop waits for room when the ring is full (nothing is
 * dropped); in real time it never waits: a row that finds the ring full is
 * dropped and counted, and the trace then fails to close (FILE.tmp kept,
 * FILE not written), so no incomplete trace passes as a whole one. FILE is
 * opened through outfile.h: a device, FIFO or symlink target is written in
 * place (never replaced), "-" is stdout.
 */
#ifndef ECU_TRACE_H
#define ECU_TRACE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define ECU_TRACE_RING_ROWS 16384u /* 82 s of rows at 200 Hz before a stalled writer drops one */
#define ECU_TRACE_PATH_LEN 4096

#define ECU_TRACE_HEADER                                                                                      \
    "ecu_time_us,plant_tick,plant_ticks_new,rx_frames,timeout_mask,crc_errors,counter_errors,dlc_errors,"      \
    "timeouts,unknown_ids,mode,force_demand_N,force_regen_front_N,force_regen_rear_N,force_hyd_front_N,"      \
    "force_hyd_rear_N,motor_torque_front_mNm,motor_torque_rear_mNm,hyd_pressure_front_kPa,"                   \
    "hyd_pressure_rear_kPa,hyd_push_through,rx_ok_mask"

/* One step's row, in ECU_TRACE_HEADER's order. */
typedef struct {
    uint32_t ecu_time_us;
    int64_t plant_tick;
    uint32_t plant_ticks_new;
    uint32_t rx_frames;
    uint32_t timeout_mask;
    uint32_t crc_errors;
    uint32_t counter_errors;
    uint32_t dlc_errors;
    uint32_t timeouts;
    uint32_t unknown_ids;
    uint32_t mode;
    int32_t force_N[5]; /* demand, regen front, regen rear, hyd front, hyd rear */
    int32_t motor_torque_mNm[2];
    int32_t hyd_pressure_kPa[2];
    uint32_t hyd_push_through;
    uint32_t rx_ok_mask;
} ecu_trace_row_t;

#define ECU_TRACE_OK 0
#define ECU_TRACE_ERR_OPEN (-1)
#define ECU_TRACE_ERR_WRITE (-2)
#define ECU_TRACE_ERR_DROPPED (-3)

/* Create path.tmp with the header and start the writer; wait_when_full:
 * the loop waits for room (lockstep) instead of dropping (real time).
 * ECU_TRACE_OK, or ECU_TRACE_ERR_OPEN with one line in err. */
int ecu_trace_open(const char *path, bool wait_when_full, char *err, size_t err_len);

/* Hand one row to the writer (a no-op when no trace is open). */
void ecu_trace_push(const ecu_trace_row_t *row);

/* Rows dropped so far because the ring was full (real time only). */
uint64_t ecu_trace_dropped(void);

/* Let the writer drain the ring, stop it, close and rename path.tmp to path.
 * ECU_TRACE_OK (also when none was open), ECU_TRACE_ERR_WRITE or
 * ECU_TRACE_ERR_DROPPED (path.tmp kept), with one line in err. */
int ecu_trace_close(char *err, size_t err_len);

#endif /* ECU_TRACE_H */
