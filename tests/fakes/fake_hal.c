/* SPDX-License-Identifier: MIT */
#include "fake_hal.h"

fake_hal_t fake_hal;

static void record(fake_hal_call_t c)
{
    if (fake_hal.log_count < FAKE_HAL_LOG_MAX) {
        fake_hal.log[fake_hal.log_count] = c;
    }
    fake_hal.log_count++;
}

void fake_hal_reset(void)
{
    fake_hal = (fake_hal_t){0};
    fake_hal.tick_start_rc = HAL_OK;
    fake_hal.tick_done_rc = HAL_OK;
    fake_hal.send_rc = HAL_OK;
    fake_hal.demand_rc = HAL_ERR_CHANNEL;
    fake_hal.fv_load_rc = HAL_OK;
    fake_hal.fv_store_rc = HAL_OK;
    fake_hal.random_rc = HAL_OK;
    fake_hal.xcp_send_rc = HAL_OK;
}

int fake_hal_xcp_push(const uint8_t *pkt, uint32_t len)
{
    if (pkt == NULL) {
        return HAL_ERR_NULL;
    }
    if (fake_hal.xcp_rx_count >= FAKE_HAL_XCP_MAX || len > FAKE_HAL_XCP_LEN) {
        return HAL_ERR_BUSY;
    }
    for (uint32_t i = 0u; i < len; i++) {
        fake_hal.xcp_rx[fake_hal.xcp_rx_count][i] = pkt[i];
    }
    fake_hal.xcp_rx_len[fake_hal.xcp_rx_count] = len;
    fake_hal.xcp_rx_count++;
    return HAL_OK;
}

uint32_t hal_xcp_packet_max(void)
{
    return fake_hal.xcp_packet_max;
}

int hal_xcp_receive(uint8_t *pkt, uint32_t cap, uint32_t *len)
{
    if (pkt == NULL || len == NULL) {
        return HAL_ERR_NULL;
    }
    if (fake_hal.xcp_packet_max == 0u) {
        return HAL_ERR_CHANNEL;
    }
    if (fake_hal.xcp_rx_next >= fake_hal.xcp_rx_count) {
        return HAL_ERR_EMPTY;
    }
    const uint32_t k = fake_hal.xcp_rx_next++;
    const uint32_t n = (fake_hal.xcp_rx_len[k] < cap) ? fake_hal.xcp_rx_len[k] : cap;
    for (uint32_t i = 0u; i < n; i++) {
        pkt[i] = fake_hal.xcp_rx[k][i];
    }
    *len = n;
    return HAL_OK;
}

int hal_xcp_send(const uint8_t *pkt, uint32_t len)
{
    if (pkt == NULL) {
        return HAL_ERR_NULL;
    }
    if (fake_hal.xcp_send_rc != HAL_OK) {
        return fake_hal.xcp_send_rc;
    }
    if (fake_hal.xcp_tx_count < FAKE_HAL_XCP_MAX) {
        for (uint32_t i = 0u; i < len && i < FAKE_HAL_XCP_LEN; i++) {
            fake_hal.xcp_tx[fake_hal.xcp_tx_count][i] = pkt[i];
        }
        fake_hal.xcp_tx_len[fake_hal.xcp_tx_count] = len;
    }
    fake_hal.xcp_tx_count++;
    return HAL_OK;
}

int hal_xcp_address(const void *p, uint32_t *addr)
{
    if (p == NULL || addr == NULL) {
        return HAL_ERR_NULL;
    }
    *addr = (uint32_t)((uintptr_t)p & 0xFFFFFFFFu);
    return HAL_OK;
}

int hal_random_fill(uint8_t *out, uint32_t n)
{
    if (out == NULL) {
        return HAL_ERR_NULL;
    }
    for (uint32_t i = 0u; i < n; i++) {
        out[i] = fake_hal.random_next++;
    }
    return fake_hal.random_rc;
}

int hal_fv_load(uint32_t *fv)
{
    if (fv == NULL) {
        return HAL_ERR_NULL;
    }
    *fv = fake_hal.fv_stored;
    return fake_hal.fv_load_rc;
}

int hal_fv_store(uint32_t fv)
{
    fake_hal.fv_store_calls++;
    if (fake_hal.fv_store_rc == HAL_OK) {
        fake_hal.fv_stored = fv;
    }
    return fake_hal.fv_store_rc;
}

int hal_can_flush(void)
{
    fake_hal.flush_calls++;
    fake_hal.flushed_at_send = fake_hal.send_calls;
    return HAL_OK;
}

