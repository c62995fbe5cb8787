/* SPDX-License-Identifier: MIT */
#include "calpage.h"

#include "calib_check.h"

/* A page as bytes (a character-type view of an object, which C and MISRA
 * rule 11.3 allow for any object). */
static const uint8_t *page_bytes(const brake_calib_t *c)
{
    return (const uint8_t *)c;
}

static uint8_t *page_bytes_rw(brake_calib_t *c)
{
    return (uint8_t *)c;
}

static const brake_calib_t *page_of(const calpage_t *cp, uint8_t page)
{
    return (page == CALPAGE_REFERENCE) ? cp->reference : &cp->working;
}

int calpage_init(calpage_t *cp, const brake_calib_t *reference)
{
    if (cp == NULL || reference == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    if (calib_check(reference) != BRAKE_OK || calib_check_crc(reference) != BRAKE_OK) {
        return (int)BRAKE_ERR_CALIB;
    }
    cp->reference = reference;
    cp->working = *reference;
    cp->ecu_page = CALPAGE_WORKING;
    cp->tool_page = CALPAGE_WORKING;
    cp->commits = 0u;
    cp->refusals = 0u;
    return (int)BRAKE_OK;
}

const brake_calib_t *calpage_active(const calpage_t *cp)
{
    return (cp == NULL) ? NULL : page_of(cp, cp->ecu_page);
}

int calpage_read(const calpage_t *cp, uint32_t off, uint8_t *dst, uint32_t n)
{
    if (cp == NULL || dst == NULL || cp->reference == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    if (off > CALPAGE_BYTES || n > CALPAGE_BYTES - off) {
        return (int)BRAKE_ERR_CALIB;
    }
    const uint8_t *p = page_bytes(page_of(cp, cp->tool_page));
    for (uint32_t i = 0u; i < n; i++) {
        dst[i] = p[off + i];
    }
    return (int)BRAKE_OK;
}

int calpage_write(calpage_t *cp, uint32_t off, const uint8_t *src, uint32_t n)
{
    if (cp == NULL || src == NULL || cp->reference == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    if (cp->tool_page != CALPAGE_WORKING || off < CALPAGE_WRITE_FIRST || off > CALPAGE_WRITE_END ||
        n > CALPAGE_WRITE_END - off || n > CALPAGE_WRITE_MAX) {
        return (int)BRAKE_ERR_ACCESS;
    }
    /* A working page that no longer matches its CRC (a RAM fault) is not
     * re-sealed by a write: the application's scan is to find it. */
    if (calib_check_crc(&cp->working) != BRAKE_OK) {
        cp->refusals++;
        return (int)BRAKE_ERR_CALIB;
    }
    uint8_t old[CALPAGE_WRITE_MAX];
    uint8_t *p = page_bytes_rw(&cp->working);
    for (uint32_t i = 0u; i < n; i++) {
        old[i] = p[off + i];
        p[off + i] = src[i];
    }
    /* The whole page is checked, not the bytes written: a value is only
     * valid together with the others (beta_b with curve I and the caliper
     * gains, a table with its axis). */
    if (calib_check(&cp->working) != BRAKE_OK) {
        for (uint32_t i = 0u; i < n; i++) {
            p[off + i] = old[i];
        }
        cp->refusals++;
        return (int)BRAKE_ERR_CALIB;
    }
    cp->working.crc32 = calib_check_crc32(&cp->working);
    cp->commits++;
    return (int)BRAKE_OK;
}

int calpage_select(calpage_t *cp, bool ecu, bool tool, uint8_t page)
{
    if (cp == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    if (page >= CALPAGE_COUNT) {
        return (int)BRAKE_ERR_CALIB;
    }
    if (ecu) {
        cp->ecu_page = page;
    }
    if (tool) {
        cp->tool_page = page;
    }
    return (int)BRAKE_OK;
}

int calpage_copy(calpage_t *cp, uint8_t src, uint8_t dst)
{
    if (cp == NULL || cp->reference == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    if (src != CALPAGE_REFERENCE || dst != CALPAGE_WORKING) {
        return (int)BRAKE_ERR_CALIB;
    }
    cp->working = *cp->reference;
    cp->commits++;
    return (int)BRAKE_OK;
}
