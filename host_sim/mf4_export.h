/* SPDX-License-Identifier: MIT */
/*
 * sil --trace-mf4: after a run, converts its trace CSV into ASAM MDF 4 by
 * running tools/trace_mf4.py (asammdf) with the Python of
 * vehicle_load_python(). The converter writes its output as outfile.h does
 * (atomic for a file, in place for a device or FIFO, "-" stdout). Called
 * once, at the end of a run.
 */
#ifndef MF4_EXPORT_H
#define MF4_EXPORT_H

#include <stddef.h>
#include <stdint.h>

#define MF4_EXPORT_OK 0
#define MF4_EXPORT_ERR_TOOL (-1)      /* converter not found, failed or killed */
#define MF4_EXPORT_ERR_MAX 512        /* characters of the converter's error line kept */

/* What the MDF header names: the run's vehicle and calibration. */
typedef struct {
    const char *vehicle;              /* calibration name */
    uint32_t source_hash;             /* brake_calib_t.source_hash */
    uint32_t calib_crc32;             /* brake_calib_t.crc32 of the calibration the run used */
    const char *scenario;             /* e.g. "cycle tables/cycles/udds.csv" or "brake_z 0.35" */
} mf4_export_meta_t;

/* Convert csv_path (a REPORT_TRACE_HEADER trace) into mf4_path. Returns
 * MF4_EXPORT_OK, or MF4_EXPORT_ERR_TOOL with the converter's one-line
 * error (or why it could not run) in err. */
int mf4_export_run(const char *csv_path, const char *mf4_path, const mf4_export_meta_t *meta, char *err,
                   size_t err_len);

#endif /* MF4_EXPORT_H */
