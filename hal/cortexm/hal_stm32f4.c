/* SPDX-License-Identifier: MIT */
/*
 * hal/hal.h for the STM32F405/407 VCU (board assumptions in board.h):
 * TIM2 as the microsecond clock, bxCAN1 with receive interrupt into a ring
 * and three transmit mailboxes, ADC1 single conversions, IWDG, stop-lamp
 * GPIO, the SysTick control tick behind hal_tick_*, the scaling and range
 * check of the board's pedal-travel and master-cylinder sensors
 * (hal_demand_read), and the execution faults (hal_exec_faults).
 */
#include <stddef.h>

#include "board.h"
#include "can_ids.h"
#include "can_ring.h"
#include "hal.h"
#include "startup.h"
#include "stm32f4_regs.h"
#include "xcp_can.h"

#define CLOCK_READY_LOOPS 1000000u /* HSE and PLL lock take < 2 ms */
#define CAN_INIT_LOOPS 1000000u    /* initialisation-mode handshake */
#define PRIO_CAN_RX 0x40u          /* NVIC priority (upper 4 bits used) */
#define PRIO_SYSTICK 0x80u
#define PERMILLE_FULL 1000

static can_ring_t can_rx;
static can_ring_t xcp_rx;             /* XCP command frames (xcp_can.h), kept apart from the bus's */
static volatile uint32_t tick_count;  /* SysTick interrupts since start */
static uint32_t tick_seen;            /* last tick_count the loop acted on */
static bool ticks_missed;             /* hal_tick_wait found more than one tick elapsed */
static volatile uint32_t can_fifo_overruns; /* frames the CAN FIFO lost before the interrupt took them */
static uint32_t rx_lost_seen;         /* can_rx.dropped + can_fifo_overruns at the last hal_exec_faults */
static bool sensor_out_of_range;      /* the last hal_demand_read found a sensor outside range + margin */
static const uint32_t can_rx_ids[CAN_RX_ID_COUNT] = CAN_RX_ID_LIST;
_Static_assert(CAN_RX_ID_COUNT <= 2u * 14u, "two IDs per CAN1 filter bank, 14 banks");

static bool wait_set(volatile uint32_t *reg, uint32_t mask, uint32_t want, uint32_t loops)
{
    for (uint32_t i = 0u; i < loops; i++) {
        if ((*reg & mask) == want) {
            return true;
        }
    }
    return false;
}

/* HSE + PLL to 168 MHz; if the crystal does not start, stay on the 16 MHz
 * HSI so the watchdog and the safe state still work (timings then scale). */
static void clock_init(void)
{
    FLASH_ACR = FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN | BOARD_FLASH_WAIT_STATES;
    RCC_CR |= RCC_CR_HSEON;
    if (!wait_set(&RCC_CR, RCC_CR_HSERDY, RCC_CR_HSERDY, CLOCK_READY_LOOPS)) {
        return;
    }
    RCC_PLLCFGR = (8u << RCC_PLLCFGR_PLLM_SHIFT) | (336u << RCC_PLLCFGR_PLLN_SHIFT) |
                  (0u << RCC_PLLCFGR_PLLP_SHIFT) | RCC_PLLCFGR_PLLSRC_HSE | (7u << RCC_PLLCFGR_PLLQ_SHIFT);
    RCC_CR |= RCC_CR_PLLON;
    if (!wait_set(&RCC_CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY, CLOCK_READY_LOOPS)) {
        return;
    }
    RCC_CFGR = RCC_CFGR_HPRE_DIV1 | RCC_CFGR_PPRE1_DIV4 | RCC_CFGR_PPRE2_DIV2 | RCC_CFGR_SW_PLL;
    (void)wait_set(&RCC_CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL, CLOCK_READY_LOOPS);
}

static void gpio_mode(uint32_t port, uint32_t pin, uint32_t mode)
{
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2u * pin))) | (mode << (2u * pin));
}

