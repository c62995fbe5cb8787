/* SPDX-License-Identifier: MIT */
/*
 * XCP slave (ASAM MCD-1 XCP 1.x, the protocol layer only): what a
 * calibration tool (INCA, CANape, pyxcp) needs to read and calibrate the
 * controller and to measure it each control tick. The transport (XCP on
 * UDP on the host ECU, XCP on CAN on the VCU) belongs to the board's HAL
 * (hal.h hal_xcp_*); the application (app.h) hands each received command
 * packet to xcp_command between control ticks and, after each step,
 * samples the running DAQ lists with xcp_daq_event / xcp_daq_next. Pure:
 * no HAL calls, time passed in.
 *
 * Memory is reached only through the regions given at start-up: the
 * calibration (a calpage_t: reads from the tool's page, writes checked and
 * committed by calpage_write) and read-only measurement regions (the
 * controller's outputs and state, the A2L's MEASUREMENTs). Any address or
 * length not wholly inside one region is refused with ERR_ACCESS_DENIED.
 * Addresses are the ones of the linked ELF (the A2L's, tools/gen_a2l.py);
 * the board translates its pointers to them (hal_xcp_address). Byte order
 * Intel, address granularity byte, address extension 0 only.
 *
 * DAQ: dynamic configuration with static tables (XCP_DAQ_LISTS_MAX lists,
 * XCP_ODTS_MAX ODTs, XCP_ENTRIES_MAX entries in all), one event channel (the
 * control tick, XCP_EVENT_TICK), identification by absolute ODT number, a
 * 4-byte time stamp in us (the tick's time) in the first ODT of a list that
 * asks for it; no STIM, no PID_OFF, no resume.
 */
#ifndef XCP_H
#define XCP_H

#include <stdbool.h>
#include <stdint.h>

#include "calpage.h"

/* Largest command, response or DTO packet, bytes (the transport may use less:
 * 8 on classic CAN). */
#define XCP_PACKET_MAX 64u
#define XCP_PACKET_MIN 8u /* the least XCP allows */

#define XCP_REGIONS_MAX 8u
#define XCP_DAQ_LISTS_MAX 4u
#define XCP_ODTS_MAX 32u     /* in all lists: absolute ODT numbers 0 .. 31 */
#define XCP_ENTRIES_MAX 64u /* in all ODTs */
#define XCP_EVENT_TICK 0u    /* the one event channel: after each control step */
#define XCP_TIMESTAMP_BYTES 4u

/* Command codes (the ones served) */
#define XCP_CMD_CONNECT 0xFFu
#define XCP_CMD_DISCONNECT 0xFEu
#define XCP_CMD_GET_STATUS 0xFDu
#define XCP_CMD_SYNCH 0xFCu
#define XCP_CMD_GET_COMM_MODE_INFO 0xFBu
#define XCP_CMD_GET_ID 0xFAu
#define XCP_CMD_SET_MTA 0xF6u
#define XCP_CMD_UPLOAD 0xF5u
#define XCP_CMD_SHORT_UPLOAD 0xF4u
#define XCP_CMD_DOWNLOAD 0xF0u
#define XCP_CMD_SET_CAL_PAGE 0xEBu
#define XCP_CMD_GET_CAL_PAGE 0xEAu
#define XCP_CMD_GET_PAG_PROCESSOR_INFO 0xE9u
#define XCP_CMD_GET_SEGMENT_INFO 0xE8u
#define XCP_CMD_COPY_CAL_PAGE 0xE4u
#define XCP_CMD_CLEAR_DAQ_LIST 0xE3u
#define XCP_CMD_SET_DAQ_PTR 0xE2u
#define XCP_CMD_WRITE_DAQ 0xE1u
#define XCP_CMD_SET_DAQ_LIST_MODE 0xE0u
#define XCP_CMD_GET_DAQ_LIST_MODE 0xDFu
#define XCP_CMD_START_STOP_DAQ_LIST 0xDEu
#define XCP_CMD_START_STOP_SYNCH 0xDDu
#define XCP_CMD_GET_DAQ_CLOCK 0xDCu
#define XCP_CMD_GET_DAQ_PROCESSOR_INFO 0xDAu
#define XCP_CMD_GET_DAQ_RESOLUTION_INFO 0xD9u
#define XCP_CMD_GET_DAQ_EVENT_INFO 0xD7u
#define XCP_CMD_FREE_DAQ 0xD6u
#define XCP_CMD_ALLOC_DAQ 0xD5u
#define XCP_CMD_ALLOC_ODT 0xD4u
#define XCP_CMD_ALLOC_ODT_ENTRY 0xD3u

/* Packet identifiers and error codes */
#define XCP_PID_RES 0xFFu
#define XCP_PID_ERR 0xFEu
#define XCP_ERR_CMD_SYNCH 0x00u
#define XCP_ERR_DAQ_ACTIVE 0x11u
#define XCP_ERR_CMD_UNKNOWN 0x20u
#define XCP_ERR_CMD_SYNTAX 0x21u
#define XCP_ERR_OUT_OF_RANGE 0x22u    /* also: a calibration value calib_check refused */
#define XCP_ERR_WRITE_PROTECTED 0x23u /* the reference page, or a read-only field of the calibration */
#define XCP_ERR_ACCESS_DENIED 0x24u   /* outside every region, or a write outside the calibration */
#define XCP_ERR_PAGE_NOT_VALID 0x26u
#define XCP_ERR_MODE_NOT_VALID 0x27u
#define XCP_ERR_SEGMENT_NOT_VALID 0x28u
#define XCP_ERR_SEQUENCE 0x29u
#define XCP_ERR_DAQ_CONFIG 0x2Au
#define XCP_ERR_MEMORY_OVERFLOW 0x30u