int fake_hal_rx_push(const hal_can_frame_t *f)
{
    if (f == NULL) {
        return HAL_ERR_NULL;
    }
    if (fake_hal.rx_next == fake_hal.rx_count) { /* all handed out: start the queue over */
        fake_hal.rx_next = 0u;
        fake_hal.rx_count = 0u;
    }
    if (fake_hal.rx_count >= FAKE_HAL_RX_MAX) {
        return HAL_ERR_BUSY;
    }
    fake_hal.rx[fake_hal.rx_count++] = *f;
    return HAL_OK;
}

uint32_t fake_hal_calls(fake_hal_call_t c)
{
    uint32_t n = 0u;
    const uint32_t logged = (fake_hal.log_count < FAKE_HAL_LOG_MAX) ? fake_hal.log_count : FAKE_HAL_LOG_MAX;
    for (uint32_t i = 0u; i < logged; i++) {
        if (fake_hal.log[i] == c) {
            n++;
        }
    }
    return n;
}

uint32_t hal_time_now_us(void)
{
    record(FAKE_HAL_CALL_TIME_NOW);
    return fake_hal.now_us;
}

int hal_can_send(const hal_can_frame_t *frame)
{
    record(FAKE_HAL_CALL_CAN_SEND);
    if (frame == NULL) {
        return HAL_ERR_NULL;
    }
    fake_hal.exec_events |= fake_hal.exec_events_late;
    fake_hal.exec_events_late = 0u;
    if (fake_hal.send_calls < FAKE_HAL_TX_MAX) {
        fake_hal.sent[fake_hal.send_calls] = *frame;
    }
    fake_hal.send_calls++;
    return fake_hal.send_rc;
}

int hal_can_receive(hal_can_frame_t *frame)
{
    record(FAKE_HAL_CALL_CAN_RECEIVE);
    if (frame == NULL) {
        return HAL_ERR_NULL;
    }
    if (fake_hal.rx_next >= fake_hal.rx_count) {
        return HAL_ERR_EMPTY;
    }
    *frame = fake_hal.rx[fake_hal.rx_next++];
    return HAL_OK;
}

int hal_adc_read_mV(uint8_t ch, int32_t *out_mV)
{
    (void)ch;
    record(FAKE_HAL_CALL_ADC_READ);
    return (out_mV == NULL) ? HAL_ERR_NULL : HAL_ERR_CHANNEL;
}

void hal_brake_lamp_set(bool on)
{
    record(FAKE_HAL_CALL_LAMP_SET);
    fake_hal.lamp_calls++;
    fake_hal.lamp_on = on;
}

void hal_watchdog_kick(void)
{
    record(FAKE_HAL_CALL_WATCHDOG_KICK);
    fake_hal.kicks++;
}

int hal_tick_start(uint32_t tick_us)
{
    record(FAKE_HAL_CALL_TICK_START);
    fake_hal.tick_start_calls++;
    fake_hal.tick_start_us = tick_us;
    return fake_hal.tick_start_rc;
}

int hal_tick_wait(void)
{
    record(FAKE_HAL_CALL_TICK_WAIT);
    fake_hal.tick_wait_calls++;
    if (fake_hal.tick_wait_calls > fake_hal.tick_wait_ok) {
        return HAL_ERR_STOPPED;
    }
    fake_hal.now_us += fake_hal.tick_step_us; /* wraps like the boards' clocks */
    return HAL_OK;
}

int hal_tick_done(void)
{
    record(FAKE_HAL_CALL_TICK_DONE);
    fake_hal.tick_done_calls++;
    return fake_hal.tick_done_rc;
}

int hal_demand_read(int32_t *pedal_permille, int32_t *pedal_b_permille, int32_t *master_cyl_pressure_kPa)
{
    record(FAKE_HAL_CALL_DEMAND_READ);
    fake_hal.demand_calls++;
    if (pedal_permille == NULL || pedal_b_permille == NULL || master_cyl_pressure_kPa == NULL) {
        return HAL_ERR_NULL;
    }
    if (fake_hal.demand_rc != HAL_OK) {
        return fake_hal.demand_rc;
    }
    *pedal_permille = fake_hal.demand_pedal_permille;
    *pedal_b_permille = fake_hal.demand_pedal_b_permille;
    *master_cyl_pressure_kPa = fake_hal.demand_mcp_kPa;
    return HAL_OK;
}

uint32_t hal_exec_faults(void)
{
    record(FAKE_HAL_CALL_EXEC_FAULTS);
    fake_hal.exec_calls++;
    const uint32_t f = fake_hal.exec_events | fake_hal.exec_states;
    fake_hal.exec_events = 0u;
    return f;
}