static void gpio_af(uint32_t port, uint32_t pin, uint32_t af)
{
    const uint32_t shift = 4u * (pin & 7u);
    GPIO_AFR(port, pin) = (GPIO_AFR(port, pin) & ~(15u << shift)) | (af << shift);
    gpio_mode(port, pin, GPIO_MODE_AF);
}

static void gpio_init(void)
{
    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOAEN | RCC_AHB1ENR_GPIOBEN | RCC_AHB1ENR_GPIOCEN;
    gpio_mode(GPIO_PORT_A, BOARD_ADC_CH_PEDAL, GPIO_MODE_ANALOG); /* PA0 = IN0 */
    gpio_mode(GPIO_PORT_A, BOARD_ADC_CH_MCP, GPIO_MODE_ANALOG);   /* PA1 = IN1 */
    gpio_mode(GPIO_PORT_A, BOARD_ADC_CH_PEDAL_B, GPIO_MODE_ANALOG); /* PA2 = IN2 */
    gpio_af(GPIO_PORT_B, BOARD_CAN_RX_PIN, BOARD_CAN_AF);
    gpio_af(GPIO_PORT_B, BOARD_CAN_TX_PIN, BOARD_CAN_AF);
    GPIO_BSRR(GPIO_PORT_C) = 1u << (BOARD_LAMP_PIN + 16u); /* lamp off before the pin drives */
    gpio_mode(GPIO_PORT_C, BOARD_LAMP_PIN, GPIO_MODE_OUTPUT);
}

static void timer_init(void)
{
    RCC_APB1ENR |= RCC_APB1ENR_TIM2EN;
    TIM2_PSC = BOARD_TIM2_HZ / 1000000u - 1u;
    TIM2_ARR = 0xFFFFFFFFu; /* wraps at 2^32 us, as hal_time_now_us() promises */
    TIM2_EGR = TIM_EGR_UG;  /* load the prescaler now */
    TIM2_CNT = 0u;
    TIM2_CR1 = TIM_CR1_CEN;
}

/* Two identifiers per bank in 32-bit list mode, all into FIFO 0. */
static void can_filters_init(void)
{
    CAN_FMR = CAN_FMR_FINIT | (14u << CAN_FMR_CAN2SB_SHIFT);
    CAN_FA1R = 0u;
    uint32_t used = 0u;
    for (uint32_t i = 0u; i < CAN_RX_ID_COUNT; i += 2u) {
        const uint32_t bank = i / 2u;
        const uint32_t id_a = can_rx_ids[i] << CAN_XIR_STID_SHIFT;
        const uint32_t id_b = (i + 1u < CAN_RX_ID_COUNT) ? (can_rx_ids[i + 1u] << CAN_XIR_STID_SHIFT) : id_a;
        CAN_FR1(bank) = id_a;
        CAN_FR2(bank) = id_b;
        used |= 1u << bank;
    }
    /* The calibration tool's commands in a bank of their own. */
    const uint32_t xcp_bank = (CAN_RX_ID_COUNT + 1u) / 2u;
    CAN_FR1(xcp_bank) = CAN_ID_XCP_CMD << CAN_XIR_STID_SHIFT;
    CAN_FR2(xcp_bank) = CAN_ID_XCP_CMD << CAN_XIR_STID_SHIFT;
    used |= 1u << xcp_bank;
    CAN_FS1R = used;  /* 32-bit scale */
    CAN_FM1R = used;  /* identifier list, not mask */
    CAN_FFA1R = 0u;   /* FIFO 0 */
    CAN_FA1R = used;
    CAN_FMR &= ~CAN_FMR_FINIT;
}

