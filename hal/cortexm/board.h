/* SPDX-License-Identifier: MIT */
/*
 * The one place that states the VCU board assumptions of the STM32F405/407
 * image: clocks, pins, CAN bit timing, sensor scalings, watchdog timeout and
 * the control-tick scheduler. hal_tick_start(calib->tick_us) (hal.h, from the
 * application's app_init) starts the board once before the control loop;
 * hal_tick_wait() blocks until the next SysTick control tick.
 *
 * Clocks: 8 MHz HSE crystal -> PLL (M 8, N 336, P 2, Q 7) -> SYSCLK 168 MHz,
 * AHB 168 MHz, APB1 42 MHz (TIM2 clock 84 MHz), APB2 84 MHz, 48 MHz for USB;
 * flash 5 wait states (3.3 V supply, RM0090 table 10). No FPU use: the
 * firmware is integer-only and the image is built soft-float.
 * Pins: CAN1 RX PB8 / TX PB9 (AF9) to a 3.3 V transceiver; pedal travel
 * sensor A PA0 (ADC1_IN0); master-cylinder pressure sensor PA1 (ADC1_IN1);
 * pedal travel sensor B PA2 (ADC1_IN2, its own supply and wiring: the
 * demand vote needs it independent of A), all through a divider to 0..3.3 V; brake-lamp high-side driver enable
 * PC6, push-pull, high = lamp on.
 */
#ifndef BOARD_H
#define BOARD_H

#include <stdint.h>

/* Clocks */
#define BOARD_HSE_HZ 8000000u
#define BOARD_SYSCLK_HZ 168000000u
#define BOARD_APB1_HZ 42000000u
#define BOARD_TIM2_HZ 84000000u    /* APB1 timer clock: 2 x APB1 when APB1 is divided */
#define BOARD_FLASH_WAIT_STATES 5u

/* Control tick: the calibration's tick_us (5 ms for every shipped vehicle);
 * hal_tick_start() is given calib->tick_us and programs SysTick from it. */
#define BOARD_TICK_US_MIN 1000u
#define BOARD_TICK_US_MAX 50000u   /* SysTick is 24 bits: 99 ms at 168 MHz */

/* CAN1: 500 kbit/s = 42 MHz / (prescaler 6 x 14 tq); 1 + 11 + 2 tq, sample
 * point 85.7 %, SJW 1 tq. */
#define BOARD_CAN_BITRATE 500000u
#define BOARD_CAN_PRESCALER 6u
#define BOARD_CAN_TS1_TQ 11u
#define BOARD_CAN_TS2_TQ 2u
#define BOARD_CAN_SJW_TQ 1u
_Static_assert(BOARD_APB1_HZ / (BOARD_CAN_PRESCALER * (1u + BOARD_CAN_TS1_TQ + BOARD_CAN_TS2_TQ)) ==
                   BOARD_CAN_BITRATE,
               "CAN bit timing does not give the bit rate");

/* Pins */
#define BOARD_CAN_RX_PIN 8u        /* port B */
#define BOARD_CAN_TX_PIN 9u        /* port B */
#define BOARD_CAN_AF 9u
#define BOARD_LAMP_PIN 6u          /* port C */

/* ADC: 12 bits, reference 3300 mV; hal_adc_read_mV channel numbers. */
#define BOARD_ADC_VREF_mV 3300
#define BOARD_ADC_FULL_SCALE 4095
#define BOARD_ADC_CH_PEDAL 0u      /* ADC1_IN0, PA0 */
#define BOARD_ADC_CH_MCP 1u        /* ADC1_IN1, PA1 */
#define BOARD_ADC_CH_PEDAL_B 2u    /* ADC1_IN2, PA2 */
#define BOARD_ADC_CHANNELS 3u
#define BOARD_ADC_TIMEOUT_LOOPS 10000u /* a conversion takes ~5 us; give up after ~0.3 ms */

/* Sensor scalings at the ADC pin (after the divider), linear between the
 * points; outside them the sensor is considered broken. */
#define BOARD_PEDAL_ZERO_mV 330    /* 0 permille travel */
#define BOARD_PEDAL_FULL_mV 2970   /* 1000 permille travel (both pedal sensors) */
#define BOARD_MCP_ZERO_mV 330      /* 0 kPa */
#define BOARD_MCP_FULL_mV 2970     /* BOARD_MCP_FULL_kPa */
#define BOARD_MCP_FULL_kPa 20000
#define BOARD_SENSOR_MARGIN_mV 150 /* tolerated beyond the end points before "broken" */

/* Independent watchdog: LSI 32 kHz nominal (17..47 kHz), prescaler /8,
 * reload 200: 50 ms nominal, at least 34 ms, i.e. several control ticks. */
#define BOARD_IWDG_PR_DIV8 1u
#define BOARD_IWDG_RELOAD 200u

/* CAN frames lost because the receive ring was full (only goes up). */
uint32_t board_can_rx_dropped(void);

#endif /* BOARD_H */
