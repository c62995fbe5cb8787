/* SPDX-License-Identifier: MIT */
/*
 * Calibration pages for a calibration tool (XCP, xcp.h): the reference page
 * (the linked calibration, flash on the VCU, page CALPAGE_REFERENCE) and a
 * working page in RAM (page CALPAGE_WORKING), a copy of it made by
 * calpage_init. The controller runs on the page selected for the ECU
 * (calpage_active); the tool reads the page selected for it. After a write
 * to the working page the whole page must pass the controller's own check
 * (calib_check, as brake_ctrl_init would apply it); only a page it accepts
 * is kept, with its crc32 recomputed, so the application's CRC scan (app.h)
 * keeps agreeing with it. A refused write leaves the working page as it was
 * (the written bytes are put back from a copy of at most CALPAGE_WRITE_MAX
 * bytes, instead of a second page in RAM).
 * Called by the XCP slave between control ticks, never during a step (no
 * interrupt reads the calibration).
 */
#ifndef CALPAGE_H
#define CALPAGE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "brake_calib.h"
#include "brake_err.h"

#define CALPAGE_WORKING 0u   /* RAM page, writable */
#define CALPAGE_REFERENCE 1u /* the linked calibration, read only */
#define CALPAGE_COUNT 2u

/* Bytes a tool may write: from weight_N up to crc32. The name, source hash
 * and tick period before it identify the image or were given to the board
 * at start-up (hal_tick_start); crc32 is the page's own. */
#define CALPAGE_WRITE_FIRST ((uint32_t)offsetof(brake_calib_t, weight_N))
#define CALPAGE_WRITE_END ((uint32_t)offsetof(brake_calib_t, crc32))
#define CALPAGE_BYTES ((uint32_t)sizeof(brake_calib_t))
#define CALPAGE_WRITE_MAX 64u /* bytes one write may change (an XCP DOWNLOAD carries fewer) */

typedef struct {
    const brake_calib_t *reference; /* page CALPAGE_REFERENCE */
    brake_calib_t working;          /* page CALPAGE_WORKING */
    uint8_t ecu_page;               /* CALPAGE_*: the page the controller runs on */
    uint8_t tool_page;              /* CALPAGE_*: the page the tool reads and writes */
    uint32_t commits;               /* writes accepted; only goes up */
    uint32_t refusals;              /* writes refused by calib_check; only goes up */
} calpage_t;

/* Copy *reference into the working page; both pages selected to the working
 * one. reference must outlive cp. BRAKE_OK, BRAKE_ERR_NULL or
 * BRAKE_ERR_CALIB (reference fails calib_check or its CRC: nothing copied). */
int calpage_init(calpage_t *cp, const brake_calib_t *reference);

/* The page the controller is to run on (NULL for NULL). */
const brake_calib_t *calpage_active(const calpage_t *cp);

/* n bytes at byte offset off of the tool's page into dst. BRAKE_OK,
 * BRAKE_ERR_NULL or BRAKE_ERR_CALIB (outside the page). */
int calpage_read(const calpage_t *cp, uint32_t off, uint8_t *dst, uint32_t n);

/* Write n bytes of src at byte offset off of the working page (the tool's
 * page must be the working one), checked as described above. BRAKE_OK
 * (written, crc32 recomputed), BRAKE_ERR_NULL, BRAKE_ERR_ACCESS (the tool's
 * page is the reference, or bytes outside CALPAGE_WRITE_FIRST ..
 * CALPAGE_WRITE_END, or more than CALPAGE_WRITE_MAX: write protected) or
 * BRAKE_ERR_CALIB (calib_check refused the result, or the working page had
 * lost its CRC; nothing changed). */
int calpage_write(calpage_t *cp, uint32_t off, const uint8_t *src, uint32_t n);

/* Select page (CALPAGE_*) for the ECU (ecu true) and/or the tool (tool
 * true). BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_CALIB (no such page). */
int calpage_select(calpage_t *cp, bool ecu, bool tool, uint8_t page);

/* Copy page src over page dst; only CALPAGE_REFERENCE over CALPAGE_WORKING
 * (the working page back to the linked calibration). BRAKE_OK,
 * BRAKE_ERR_NULL or BRAKE_ERR_CALIB (any other pair). */
int calpage_copy(calpage_t *cp, uint8_t src, uint8_t dst);

#endif /* CALPAGE_H */