static void can_init(void)
{
    can_ring_init(&can_rx);
    can_ring_init(&xcp_rx);
    RCC_APB1ENR |= RCC_APB1ENR_CAN1EN;
    CAN_MCR = CAN_MCR_INRQ | CAN_MCR_TXFP | CAN_MCR_ABOM | CAN_MCR_DBF; /* also leaves sleep */
    if (!wait_set(&CAN_MSR, CAN_MSR_INAK | CAN_MSR_SLAK, CAN_MSR_INAK, CAN_INIT_LOOPS)) {
        return; /* controller dead: hal_can_send() reports HAL_ERR_IO */
    }
    CAN_BTR = (BOARD_CAN_PRESCALER - 1u) | ((BOARD_CAN_TS1_TQ - 1u) << CAN_BTR_TS1_SHIFT) |
              ((BOARD_CAN_TS2_TQ - 1u) << CAN_BTR_TS2_SHIFT) | ((BOARD_CAN_SJW_TQ - 1u) << CAN_BTR_SJW_SHIFT);
    can_filters_init();
    CAN_IER = CAN_IER_FMPIE0;
    cm_nvic_enable(CAN1_RX0_IRQn, PRIO_CAN_RX);
    CAN_MCR &= ~CAN_MCR_INRQ;
    (void)wait_set(&CAN_MSR, CAN_MSR_INAK, 0u, CAN_INIT_LOOPS);
}

static void adc_init(void)
{
    RCC_APB2ENR |= RCC_APB2ENR_ADC1EN;
    ADC_CCR = ADC_CCR_ADCPRE_DIV4; /* 84 MHz / 4 = 21 MHz, below the 36 MHz limit */
    ADC1_CR1 = 0u;                 /* 12 bits, no scan */
    ADC1_SMPR2 = (ADC_SMP_84_CYCLES << (3u * BOARD_ADC_CH_PEDAL)) | (ADC_SMP_84_CYCLES << (3u * BOARD_ADC_CH_MCP)) |
                 (ADC_SMP_84_CYCLES << (3u * BOARD_ADC_CH_PEDAL_B));
    ADC1_SQR1 = 0u;                /* one conversion per sequence */
    ADC1_CR2 = ADC_CR2_ADON;
}

static void watchdog_init(void)
{
    IWDG_KR = IWDG_KEY_START; /* starts the LSI too; cannot be stopped again */
    IWDG_KR = IWDG_KEY_UNLOCK;
    IWDG_PR = BOARD_IWDG_PR_DIV8;
    IWDG_RLR = BOARD_IWDG_RELOAD;
    (void)wait_set(&IWDG_SR, IWDG_SR_BUSY, 0u, CLOCK_READY_LOOPS);
    IWDG_KR = IWDG_KEY_RELOAD;
}

/* Clocks, GPIO, TIM2 (1 MHz free-running, hal_time_now_us), CAN1 with its
 * filters, ADC1, the watchdog and a SysTick at tick_us; nothing is started
 * for a period outside BOARD_TICK_US_MIN..MAX. */
int hal_tick_start(uint32_t tick_us)
{
    if (tick_us < BOARD_TICK_US_MIN || tick_us > BOARD_TICK_US_MAX) {
        return HAL_ERR_RANGE;
    }
    clock_init();
    gpio_init();
    timer_init();
    adc_init();
    can_init();
    watchdog_init();
    CM_SCB_SHPR3 = (CM_SCB_SHPR3 & 0x00FFFFFFu) | ((uint32_t)PRIO_SYSTICK << 24);
    CM_SYST_RVR = (BOARD_SYSCLK_HZ / 1000000u) * tick_us - 1u;
    CM_SYST_CVR = 0u;
    CM_SYST_CSR = CM_SYST_CSR_ENABLE | CM_SYST_CSR_TICKINT | CM_SYST_CSR_CLKSOURCE;
    return HAL_OK;
}

void startup_isr_systick(void)
{
    tick_count = tick_count + 1u;
}

/* Sleep until the next SysTick control tick; ticks missed meanwhile are not
 * caught up (the next step sees the elapsed time) but reported as
 * HAL_EXEC_TICK_OVERRUN. */
int hal_tick_wait(void)
{
    while (tick_count == tick_seen) {
        cm_wait_for_interrupt();
    }
    const uint32_t now = tick_count;
    if (now - tick_seen > 1u) {
        ticks_missed = true; /* a step outlasted a whole period: reported by hal_exec_faults */
    }
    tick_seen = now;
    return HAL_OK;
}

uint32_t board_can_rx_dropped(void)
{
    return can_rx.dropped;
}

