/* SPDX-License-Identifier: MIT */
#include "xcp.h"

#include <stddef.h>

/* CONNECT's answer */
#define RESOURCE_CAL_PAG 0x01u
#define RESOURCE_DAQ 0x04u
#define COMM_MODE_OPTIONAL 0x80u /* GET_COMM_MODE_INFO served; Intel byte order, byte granularity */
#define LAYER_VERSION 0x01u
#define DRIVER_VERSION 0x10u

#define SESSION_DAQ_RUNNING 0x40u
#define CAL_PAGE_MODE_ECU 0x01u
#define CAL_PAGE_MODE_XCP 0x02u
#define CAL_PAGE_MODE_ALL 0x80u

#define DAQ_MODE_TIMESTAMP 0x10u
#define DAQ_MODE_SELECTED 0x01u
#define DAQ_MODE_RUNNING 0x40u
/* Dynamic configuration, time stamps supported, prescaler supported. */
#define DAQ_PROPERTIES 0x13u
#define DAQ_KEY_ABSOLUTE_ODT 0x00u
/* Time stamp: 4 bytes (size code 4), unit 1 us (code 3 in the high nibble). */
#define DAQ_TIMESTAMP_MODE 0x34u
#define DAQ_EVENT_DAQ 0x04u
#define DAQ_EVENT_UNIT_1US 3u
#define DAQ_EVENT_UNIT_1MS 6u
#define US_PER_MS 1000u
#define WRITE_DAQ_BIT_OFFSET_NONE 0xFFu
#define START_STOP_STOP 0u
#define START_STOP_START 1u
#define START_STOP_SELECT 2u
#define SYNCH_STOP_ALL 0u
#define SYNCH_START_SELECTED 1u
#define SYNCH_STOP_SELECTED 2u
#define GET_ID_ASCII 0u
#define GET_ID_A2L_NAME 1u
#define SEGMENT_INFO_ADDRESS 0u
#define SEGMENT_INFO_STANDARD 1u

static uint16_t rd16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | (uint16_t)((uint16_t)p[1] << 8));
}

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void wr16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

static void wr32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
}

static uint32_t ok(uint8_t *res)
{
    res[0] = XCP_PID_RES;
    return 1u;
}

static uint32_t err(uint8_t *res, uint8_t code)
{
    res[0] = XCP_PID_ERR;
    res[1] = code;
    return 2u;
}

void xcp_init(xcp_t *x, uint32_t packet_max, uint32_t tick_us)
{
    if (x == NULL) {
        return;
    }
    *x = (xcp_t){0};
    uint32_t n = (packet_max < XCP_PACKET_MIN) ? XCP_PACKET_MIN : packet_max;
    n = (n > XCP_PACKET_MAX) ? XCP_PACKET_MAX : n;
    x->max_cto = (uint8_t)n;
    x->max_dto = (uint8_t)n;
    x->tick_us = tick_us;
}

static int add_region(xcp_t *x, uint32_t addr, const uint8_t *ptr, uint32_t size, bool cal)
{
    if (x->regions >= XCP_REGIONS_MAX || size == 0u || addr > UINT32_MAX - size) {
        return (int)BRAKE_ERR_ACCESS;
    }
    x->region[x->regions] = (xcp_region_t){.addr = addr, .size = size, .ptr = ptr, .cal = cal};
    x->regions++;
    return (int)BRAKE_OK;
}

