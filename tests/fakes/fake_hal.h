/* SPDX-License-Identifier: MIT */
/*
 * A scripted implementation of every hal/hal.h function for unit tests of the
 * application loop (tests/firmware/test_app.c): a test resets it, queues the
 * frames the board "receives", sets the return codes and the demand sensors,
 * runs the loop, and reads back what the loop did (frames sent in order,
 * watchdog kicks, stop lamp, the calls in order); the execution faults it
 * reports are settable (exec_events, exec_states, exec_events_late). One board per test program,
 * state in the one fake_hal record; not thread-safe.
 */
#ifndef FAKE_HAL_H
#define FAKE_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal.h"

#define FAKE_HAL_RX_MAX 32u   /* frames a test can queue for hal_can_receive */
#define FAKE_HAL_TX_MAX 64u   /* frames hal_can_send records (later ones only counted) */
#define FAKE_HAL_LOG_MAX 256u /* calls recorded in order (later ones only counted) */
#define FAKE_HAL_XCP_MAX 16u  /* XCP packets queued for hal_xcp_receive / recorded from hal_xcp_send */
#define FAKE_HAL_XCP_LEN 64u  /* bytes of a queued or recorded XCP packet */

/* What hal_* call came, in order (fake_hal.log). */
typedef enum {
    FAKE_HAL_CALL_TIME_NOW = 0,
    FAKE_HAL_CALL_CAN_SEND,
    FAKE_HAL_CALL_CAN_RECEIVE,
    FAKE_HAL_CALL_ADC_READ,
    FAKE_HAL_CALL_LAMP_SET,
    FAKE_HAL_CALL_WATCHDOG_KICK,
    FAKE_HAL_CALL_TICK_START,
    FAKE_HAL_CALL_TICK_WAIT,
    FAKE_HAL_CALL_TICK_DONE,
    FAKE_HAL_CALL_DEMAND_READ,
    FAKE_HAL_CALL_EXEC_FAULTS
} fake_hal_call_t;

typedef struct {
    /* Script, set by the test after fake_hal_reset(). */
    hal_can_frame_t rx[FAKE_HAL_RX_MAX]; /* received in order, one per hal_can_receive */
    size_t rx_count;                     /* frames queued in rx */
    int tick_start_rc;                   /* hal_tick_start's return (HAL_OK after reset) */
    int tick_done_rc;                    /* hal_tick_done's return */
    int send_rc;                         /* hal_can_send's return */
    int demand_rc;                       /* hal_demand_read's return (HAL_ERR_CHANNEL after reset: no sensors) */
    int32_t demand_pedal_permille;       /* hal_demand_read's pedal travel A, 0..1000 */
    int32_t demand_pedal_b_permille;     /* hal_demand_read's pedal travel B, 0..1000 */
    int32_t demand_mcp_kPa;              /* hal_demand_read's master-cylinder pressure */
    uint32_t tick_wait_ok;               /* hal_tick_wait calls that return HAL_OK before HAL_ERR_STOPPED */
    uint32_t now_us;                     /* hal_time_now_us's value */
    uint32_t tick_step_us;               /* added to now_us by each hal_tick_wait that returns HAL_OK */
    uint32_t exec_events;                /* HAL_EXEC_* bits the next hal_exec_faults returns once, then cleared */
    uint32_t exec_states;                /* HAL_EXEC_* bits every hal_exec_faults returns while set */
    uint32_t exec_events_late;           /* HAL_EXEC_* bits raised by the first hal_can_send of a tick
                                          * (a fault that comes while the step runs), then cleared */

    /* Record, written by the fake. */
    size_t rx_next;                      /* next frame of rx to hand out */
    hal_can_frame_t sent[FAKE_HAL_TX_MAX];
    uint32_t send_calls;                 /* every hal_can_send call, also beyond FAKE_HAL_TX_MAX */
    uint32_t kicks;                      /* hal_watchdog_kick calls */
    uint32_t lamp_calls;                 /* hal_brake_lamp_set calls */
    bool lamp_on;                        /* last value set */
    uint32_t tick_start_calls;
    uint32_t tick_start_us;              /* period of the last hal_tick_start */
    uint32_t tick_wait_calls;
    uint32_t tick_done_calls;
    uint32_t demand_calls;
    uint32_t exec_calls;                 /* hal_exec_faults calls */
    fake_hal_call_t log[FAKE_HAL_LOG_MAX];
    uint32_t fv_stored;                  /* the freshness store (hal_fv_load / hal_fv_store) */
    int fv_load_rc;                      /* hal_fv_load's return (HAL_OK after reset) */
    int fv_store_rc;                     /* hal_fv_store's return (HAL_OK after reset) */
    uint32_t fv_store_calls;
    int random_rc;                       /* hal_random_fill's return (HAL_OK after reset) */
    uint8_t random_next;                 /* the next byte hal_random_fill gives (counts up) */
    uint32_t flush_calls;                /* hal_can_flush calls */
    uint32_t flushed_at_send;            /* send_calls at the last hal_can_flush */
    uint32_t log_count;                  /* every call, also beyond FAKE_HAL_LOG_MAX */
    /* XCP transport: packet size (0 after reset: no transport), packets to
     * receive (script) and sent (record, later ones only counted), and
     * hal_xcp_address as the pointer's low 32 bits. */
    uint32_t xcp_packet_max;
    uint8_t xcp_rx[FAKE_HAL_XCP_MAX][FAKE_HAL_XCP_LEN];
    uint32_t xcp_rx_len[FAKE_HAL_XCP_MAX];
    uint32_t xcp_rx_count;
    uint32_t xcp_rx_next;
    int xcp_send_rc;                     /* hal_xcp_send's return (HAL_OK after reset) */
    uint8_t xcp_tx[FAKE_HAL_XCP_MAX][FAKE_HAL_XCP_LEN];
    uint32_t xcp_tx_len[FAKE_HAL_XCP_MAX];
    uint32_t xcp_tx_count;               /* every hal_xcp_send that returned HAL_OK */
} fake_hal_t;

/* The one fake board (defined in fake_hal.c). */
extern fake_hal_t fake_hal;

/* Clear the record and set the script to a board with no frames, no demand
 * sensors (HAL_ERR_CHANNEL), every other call HAL_OK, time 0, no ticks.
 * hal_adc_read_mV always answers HAL_ERR_CHANNEL (the loop reads no channel). */
void fake_hal_reset(void);

/* Queue f for hal_can_receive (a queue handed out completely starts over at
 * rx[0]). Returns HAL_OK, HAL_ERR_NULL or HAL_ERR_BUSY (FAKE_HAL_RX_MAX
 * frames waiting). */
int fake_hal_rx_push(const hal_can_frame_t *f);

/* Queue one XCP command packet for hal_xcp_receive. HAL_OK, HAL_ERR_NULL
 * or HAL_ERR_BUSY (queue full or packet too long). */
int fake_hal_xcp_push(const uint8_t *pkt, uint32_t len);

/* Number of calls of kind c recorded in log (the first FAKE_HAL_LOG_MAX). */
uint32_t fake_hal_calls(fake_hal_call_t c);

#endif /* FAKE_HAL_H */