/* Drain FIFO 0 into the ring: one interrupt may find up to three frames. */
void startup_isr_can1_rx0(void)
{
    while ((CAN_RF0R & CAN_RF0R_FMP0_MASK) != 0u) {
        const uint32_t rir = CAN_RI0R;
        const uint32_t rdtr = CAN_RDT0R;
        const uint32_t lo = CAN_RDL0R;
        const uint32_t hi = CAN_RDH0R;
        hal_can_frame_t f;
        f.extended = (rir & CAN_XIR_IDE) != 0u;
        f.id = f.extended ? (rir >> CAN_XIR_EXID_SHIFT) : (rir >> CAN_XIR_STID_SHIFT);
        const uint32_t dlc = rdtr & 15u;
        f.dlc = (uint8_t)(dlc > HAL_CAN_DLC_MAX ? HAL_CAN_DLC_MAX : dlc);
        for (uint32_t i = 0u; i < 4u; i++) {
            f.data[i] = (uint8_t)(lo >> (8u * i));
            f.data[i + 4u] = (uint8_t)(hi >> (8u * i));
        }
        /* a full ring counts the loss */
        (void)can_ring_push(xcp_can_is_cmd(&f) ? &xcp_rx : &can_rx, &f);
        CAN_RF0R = CAN_RF0R_RFOM0;
    }
    if ((CAN_RF0R & CAN_RF0R_FOVR0) != 0u) {
        can_fifo_overruns = can_fifo_overruns + 1u; /* hardware overrun: a frame is gone */
        CAN_RF0R = CAN_RF0R_FOVR0;
    }
}

uint32_t hal_time_now_us(void)
{
    return TIM2_CNT;
}

/* Overrun: a tick was missed, or the next SysTick already came while this
 * step still runs. Receive overflow: the ring or the FIFO lost frames since
 * the last call. Transmit error: a mailbox reported an error (cleared here)
 * or the controller is error passive. Bus-off and sensor range: states. */
uint32_t hal_exec_faults(void)
{
    uint32_t f = 0u;
    if (ticks_missed || tick_count != tick_seen) {
        f |= HAL_EXEC_TICK_OVERRUN;
        ticks_missed = false;
    }
    const uint32_t lost = can_rx.dropped + can_fifo_overruns;
    if (lost != rx_lost_seen) {
        f |= HAL_EXEC_RX_OVERFLOW;
        rx_lost_seen = lost;
    }
    const uint32_t esr = CAN_ESR;
    if ((esr & CAN_ESR_BOFF) != 0u) {
        f |= HAL_EXEC_BUS_OFF;
    }
    const uint32_t terr = CAN_TSR_TERR0 | (CAN_TSR_TERR0 << 8) | (CAN_TSR_TERR0 << 16);
    const uint32_t tsr = CAN_TSR;
    if ((tsr & terr) != 0u || (esr & CAN_ESR_EPVF) != 0u) {
        f |= HAL_EXEC_TX_ERROR;
    }
    /* Clear the error flags of the mailboxes that completed with one (RQCP
     * write-1-to-clear also clears TXOK, ALST and TERR of that mailbox). */
    uint32_t clear = 0u;
    for (uint32_t mb = 0u; mb < 3u; mb++) {
        if ((tsr & (CAN_TSR_TERR0 << (8u * mb))) != 0u) {
            clear |= CAN_TSR_RQCP0 << (8u * mb);
        }
    }
    if (clear != 0u) {
        CAN_TSR = clear;
    }
    if (sensor_out_of_range) {
        f |= HAL_EXEC_SENSOR_RANGE;
    }
    return f;
}