int xcp_region_add(xcp_t *x, uint32_t addr, const uint8_t *ptr, uint32_t size)
{
    if (x == NULL || ptr == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    return add_region(x, addr, ptr, size, false);
}

int xcp_cal_add(xcp_t *x, uint32_t addr, calpage_t *cp)
{
    if (x == NULL || cp == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    if (x->cal != NULL) {
        return (int)BRAKE_ERR_ACCESS;
    }
    const int rc = add_region(x, addr, NULL, CALPAGE_BYTES, true);
    if (rc == (int)BRAKE_OK) {
        x->cal = cp;
        x->cal_addr = addr;
    }
    return rc;
}

int xcp_id_set(xcp_t *x, uint32_t addr, const char *id, uint32_t len)
{
    if (x == NULL || id == NULL) {
        return (int)BRAKE_ERR_NULL;
    }
    const int rc = add_region(x, addr, (const uint8_t *)id, len, false);
    if (rc == (int)BRAKE_OK) {
        x->id_addr = addr;
        x->id_len = len;
    }
    return rc;
}

/* The region holding all of [addr, addr + n), or NULL. */
static const xcp_region_t *find_region(const xcp_t *x, uint32_t addr, uint32_t n)
{
    for (uint8_t i = 0u; i < x->regions; i++) {
        const xcp_region_t *r = &x->region[i];
        if (addr >= r->addr && (addr - r->addr) <= r->size && n <= r->size - (addr - r->addr)) {
            return r;
        }
    }
    return NULL;
}

/* n bytes at addr into dst; an XCP error code, or 0 (XCP_ERR_CMD_SYNCH never
 * comes from here) when read. */
static uint8_t mem_read(const xcp_t *x, uint32_t addr, uint8_t *dst, uint32_t n)
{
    const xcp_region_t *r = find_region(x, addr, n);
    if (r == NULL) {
        return XCP_ERR_ACCESS_DENIED;
    }
    if (r->cal) {
        return (calpage_read(x->cal, addr - r->addr, dst, n) == (int)BRAKE_OK) ? 0u : XCP_ERR_ACCESS_DENIED;
    }
    for (uint32_t i = 0u; i < n; i++) {
        dst[i] = r->ptr[(addr - r->addr) + i];
    }
    return 0u;
}

static uint32_t cmd_connect(xcp_t *x, uint8_t *res)
{
    x->connected = true;
    res[0] = XCP_PID_RES;
    res[1] = (uint8_t)(RESOURCE_CAL_PAG | RESOURCE_DAQ);
    res[2] = COMM_MODE_OPTIONAL;
    res[3] = x->max_cto;
    wr16(&res[4], x->max_dto);
    res[6] = LAYER_VERSION;
    res[7] = LAYER_VERSION;
    return 8u;
}

static void daq_stop_all(xcp_t *x)
{
    for (uint8_t i = 0u; i < x->daq_count; i++) {
        x->daq[i].running = false;
        x->daq[i].selected = false;
    }
    x->tx_busy = false;
}

bool xcp_daq_running(const xcp_t *x)
{
    if (x == NULL) {
        return false;
    }
    for (uint8_t i = 0u; i < x->daq_count; i++) {
        if (x->daq[i].running) {
            return true;
        }
    }
    return false;
}

static uint32_t cmd_get_status(const xcp_t *x, uint8_t *res)
{
    res[0] = XCP_PID_RES;
    res[1] = xcp_daq_running(x) ? SESSION_DAQ_RUNNING : 0u;
    res[2] = 0u; /* no resource protected */
    res[3] = 0u;
    wr16(&res[4], 0u);
    return 6u;
}

static uint32_t cmd_get_comm_mode_info(uint8_t *res)
{
    res[0] = XCP_PID_RES;
    res[1] = 0u;
    res[2] = 0u; /* no master block mode, no interleaved mode */
    res[3] = 0u;
    res[4] = 0u; /* MAX_BS */
    res[5] = 0u; /* MIN_ST */
    res[6] = 0u; /* QUEUE_SIZE */
    res[7] = DRIVER_VERSION;
    return 8u;
}

static uint32_t cmd_get_id(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const bool known = cmd[1] == GET_ID_ASCII || cmd[1] == GET_ID_A2L_NAME;
    const uint32_t len = known ? x->id_len : 0u;
    x->mta = x->id_addr;
    res[0] = XCP_PID_RES;
    res[1] = 0u; /* the string comes by UPLOAD from the MTA */
    res[2] = 0u;
    res[3] = 0u;
    wr32(&res[4], len);
    return 8u;
}

static uint32_t cmd_upload(xcp_t *x, uint32_t addr, uint32_t n, uint8_t *res)
{
    if (n == 0u || n > (uint32_t)x->max_cto - 1u) {
        return err(res, XCP_ERR_OUT_OF_RANGE);
    }
    const uint8_t e = mem_read(x, addr, &res[1], n);
    if (e != 0u) {
        return err(res, e);
    }
    x->mta = addr + n;
    res[0] = XCP_PID_RES;
    return 1u + n;
}

static uint32_t cmd_download(xcp_t *x, const uint8_t *cmd, uint32_t len, uint8_t *res)
{
    const uint32_t n = cmd[1];
    if (n == 0u || n > (uint32_t)x->max_cto - 2u || len < 2u + n) {
        return err(res, XCP_ERR_OUT_OF_RANGE);
    }
    const xcp_region_t *r = find_region(x, x->mta, n);
    if (r == NULL || !r->cal) {
        return err(res, XCP_ERR_ACCESS_DENIED);
    }
    const int rc = calpage_write(x->cal, x->mta - r->addr, &cmd[2], n);
    if (rc == (int)BRAKE_ERR_ACCESS) {
        return err(res, XCP_ERR_WRITE_PROTECTED);
    }
    if (rc != (int)BRAKE_OK) {
        return err(res, XCP_ERR_OUT_OF_RANGE); /* calib_check refused the page: the old value stays */
    }
    x->mta += n;
    return ok(res);
}

static uint32_t cmd_set_cal_page(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const uint8_t mode = cmd[1];
    const bool ecu = (mode & CAL_PAGE_MODE_ECU) != 0u;
    const bool tool = (mode & CAL_PAGE_MODE_XCP) != 0u;
    if (!ecu && !tool) {
        return err(res, XCP_ERR_MODE_NOT_VALID);
    }
    if ((mode & CAL_PAGE_MODE_ALL) == 0u && cmd[2] != 0u) {
        return err(res, XCP_ERR_SEGMENT_NOT_VALID);
    }
    if (x->cal == NULL || calpage_select(x->cal, ecu, tool, cmd[3]) != (int)BRAKE_OK) {
        return err(res, XCP_ERR_PAGE_NOT_VALID);
    }
    return ok(res);
}

static uint32_t cmd_get_cal_page(const xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    if (cmd[2] != 0u || x->cal == NULL) {
        return err(res, XCP_ERR_SEGMENT_NOT_VALID);
    }
    if (cmd[1] != CAL_PAGE_MODE_ECU && cmd[1] != CAL_PAGE_MODE_XCP) {
        return err(res, XCP_ERR_MODE_NOT_VALID);
    }
    res[0] = XCP_PID_RES;
    res[1] = 0u;
    res[2] = 0u;
    res[3] = (cmd[1] == CAL_PAGE_MODE_ECU) ? x->cal->ecu_page : x->cal->tool_page;
    return 4u;
}

static uint32_t cmd_get_segment_info(const xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    if (cmd[2] != 0u || x->cal == NULL) {
        return err(res, XCP_ERR_SEGMENT_NOT_VALID);
    }
    res[0] = XCP_PID_RES;
    if (cmd[1] == SEGMENT_INFO_ADDRESS) {
        res[1] = 0u;
        res[2] = 0u;
        res[3] = 0u;
        wr32(&res[4], (cmd[3] == 0u) ? x->cal_addr : CALPAGE_BYTES);
        return 8u;
    }
    if (cmd[1] == SEGMENT_INFO_STANDARD) {
        res[1] = (uint8_t)CALPAGE_COUNT; /* MAX_PAGES */
        res[2] = 0u;                     /* ADDRESS_EXTENSION */
        res[3] = 0u;                     /* MAX_MAPPING */
        res[4] = 0u;                     /* no compression */
        res[5] = 0u;                     /* no encryption */
        return 6u;
    }
    return err(res, XCP_ERR_MODE_NOT_VALID);
}

static uint32_t cmd_copy_cal_page(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    if (cmd[1] != 0u || cmd[3] != 0u || x->cal == NULL) {
        return err(res, XCP_ERR_SEGMENT_NOT_VALID);
    }
    if (calpage_copy(x->cal, cmd[2], cmd[4]) != (int)BRAKE_OK) {
        return err(res, XCP_ERR_PAGE_NOT_VALID);
    }
    return ok(res);
}

/* ---- DAQ configuration */

static uint32_t cmd_free_daq(xcp_t *x, uint8_t *res)
{
    daq_stop_all(x);
    x->daq_count = 0u;
    x->odt_count = 0u;
    x->entry_count = 0u;
    x->ptr_valid = false;
    return ok(res);
}

static uint32_t cmd_alloc_daq(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const uint16_t n = rd16(&cmd[2]);
    if (xcp_daq_running(x)) {
        return err(res, XCP_ERR_DAQ_ACTIVE);
    }
    if (x->daq_count != 0u || x->odt_count != 0u) {
        return err(res, XCP_ERR_SEQUENCE);
    }
    if (n > XCP_DAQ_LISTS_MAX) {
        return err(res, XCP_ERR_MEMORY_OVERFLOW);
    }
    for (uint16_t i = 0u; i < n; i++) {
        x->daq[i] = (xcp_daq_t){.prescaler = 1u};
    }
    x->daq_count = (uint8_t)n;
    return ok(res);
}

static uint32_t cmd_alloc_odt(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const uint16_t d = rd16(&cmd[2]);
    const uint8_t n = cmd[4];
    if (xcp_daq_running(x)) {
        return err(res, XCP_ERR_DAQ_ACTIVE);
    }
    if (d >= x->daq_count || x->daq[d].odts != 0u || x->entry_count != 0u) {
        return err(res, (d >= x->daq_count) ? XCP_ERR_OUT_OF_RANGE : XCP_ERR_SEQUENCE);
    }
    if (n > XCP_ODTS_MAX - x->odt_count) {
        return err(res, XCP_ERR_MEMORY_OVERFLOW);
    }
    x->daq[d].first_odt = x->odt_count;
    x->daq[d].odts = n;
    for (uint8_t i = 0u; i < n; i++) {
        x->odt[x->odt_count + i] = (xcp_odt_t){0};
    }
    x->odt_count = (uint8_t)(x->odt_count + n);
    return ok(res);
}

static uint32_t cmd_alloc_odt_entry(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const uint16_t d = rd16(&cmd[2]);
    const uint8_t o = cmd[4];
    const uint8_t n = cmd[5];
    if (xcp_daq_running(x)) {
        return err(res, XCP_ERR_DAQ_ACTIVE);
    }
    if (d >= x->daq_count || o >= x->daq[d].odts) {
        return err(res, XCP_ERR_OUT_OF_RANGE);
    }
    xcp_odt_t *odt = &x->odt[x->daq[d].first_odt + o];
    if (odt->entries != 0u) {
        return err(res, XCP_ERR_SEQUENCE);
    }
    if (n > XCP_ENTRIES_MAX - x->entry_count) {
        return err(res, XCP_ERR_MEMORY_OVERFLOW);
    }
    odt->first_entry = x->entry_count;
    odt->entries = n;
    for (uint8_t i = 0u; i < n; i++) {
        x->entry[x->entry_count + i] = (xcp_entry_t){0};
    }
    x->entry_count = (uint16_t)(x->entry_count + n);
    return ok(res);
}

static uint32_t cmd_set_daq_ptr(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const uint16_t d = rd16(&cmd[2]);
    const uint8_t o = cmd[4];
    const uint8_t e = cmd[5];
    if (d >= x->daq_count || o >= x->daq[d].odts || e >= x->odt[x->daq[d].first_odt + o].entries) {
        x->ptr_valid = false;
        return err(res, XCP_ERR_OUT_OF_RANGE);
    }
    if (x->daq[d].running) {
        return err(res, XCP_ERR_DAQ_ACTIVE);
    }
    x->ptr_daq = (uint8_t)d;
    x->ptr_odt = o;
    x->ptr_entry = e;
    x->ptr_valid = true;
    return ok(res);
}

/* Bytes of ODT o (absolute) once sent: its PID, the time stamp if it is
 * the first of list d with time stamps, and its entries. */
static uint32_t odt_bytes(const xcp_t *x, const xcp_daq_t *d, uint8_t o)
{
    const xcp_odt_t *odt = &x->odt[o];
    uint32_t n = 1u;
    if (o == d->first_odt && (d->mode & DAQ_MODE_TIMESTAMP) != 0u) {
        n += XCP_TIMESTAMP_BYTES;
    }
    for (uint8_t i = 0u; i < odt->entries; i++) {
        n += x->entry[odt->first_entry + i].size;
    }
    return n;
}

/* The pointer of a DAQ entry's bytes: measurement regions directly, the
 * calibration as the working page the controller runs on by default. */
static const uint8_t *entry_ptr(const xcp_t *x, uint32_t addr, uint32_t n)
{
    const xcp_region_t *r = find_region(x, addr, n);
    if (r == NULL) {
        return NULL;
    }
    if (r->cal) {
        return &((const uint8_t *)&x->cal->working)[addr - r->addr];
    }
    return &r->ptr[addr - r->addr];
}

static uint32_t cmd_write_daq(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const uint8_t size = cmd[2];
    const uint32_t addr = rd32(&cmd[4]);
    if (!x->ptr_valid) {
        return err(res, XCP_ERR_SEQUENCE);
    }
    if (cmd[1] != WRITE_DAQ_BIT_OFFSET_NONE || cmd[3] != 0u || size == 0u || size > (uint32_t)x->max_dto - 1u) {
        return err(res, XCP_ERR_OUT_OF_RANGE);
    }
    const uint8_t *p = entry_ptr(x, addr, size);
    if (p == NULL) {
        return err(res, XCP_ERR_ACCESS_DENIED);
    }
    const xcp_daq_t *d = &x->daq[x->ptr_daq];
    const uint8_t o = (uint8_t)(d->first_odt + x->ptr_odt);
    xcp_entry_t *e = &x->entry[x->odt[o].first_entry + x->ptr_entry];
    const uint32_t before = odt_bytes(x, d, o) - e->size;
    if (before + size > x->max_dto) {
        return err(res, XCP_ERR_DAQ_CONFIG);
    }
    e->ptr = p;
    e->size = size;
    /* The pointer moves on to the next entry of the ODT. */
    if ((uint32_t)x->ptr_entry + 1u < x->odt[o].entries) {
        x->ptr_entry++;
    } else {
        x->ptr_valid = false;
    }
    return ok(res);
}

static uint32_t cmd_set_daq_list_mode(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const uint8_t mode = cmd[1];
    const uint16_t d = rd16(&cmd[2]);
    const uint16_t event = rd16(&cmd[4]);
    const uint8_t prescaler = cmd[6];
    if (d >= x->daq_count || event != XCP_EVENT_TICK || prescaler == 0u) {
        return err(res, XCP_ERR_OUT_OF_RANGE);
    }
    if ((mode & (uint8_t)~DAQ_MODE_TIMESTAMP) != 0u) {
        return err(res, XCP_ERR_MODE_NOT_VALID); /* no alternating, STIM or PID_OFF */
    }
    if (x->daq[d].running) {
        return err(res, XCP_ERR_DAQ_ACTIVE);
    }
    x->daq[d].mode = mode;
    x->daq[d].prescaler = prescaler;
    x->daq[d].prescale_count = 0u;
    x->daq[d].configured = true;
    return ok(res);
}

static uint32_t cmd_get_daq_list_mode(const xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const uint16_t d = rd16(&cmd[2]);
    if (d >= x->daq_count) {
        return err(res, XCP_ERR_OUT_OF_RANGE);
    }
    const xcp_daq_t *l = &x->daq[d];
    res[0] = XCP_PID_RES;
    res[1] = (uint8_t)(l->mode | (l->selected ? DAQ_MODE_SELECTED : 0u) | (l->running ? DAQ_MODE_RUNNING : 0u));
    res[2] = 0u;
    res[3] = 0u;
    wr16(&res[4], XCP_EVENT_TICK);
    res[6] = l->prescaler;
    res[7] = 0u;
    return 8u;
}

/* A list may start when it has ODTs, each fits a DTO and every entry was written. */
static bool daq_startable(const xcp_t *x, const xcp_daq_t *d)
{
    if (!d->configured || d->odts == 0u) {
        return false;
    }
    for (uint8_t o = d->first_odt; o < d->first_odt + d->odts; o++) {
        if (odt_bytes(x, d, o) > x->max_dto) {
            return false;
        }
        for (uint8_t i = 0u; i < x->odt[o].entries; i++) {
            if (x->entry[x->odt[o].first_entry + i].ptr == NULL) {
                return false;
            }
        }
    }
    return true;
}

static uint32_t cmd_start_stop_daq_list(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const uint8_t mode = cmd[1];
    const uint16_t d = rd16(&cmd[2]);
    if (d >= x->daq_count || mode > START_STOP_SELECT) {
        return err(res, (d >= x->daq_count) ? XCP_ERR_OUT_OF_RANGE : XCP_ERR_MODE_NOT_VALID);
    }
    xcp_daq_t *l = &x->daq[d];
    if (mode != START_STOP_STOP && !daq_startable(x, l)) {
        return err(res, XCP_ERR_DAQ_CONFIG);
    }
    if (mode == START_STOP_STOP) {
        l->running = false;
    } else if (mode == START_STOP_START) {
        l->running = true;
        l->prescale_count = 0u;
    } else {
        l->selected = true;
    }
    res[0] = XCP_PID_RES;
    res[1] = l->first_odt; /* FIRST_PID */
    return 2u;
}

static uint32_t cmd_start_stop_synch(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const uint8_t mode = cmd[1];
    if (mode > SYNCH_STOP_SELECTED) {
        return err(res, XCP_ERR_MODE_NOT_VALID);
    }
    if (mode == SYNCH_STOP_ALL) {
        daq_stop_all(x);
        return ok(res);
    }
    for (uint8_t i = 0u; i < x->daq_count; i++) {
        xcp_daq_t *l = &x->daq[i];
        if (l->selected) {
            l->running = (mode == SYNCH_START_SELECTED);
            l->prescale_count = 0u;
            l->selected = false;
        }
    }
    return ok(res);
}

static uint32_t cmd_get_daq_processor_info(const xcp_t *x, uint8_t *res)
{
    (void)x;
    res[0] = XCP_PID_RES;
    res[1] = DAQ_PROPERTIES;
    wr16(&res[2], (uint16_t)XCP_DAQ_LISTS_MAX);
    wr16(&res[4], 1u); /* one event channel */
    res[6] = 0u;       /* no predefined lists */
    res[7] = DAQ_KEY_ABSOLUTE_ODT;
    return 8u;
}

static uint32_t cmd_get_daq_resolution_info(const xcp_t *x, uint8_t *res)
{
    res[0] = XCP_PID_RES;
    res[1] = 1u;                                 /* entry size granularity, bytes */
    res[2] = (uint8_t)(x->max_dto - 1u);         /* largest entry */
    res[3] = 1u;
    res[4] = 0u;                                 /* no STIM */
    res[5] = DAQ_TIMESTAMP_MODE;
    wr16(&res[6], 1u);                           /* one tick of the time stamp is 1 us */
    return 8u;
}

static uint32_t cmd_get_daq_event_info(const xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    if (rd16(&cmd[2]) != XCP_EVENT_TICK) {
        return err(res, XCP_ERR_OUT_OF_RANGE);
    }
    const bool in_ms = (x->tick_us % US_PER_MS) == 0u && (x->tick_us / US_PER_MS) <= 0xFFu;
    res[0] = XCP_PID_RES;
    res[1] = DAQ_EVENT_DAQ;
    res[2] = (uint8_t)XCP_DAQ_LISTS_MAX; /* MAX_DAQ_LIST */
    res[3] = 0u;                         /* no name */
    res[4] = in_ms ? (uint8_t)(x->tick_us / US_PER_MS) : (uint8_t)((x->tick_us <= 0xFFu) ? x->tick_us : 0u);
    res[5] = in_ms ? DAQ_EVENT_UNIT_1MS : DAQ_EVENT_UNIT_1US;
    res[6] = 0u; /* priority */
    return 7u;
}

static uint32_t cmd_get_daq_clock(uint32_t now_us, uint8_t *res)
{
    res[0] = XCP_PID_RES;
    res[1] = 0u;
    res[2] = 0u;
    res[3] = 0u;
    wr32(&res[4], now_us);
    return 8u;
}

static uint32_t cmd_clear_daq_list(xcp_t *x, const uint8_t *cmd, uint8_t *res)
{
    const uint16_t d = rd16(&cmd[2]);
    if (d >= x->daq_count) {
        return err(res, XCP_ERR_OUT_OF_RANGE);
    }
    xcp_daq_t *l = &x->daq[d];
    l->running = false;
    l->selected = false;
    for (uint8_t o = l->first_odt; o < l->first_odt + l->odts; o++) {
        for (uint8_t i = 0u; i < x->odt[o].entries; i++) {
            x->entry[x->odt[o].first_entry + i] = (xcp_entry_t){0};
        }
    }
    return ok(res);
}

/* Each command's shortest packet (0: unknown command). */
static uint32_t min_len(uint8_t c)
{
    switch (c) {
    case XCP_CMD_CONNECT:
    case XCP_CMD_GET_ID:
    case XCP_CMD_UPLOAD:
    case XCP_CMD_START_STOP_SYNCH:
        return 2u;
    case XCP_CMD_DISCONNECT:
    case XCP_CMD_GET_STATUS:
    case XCP_CMD_SYNCH:
    case XCP_CMD_GET_COMM_MODE_INFO:
    case XCP_CMD_GET_PAG_PROCESSOR_INFO:
    case XCP_CMD_GET_DAQ_CLOCK:
    case XCP_CMD_GET_DAQ_PROCESSOR_INFO:
    case XCP_CMD_GET_DAQ_RESOLUTION_INFO:
    case XCP_CMD_FREE_DAQ:
        return 1u;
    case XCP_CMD_DOWNLOAD:
        return 3u;
    case XCP_CMD_GET_CAL_PAGE:
        return 3u;
    case XCP_CMD_SET_CAL_PAGE:
    case XCP_CMD_ALLOC_DAQ:
    case XCP_CMD_START_STOP_DAQ_LIST:
    case XCP_CMD_GET_DAQ_LIST_MODE:
    case XCP_CMD_GET_DAQ_EVENT_INFO:
    case XCP_CMD_CLEAR_DAQ_LIST:
        return 4u;
    case XCP_CMD_GET_SEGMENT_INFO:
    case XCP_CMD_COPY_CAL_PAGE:
    case XCP_CMD_ALLOC_ODT:
        return 5u;
    case XCP_CMD_SET_DAQ_PTR:
    case XCP_CMD_ALLOC_ODT_ENTRY:
        return 6u;
    case XCP_CMD_SET_DAQ_LIST_MODE:
        return 7u;
    case XCP_CMD_SET_MTA:
    case XCP_CMD_SHORT_UPLOAD:
    case XCP_CMD_WRITE_DAQ:
        return 8u;
    default:
        return 0u;
    }
}

static uint32_t dispatch(xcp_t *x, const uint8_t *cmd, uint32_t len, uint32_t now_us, uint8_t *res)
{
    switch (cmd[0]) {
    case XCP_CMD_CONNECT:
        return cmd_connect(x, res);
    case XCP_CMD_DISCONNECT:
        daq_stop_all(x);
        x->connected = false;
        return ok(res);
    case XCP_CMD_GET_STATUS:
        return cmd_get_status(x, res);
    case XCP_CMD_SYNCH:
        return err(res, XCP_ERR_CMD_SYNCH);
    case XCP_CMD_GET_COMM_MODE_INFO:
        return cmd_get_comm_mode_info(res);
    case XCP_CMD_GET_ID:
        return cmd_get_id(x, cmd, res);
    case XCP_CMD_SET_MTA:
        if (cmd[3] != 0u) {
            return err(res, XCP_ERR_OUT_OF_RANGE); /* address extension 0 only */
        }
        x->mta = rd32(&cmd[4]);
        return ok(res);
    case XCP_CMD_UPLOAD:
        return cmd_upload(x, x->mta, cmd[1], res);
    case XCP_CMD_SHORT_UPLOAD:
        if (cmd[3] != 0u) {
            return err(res, XCP_ERR_OUT_OF_RANGE);
        }
        return cmd_upload(x, rd32(&cmd[4]), cmd[1], res);
    case XCP_CMD_DOWNLOAD:
        return cmd_download(x, cmd, len, res);
    case XCP_CMD_SET_CAL_PAGE:
        return cmd_set_cal_page(x, cmd, res);
    case XCP_CMD_GET_CAL_PAGE:
        return cmd_get_cal_page(x, cmd, res);
    case XCP_CMD_GET_PAG_PROCESSOR_INFO:
        res[0] = XCP_PID_RES;
        res[1] = (x->cal != NULL) ? 1u : 0u; /* MAX_SEGMENT */
        res[2] = 0u;                         /* no freeze */
        return 3u;
    case XCP_CMD_GET_SEGMENT_INFO:
        return cmd_get_segment_info(x, cmd, res);
    case XCP_CMD_COPY_CAL_PAGE:
        return cmd_copy_cal_page(x, cmd, res);
    case XCP_CMD_CLEAR_DAQ_LIST:
        return cmd_clear_daq_list(x, cmd, res);
    case XCP_CMD_SET_DAQ_PTR:
        return cmd_set_daq_ptr(x, cmd, res);
    case XCP_CMD_WRITE_DAQ:
        return cmd_write_daq(x, cmd, res);
    case XCP_CMD_SET_DAQ_LIST_MODE:
        return cmd_set_daq_list_mode(x, cmd, res);
    case XCP_CMD_GET_DAQ_LIST_MODE:
        return cmd_get_daq_list_mode(x, cmd, res);
    case XCP_CMD_START_STOP_DAQ_LIST:
        return cmd_start_stop_daq_list(x, cmd, res);
    case XCP_CMD_START_STOP_SYNCH:
        return cmd_start_stop_synch(x, cmd, res);
    case XCP_CMD_GET_DAQ_CLOCK:
        return cmd_get_daq_clock(now_us, res);
    case XCP_CMD_GET_DAQ_PROCESSOR_INFO:
        return cmd_get_daq_processor_info(x, res);
    case XCP_CMD_GET_DAQ_RESOLUTION_INFO:
        return cmd_get_daq_resolution_info(x, res);
    case XCP_CMD_GET_DAQ_EVENT_INFO:
        return cmd_get_daq_event_info(x, cmd, res);
    case XCP_CMD_FREE_DAQ:
        return cmd_free_daq(x, res);
    case XCP_CMD_ALLOC_DAQ:
        return cmd_alloc_daq(x, cmd, res);
    case XCP_CMD_ALLOC_ODT:
        return cmd_alloc_odt(x, cmd, res);
    case XCP_CMD_ALLOC_ODT_ENTRY:
        return cmd_alloc_odt_entry(x, cmd, res);
    default:
        return err(res, XCP_ERR_CMD_UNKNOWN);
    }
}

uint32_t xcp_command(xcp_t *x, const uint8_t *cmd, uint32_t len, uint32_t now_us, uint8_t res[XCP_PACKET_MAX])
{
    if (x == NULL || cmd == NULL || res == NULL || len == 0u || len > x->max_cto) {
        return 0u;
    }
    /* Before CONNECT the slave stays silent to everything else. */
    if (!x->connected && cmd[0] != XCP_CMD_CONNECT) {
        return 0u;
    }
    const uint32_t need = min_len(cmd[0]);
    if (need == 0u) {
        return err(res, XCP_ERR_CMD_UNKNOWN);
    }
    if (len < need) {
        return err(res, XCP_ERR_CMD_SYNTAX);
    }
    return dispatch(x, cmd, len, now_us, res);
}

/* ---- DAQ sampling */

/* The next running list from d on whose prescaler fell due at this event,
 * or XCP_DAQ_LISTS_MAX. */
static uint8_t next_due(const xcp_t *x, uint8_t d)
{
    for (uint8_t i = d; i < x->daq_count; i++) {
        if (x->daq[i].running && x->daq[i].due) {
            return i;
        }
    }
    return (uint8_t)XCP_DAQ_LISTS_MAX;
}

void xcp_daq_event(xcp_t *x, uint32_t now_us)
{
    if (x == NULL) {
        return;
    }
    if (x->tx_busy) {
        x->overruns++; /* the last sample did not all go out */
    }
    /* A running list is due at every prescaler-th event, from its start on. */
    for (uint8_t i = 0u; i < x->daq_count; i++) {
        xcp_daq_t *l = &x->daq[i];
        l->due = l->running && l->prescale_count == 0u;
        if (l->running) {
            l->prescale_count = (uint8_t)((l->prescale_count + 1u) % l->prescaler);
        }
    }
    x->tx_daq = next_due(x, 0u);
    x->tx_busy = x->tx_daq < XCP_DAQ_LISTS_MAX;
    if (x->tx_busy) {
        x->tx_odt = x->daq[x->tx_daq].first_odt;
        x->tx_time_us = now_us;
        x->samples++;
    }
}

uint32_t xcp_daq_next(xcp_t *x, uint8_t dto[XCP_PACKET_MAX])
{
    if (x == NULL || dto == NULL || !x->tx_busy) {
        return 0u;
    }
    const xcp_daq_t *d = &x->daq[x->tx_daq];
    const uint8_t o = x->tx_odt;
    uint32_t n = 0u;
    dto[n] = o; /* absolute ODT number */
    n++;
    if (o == d->first_odt && (d->mode & DAQ_MODE_TIMESTAMP) != 0u) {
        wr32(&dto[n], x->tx_time_us);
        n += XCP_TIMESTAMP_BYTES;
    }
    const xcp_odt_t *odt = &x->odt[o];
    for (uint8_t i = 0u; i < odt->entries; i++) {
        const xcp_entry_t *e = &x->entry[odt->first_entry + i];
        for (uint8_t b = 0u; b < e->size && n < x->max_dto; b++) {
            dto[n] = e->ptr[b];
            n++;
        }
    }
    /* Next ODT of this list, else the next list due. */
    if ((uint32_t)o + 1u < (uint32_t)d->first_odt + d->odts) {
        x->tx_odt = (uint8_t)(o + 1u);
    } else {
        x->tx_daq = next_due(x, (uint8_t)(x->tx_daq + 1u));
        x->tx_busy = x->tx_daq < XCP_DAQ_LISTS_MAX;
        if (x->tx_busy) {
            x->tx_odt = x->daq[x->tx_daq].first_odt;
        }
    }
    return n;
}

void xcp_daq_abort(xcp_t *x)
{
    if (x != NULL && x->tx_busy) {
        x->tx_busy = false;
        x->overruns++;
    }
}
