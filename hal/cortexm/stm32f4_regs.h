/* SPDX-License-Identifier: MIT */
/*
 * STM32F405/407 peripheral registers the VCU HAL touches: RCC, FLASH, GPIO,
 * TIM2, bxCAN1, ADC1 and IWDG. Base addresses, offsets and bit positions are
 * taken from the STM32F405/407 reference manual (RM0090) memory map and
 * register descriptions; written for this project, no vendor header needed.
 * Included only by hal/cortexm/hal_stm32f4.c.
 */
#ifndef STM32F4_REGS_H
#define STM32F4_REGS_H

#include "cortexm_regs.h"

/* ---- RCC (0x4002 3800) */
#define RCC_BASE 0x40023800u
#define RCC_CR CM_REG32(RCC_BASE + 0x00u)
#define RCC_PLLCFGR CM_REG32(RCC_BASE + 0x04u)
#define RCC_CFGR CM_REG32(RCC_BASE + 0x08u)
#define RCC_AHB1ENR CM_REG32(RCC_BASE + 0x30u)
#define RCC_APB1ENR CM_REG32(RCC_BASE + 0x40u)
#define RCC_APB2ENR CM_REG32(RCC_BASE + 0x44u)
#define RCC_CSR CM_REG32(RCC_BASE + 0x74u)

#define RCC_CR_HSEON (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_PLLON (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)
#define RCC_PLLCFGR_PLLM_SHIFT 0u
#define RCC_PLLCFGR_PLLN_SHIFT 6u
#define RCC_PLLCFGR_PLLP_SHIFT 16u /* 0: /2, 1: /4, 2: /6, 3: /8 */
#define RCC_PLLCFGR_PLLSRC_HSE (1u << 22)
#define RCC_PLLCFGR_PLLQ_SHIFT 24u
#define RCC_CFGR_SW_PLL 2u
#define RCC_CFGR_SWS_MASK (3u << 2)
#define RCC_CFGR_SWS_PLL (2u << 2)
#define RCC_CFGR_HPRE_DIV1 (0u << 4)
#define RCC_CFGR_PPRE1_DIV4 (5u << 10)
#define RCC_CFGR_PPRE2_DIV2 (4u << 13)
#define RCC_AHB1ENR_GPIOAEN (1u << 0)
#define RCC_AHB1ENR_GPIOBEN (1u << 1)
#define RCC_AHB1ENR_GPIOCEN (1u << 2)
#define RCC_APB1ENR_TIM2EN (1u << 0)
#define RCC_APB1ENR_CAN1EN (1u << 25)
#define RCC_APB2ENR_ADC1EN (1u << 8)
#define RCC_CSR_IWDGRSTF (1u << 29)

/* ---- FLASH interface (0x4002 3C00) */
#define FLASH_ACR CM_REG32(0x40023C00u)
#define FLASH_ACR_LATENCY_MASK 7u
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN (1u << 9)
#define FLASH_ACR_DCEN (1u << 10)

/* ---- GPIO ports A..C (0x4002 0000 + 0x400 n) */
#define GPIO_BASE(port) (0x40020000u + 0x400u * (uint32_t)(port))
#define GPIO_MODER(port) CM_REG32(GPIO_BASE(port) + 0x00u)
#define GPIO_OTYPER(port) CM_REG32(GPIO_BASE(port) + 0x04u)
#define GPIO_OSPEEDR(port) CM_REG32(GPIO_BASE(port) + 0x08u)
#define GPIO_PUPDR(port) CM_REG32(GPIO_BASE(port) + 0x0Cu)
#define GPIO_IDR(port) CM_REG32(GPIO_BASE(port) + 0x10u)
#define GPIO_BSRR(port) CM_REG32(GPIO_BASE(port) + 0x18u)
#define GPIO_AFR(port, pin) CM_REG32(GPIO_BASE(port) + ((pin) < 8u ? 0x20u : 0x24u))
#define GPIO_PORT_A 0u
#define GPIO_PORT_B 1u
#define GPIO_PORT_C 2u
#define GPIO_MODE_INPUT 0u
#define GPIO_MODE_OUTPUT 1u
#define GPIO_MODE_AF 2u
#define GPIO_MODE_ANALOG 3u

/* ---- TIM2: 32-bit general-purpose timer (0x4000 0000) */
#define TIM2_BASE 0x40000000u
#define TIM2_CR1 CM_REG32(TIM2_BASE + 0x00u)
#define TIM2_EGR CM_REG32(TIM2_BASE + 0x14u)
#define TIM2_CNT CM_REG32(TIM2_BASE + 0x24u)
#define TIM2_PSC CM_REG32(TIM2_BASE + 0x28u)
#define TIM2_ARR CM_REG32(TIM2_BASE + 0x2Cu)
#define TIM_CR1_CEN (1u << 0)
#define TIM_EGR_UG (1u << 0)