int hal_can_send(const hal_can_frame_t *frame)
{
    if (frame == NULL) {
        return HAL_ERR_NULL;
    }
    if (frame->dlc > HAL_CAN_DLC_MAX) {
        return HAL_ERR_IO;
    }
    if ((CAN_ESR & CAN_ESR_BOFF) != 0u) {
        return HAL_ERR_IO;
    }
    const uint32_t tsr = CAN_TSR;
    if ((tsr & (7u * CAN_TSR_TME0)) == 0u) {
        return HAL_ERR_BUSY;
    }
    const uint32_t mb = (tsr >> CAN_TSR_CODE_SHIFT) & 3u; /* next empty mailbox */
    uint32_t lo = 0u;
    uint32_t hi = 0u;
    for (uint32_t i = 0u; i < 4u; i++) {
        lo |= (uint32_t)frame->data[i] << (8u * i);
        hi |= (uint32_t)frame->data[i + 4u] << (8u * i);
    }
    CAN_TDTR(mb) = frame->dlc;
    CAN_TDLR(mb) = lo;
    CAN_TDHR(mb) = hi;
    const uint32_t id = frame->extended ? ((frame->id & 0x1FFFFFFFu) << CAN_XIR_EXID_SHIFT) | CAN_XIR_IDE
                                        : (frame->id & 0x7FFu) << CAN_XIR_STID_SHIFT;
    CAN_TIR(mb) = id | CAN_TIR_TXRQ;
    return HAL_OK;
}

int hal_can_receive(hal_can_frame_t *frame)
{
    if (frame == NULL) {
        return HAL_ERR_NULL;
    }
    return can_ring_pop(&can_rx, frame) == CAN_RING_OK ? HAL_OK : HAL_ERR_EMPTY;
}

int hal_adc_read_mV(uint8_t ch, int32_t *out_mV)
{
    if (out_mV == NULL) {
        return HAL_ERR_NULL;
    }
    if (ch >= BOARD_ADC_CHANNELS) {
        return HAL_ERR_CHANNEL;
    }
    ADC1_SQR3 = ch; /* channel number equals ADC1_IN number (PA0, PA1) */
    ADC1_SR = 0u;
    ADC1_CR2 = ADC_CR2_ADON | ADC_CR2_SWSTART;
    if (!wait_set(&ADC1_SR, ADC_SR_EOC, ADC_SR_EOC, BOARD_ADC_TIMEOUT_LOOPS)) {
        return HAL_ERR_IO;
    }
    const int32_t raw = (int32_t)(ADC1_DR & 0xFFFu);
    /* raw <= 4095 so raw * 3300 fits easily; rounded to nearest mV. */
    *out_mV = (raw * BOARD_ADC_VREF_mV + BOARD_ADC_FULL_SCALE / 2) / BOARD_ADC_FULL_SCALE;
    return HAL_OK;
}

void hal_brake_lamp_set(bool on)
{
    GPIO_BSRR(GPIO_PORT_C) = on ? (1u << BOARD_LAMP_PIN) : (1u << (BOARD_LAMP_PIN + 16u));
}

void hal_watchdog_kick(void)
{
    IWDG_KR = IWDG_KEY_RELOAD;
}

/* bxCAN mailboxes send by themselves: nothing to flush per tick. */
int hal_tick_done(void)
{
    return HAL_OK;
}

/* A sensor voltage outside its end points widened by BOARD_SENSOR_MARGIN_mV
 * is a broken wire, short or supply fault, not a reading. */
static bool sensor_in_range(int32_t mV, int32_t zero_mV, int32_t full_mV)
{
    return mV >= zero_mV - BOARD_SENSOR_MARGIN_mV && mV <= full_mV + BOARD_SENSOR_MARGIN_mV;
}

/* Linear sensor scaling, clamped to [0, full] inside the margin only
 * (sensor_in_range is checked first); (mV - zero) <= 3300 and full <= 20000
 * keep the product far inside int32. */
static int32_t scale_sensor(int32_t mV, int32_t zero_mV, int32_t full_mV, int32_t full)
{
    int32_t x = mV - zero_mV;
    if (x < 0) {
        x = 0;
    }
    const int32_t span = full_mV - zero_mV;
    if (x > span) {
        x = span;
    }
    return (x * full + span / 2) / span;
}