typedef struct {
    uint32_t addr;      /* ELF address of the first byte */
    uint32_t size;      /* bytes */
    const uint8_t *ptr; /* the bytes (measurement regions) */
    bool cal;           /* the calibration pages (ptr unused: calpage_t) */
} xcp_region_t;

typedef struct {
    const uint8_t *ptr; /* NULL until written */
    uint8_t size;       /* bytes, 0 until written */
} xcp_entry_t;

typedef struct {
    uint16_t first_entry;
    uint8_t entries;
} xcp_odt_t;

typedef struct {
    uint8_t first_odt; /* absolute ODT number of its first ODT: the list's FIRST_PID */
    uint8_t odts;
    uint8_t mode;      /* XCP mode bits: timestamp (0x10) only */
    uint8_t prescaler; /* >= 1: sampled every prescaler-th event */
    uint8_t prescale_count; /* events since its last sample, modulo prescaler */
    bool due;          /* sampled at this event */
    bool selected;     /* for START_STOP_SYNCH */
    bool running;
    bool configured;   /* SET_DAQ_LIST_MODE was given (the event channel is the tick) */
} xcp_daq_t;

typedef struct {
    bool connected;
    uint8_t max_cto;        /* bytes of a command or response, XCP_PACKET_MIN .. XCP_PACKET_MAX */
    uint8_t max_dto;        /* bytes of a DTO */
    uint32_t tick_us;       /* the event channel's period */
    uint32_t mta;           /* memory transfer address */
    xcp_region_t region[XCP_REGIONS_MAX];
    uint8_t regions;
    calpage_t *cal;         /* the calibration region's pages (NULL: none) */
    uint32_t cal_addr;      /* its ELF address */
    uint32_t id_addr;       /* GET_ID: the identification string's region */
    uint32_t id_len;
    /* DAQ tables */
    xcp_daq_t daq[XCP_DAQ_LISTS_MAX];
    xcp_odt_t odt[XCP_ODTS_MAX];
    xcp_entry_t entry[XCP_ENTRIES_MAX];
    uint8_t daq_count;      /* lists allocated */
    uint8_t odt_count;      /* ODTs allocated */
    uint16_t entry_count;   /* entries allocated */
    uint8_t ptr_daq;        /* SET_DAQ_PTR / WRITE_DAQ position */
    uint8_t ptr_odt;
    uint8_t ptr_entry;
    bool ptr_valid;
    /* The sample being sent: list and ODT next, its time stamp */
    uint8_t tx_daq;
    uint8_t tx_odt;
    bool tx_busy;
    uint32_t tx_time_us;
    uint32_t samples;       /* samples started (events with a list due); only goes up */
    uint32_t overruns;      /* samples cut short because the transport was full; only goes up */
} xcp_t;

/* Reset x: disconnected, no regions, no DAQ lists. packet_max is the
 * transport's packet size (clamped to XCP_PACKET_MIN .. XCP_PACKET_MAX),
 * tick_us the event channel's period. */
void xcp_init(xcp_t *x, uint32_t packet_max, uint32_t tick_us);

/* A read-only measurement region of size bytes at ELF address addr, the
 * bytes at ptr. BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_ACCESS (table full,
 * empty, or wrapping past 2^32). */
int xcp_region_add(xcp_t *x, uint32_t addr, const uint8_t *ptr, uint32_t size);

/* The calibration region: the pages of cp at ELF address addr
 * (CALPAGE_BYTES long). BRAKE_OK, BRAKE_ERR_NULL or BRAKE_ERR_ACCESS. */
int xcp_cal_add(xcp_t *x, uint32_t addr, calpage_t *cp);

/* The GET_ID string (id, len bytes, not NUL terminated), at ELF address addr:
 * a read-only region of its own, reached by the UPLOAD after GET_ID. */
int xcp_id_set(xcp_t *x, uint32_t addr, const char *id, uint32_t len);

/* Handle one command packet (cmd, len bytes) at now_us; the response into
 * res, its length returned (0: no response, e.g. a command before CONNECT). */
uint32_t xcp_command(xcp_t *x, const uint8_t *cmd, uint32_t len, uint32_t now_us, uint8_t res[XCP_PACKET_MAX]);

/* The event channel fired at now_us (after a control step): starts the
 * sample of every running list that is due. A sample still being sent is
 * cut short (overruns). */
void xcp_daq_event(xcp_t *x, uint32_t now_us);

/* The next DTO of the current sample into dto (read from memory now), its
 * length returned; 0 when the sample is complete. */
uint32_t xcp_daq_next(xcp_t *x, uint8_t dto[XCP_PACKET_MAX]);

/* The sample could not be sent (the transport was full): drop its rest. */
void xcp_daq_abort(xcp_t *x);

/* Whether any DAQ list is running. */
bool xcp_daq_running(const xcp_t *x);

#endif /* XCP_H */