/* ---- bxCAN1 (0x4000 6400) */
#define CAN1_BASE 0x40006400u
#define CAN_MCR CM_REG32(CAN1_BASE + 0x000u)
#define CAN_MSR CM_REG32(CAN1_BASE + 0x004u)
#define CAN_TSR CM_REG32(CAN1_BASE + 0x008u)
#define CAN_RF0R CM_REG32(CAN1_BASE + 0x00Cu)
#define CAN_IER CM_REG32(CAN1_BASE + 0x014u)
#define CAN_ESR CM_REG32(CAN1_BASE + 0x018u)
#define CAN_BTR CM_REG32(CAN1_BASE + 0x01Cu)
#define CAN_TIR(mb) CM_REG32(CAN1_BASE + 0x180u + 0x10u * (uint32_t)(mb))
#define CAN_TDTR(mb) CM_REG32(CAN1_BASE + 0x184u + 0x10u * (uint32_t)(mb))
#define CAN_TDLR(mb) CM_REG32(CAN1_BASE + 0x188u + 0x10u * (uint32_t)(mb))
#define CAN_TDHR(mb) CM_REG32(CAN1_BASE + 0x18Cu + 0x10u * (uint32_t)(mb))
#define CAN_RI0R CM_REG32(CAN1_BASE + 0x1B0u)
#define CAN_RDT0R CM_REG32(CAN1_BASE + 0x1B4u)
#define CAN_RDL0R CM_REG32(CAN1_BASE + 0x1B8u)
#define CAN_RDH0R CM_REG32(CAN1_BASE + 0x1BCu)
#define CAN_FMR CM_REG32(CAN1_BASE + 0x200u)
#define CAN_FM1R CM_REG32(CAN1_BASE + 0x204u)
#define CAN_FS1R CM_REG32(CAN1_BASE + 0x20Cu)
#define CAN_FFA1R CM_REG32(CAN1_BASE + 0x214u)
#define CAN_FA1R CM_REG32(CAN1_BASE + 0x21Cu)
#define CAN_FR1(bank) CM_REG32(CAN1_BASE + 0x240u + 8u * (uint32_t)(bank))
#define CAN_FR2(bank) CM_REG32(CAN1_BASE + 0x244u + 8u * (uint32_t)(bank))

#define CAN_MCR_INRQ (1u << 0)
#define CAN_MCR_SLEEP (1u << 1)
#define CAN_MCR_TXFP (1u << 2) /* transmit in request order, not by ID */
#define CAN_MCR_ABOM (1u << 6) /* automatic bus-off recovery */
#define CAN_MCR_DBF (1u << 16) /* freeze in debug */
#define CAN_MSR_INAK (1u << 0)
#define CAN_MSR_SLAK (1u << 1)
#define CAN_TSR_TME0 (1u << 26) /* mailbox 0 empty; 1 and 2 follow */
#define CAN_TSR_CODE_SHIFT 24u
#define CAN_RF0R_FMP0_MASK 3u
#define CAN_RF0R_FOVR0 (1u << 4)
#define CAN_RF0R_RFOM0 (1u << 5)
#define CAN_IER_FMPIE0 (1u << 1)
#define CAN_ESR_BOFF (1u << 2)
#define CAN_ESR_EPVF (1u << 1)  /* error passive: TEC or REC above 127 */
#define CAN_TSR_RQCP0 (1u << 0) /* written 1: clears mailbox 0's RQCP, TXOK, ALST and TERR; 1 and 2 at +8, +16 */
#define CAN_TSR_TERR0 (1u << 3) /* mailbox 0 transmission error; 1 and 2 at +8, +16 */
#define CAN_BTR_TS1_SHIFT 16u
#define CAN_BTR_TS2_SHIFT 20u
#define CAN_BTR_SJW_SHIFT 24u
#define CAN_TIR_TXRQ (1u << 0)
#define CAN_XIR_RTR (1u << 1) /* same bit in TIxR and RIxR */
#define CAN_XIR_IDE (1u << 2)
#define CAN_XIR_STID_SHIFT 21u
#define CAN_XIR_EXID_SHIFT 3u
#define CAN_FMR_FINIT (1u << 0)
#define CAN_FMR_CAN2SB_SHIFT 8u
#define CAN_FILTER_BANKS 28u
#define CAN_TX_MAILBOXES 3u
#define CAN1_TX_IRQn 19u
#define CAN1_RX0_IRQn 20u

/* ---- ADC1 (0x4001 2000) and the common block (0x4001 2300) */
#define ADC1_BASE 0x40012000u
#define ADC1_SR CM_REG32(ADC1_BASE + 0x00u)
#define ADC1_CR1 CM_REG32(ADC1_BASE + 0x04u)
#define ADC1_CR2 CM_REG32(ADC1_BASE + 0x08u)
#define ADC1_SMPR2 CM_REG32(ADC1_BASE + 0x10u) /* channels 0..9, 3 bits each */
#define ADC1_SQR1 CM_REG32(ADC1_BASE + 0x2Cu)
#define ADC1_SQR3 CM_REG32(ADC1_BASE + 0x34u)
#define ADC1_DR CM_REG32(ADC1_BASE + 0x4Cu)
#define ADC_CCR CM_REG32(0x40012300u + 0x04u)
#define ADC_SR_EOC (1u << 1)
#define ADC_CR2_ADON (1u << 0)
#define ADC_CR2_SWSTART (1u << 30)
#define ADC_CCR_ADCPRE_DIV4 (1u << 16)
#define ADC_SMP_84_CYCLES 4u

/* ---- IWDG (0x4000 3000), clocked by the ~32 kHz LSI */
#define IWDG_BASE 0x40003000u
#define IWDG_KR CM_REG32(IWDG_BASE + 0x00u)
#define IWDG_PR CM_REG32(IWDG_BASE + 0x04u)
#define IWDG_RLR CM_REG32(IWDG_BASE + 0x08u)
#define IWDG_SR CM_REG32(IWDG_BASE + 0x0Cu)
#define IWDG_KEY_RELOAD 0xAAAAu
#define IWDG_KEY_UNLOCK 0x5555u
#define IWDG_KEY_START 0xCCCCu
#define IWDG_SR_BUSY 3u /* PVU | RVU */

#endif /* STM32F4_REGS_H */