int hal_demand_read(int32_t *pedal_permille, int32_t *pedal_b_permille, int32_t *master_cyl_pressure_kPa)
{
    if (pedal_permille == NULL || pedal_b_permille == NULL || master_cyl_pressure_kPa == NULL) {
        return HAL_ERR_NULL;
    }
    int32_t pedal_mV = 0;
    int32_t pedal_b_mV = 0;
    int32_t mcp_mV = 0;
    if (hal_adc_read_mV(BOARD_ADC_CH_PEDAL, &pedal_mV) != HAL_OK ||
        hal_adc_read_mV(BOARD_ADC_CH_PEDAL_B, &pedal_b_mV) != HAL_OK ||
        hal_adc_read_mV(BOARD_ADC_CH_MCP, &mcp_mV) != HAL_OK) {
        return HAL_ERR_IO;
    }
    /* Out of range: that sensor gives no value (HAL_SENSOR_INVALID), the
     * others still do; the controller's vote leaves it out (app.h). */
    const bool pedal_ok = sensor_in_range(pedal_mV, BOARD_PEDAL_ZERO_mV, BOARD_PEDAL_FULL_mV);
    const bool pedal_b_ok = sensor_in_range(pedal_b_mV, BOARD_PEDAL_ZERO_mV, BOARD_PEDAL_FULL_mV);
    const bool mcp_ok = sensor_in_range(mcp_mV, BOARD_MCP_ZERO_mV, BOARD_MCP_FULL_mV);
    sensor_out_of_range = !pedal_ok || !pedal_b_ok || !mcp_ok;
    *pedal_permille =
        pedal_ok ? scale_sensor(pedal_mV, BOARD_PEDAL_ZERO_mV, BOARD_PEDAL_FULL_mV, PERMILLE_FULL) : HAL_SENSOR_INVALID;
    *pedal_b_permille = pedal_b_ok ? scale_sensor(pedal_b_mV, BOARD_PEDAL_ZERO_mV, BOARD_PEDAL_FULL_mV, PERMILLE_FULL)
                                   : HAL_SENSOR_INVALID;
    *master_cyl_pressure_kPa =
        mcp_ok ? scale_sensor(mcp_mV, BOARD_MCP_ZERO_mV, BOARD_MCP_FULL_mV, BOARD_MCP_FULL_kPa) : HAL_SENSOR_INVALID;
    return HAL_OK;
}

/* Frame authentication: this board has no key slot or freshness store yet
 * (docs/SECURITY.md), so the VCU image runs unauthenticated and these say
 * so; frames go out at hal_can_send, so there is nothing to flush. */
int hal_random_fill(uint8_t *out, uint32_t n)
{
    (void)n;
    return (out == NULL) ? HAL_ERR_NULL : HAL_ERR_CHANNEL;
}

int hal_fv_load(uint32_t *fv)
{
    return (fv == NULL) ? HAL_ERR_NULL : HAL_ERR_CHANNEL;
}

int hal_fv_store(uint32_t fv)
{
    (void)fv;
    return HAL_ERR_CHANNEL;
}

int hal_can_flush(void)
{
    return HAL_OK;
}

uint32_t hal_xcp_packet_max(void)
{
    return XCP_CAN_PACKET_MAX;
}

int hal_xcp_receive(uint8_t *pkt, uint32_t cap, uint32_t *len)
{
    if (pkt == NULL || len == NULL) {
        return HAL_ERR_NULL;
    }
    hal_can_frame_t f;
    if (can_ring_pop(&xcp_rx, &f) != CAN_RING_OK) {
        return HAL_ERR_EMPTY;
    }
    return xcp_can_unpack(&f, pkt, cap, len);
}

int hal_xcp_send(const uint8_t *pkt, uint32_t len)
{
    hal_can_frame_t f;
    const int rc = xcp_can_pack(pkt, len, &f);
    return (rc == HAL_OK) ? hal_can_send(&f) : rc;
}

/* The VCU runs where it is linked: an object's address is its ELF address. */
int hal_xcp_address(const void *p, uint32_t *addr)
{
    if (p == NULL || addr == NULL) {
        return HAL_ERR_NULL;
    }
    *addr = (uint32_t)(uintptr_t)p;
    return HAL_OK;
}
