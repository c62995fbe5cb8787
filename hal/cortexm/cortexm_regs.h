/* SPDX-License-Identifier: MIT */
/*
 * Armv7-M core registers used by both Cortex-M4 images (the STM32F4 VCU and
 * the qemu mps2-an386 PIL image): SysTick, NVIC and SCB. Addresses are from
 * the Armv7-M Architecture Reference Manual (System Control Space at
 * 0xE000E000); written for this project, no vendor header needed.
 */
#ifndef CORTEXM_REGS_H
#define CORTEXM_REGS_H

#include <stdint.h>

#define CM_REG32(addr) (*(volatile uint32_t *)(uintptr_t)(addr))
#define CM_REG8(addr) (*(volatile uint8_t *)(uintptr_t)(addr))

/* SysTick: 24-bit down counter clocked by the processor clock (CLKSOURCE=1). */
#define CM_SYST_CSR CM_REG32(0xE000E010u)
#define CM_SYST_RVR CM_REG32(0xE000E014u)
#define CM_SYST_CVR CM_REG32(0xE000E018u)
#define CM_SYST_CSR_ENABLE (1u << 0)
#define CM_SYST_CSR_TICKINT (1u << 1)
#define CM_SYST_CSR_CLKSOURCE (1u << 2)
#define CM_SYST_CSR_COUNTFLAG (1u << 16)
#define CM_SYST_MAX 0x00FFFFFFu /* counter width mask */

/* NVIC: set-enable words and one priority byte per interrupt. */
#define CM_NVIC_ISER(n) CM_REG32(0xE000E100u + 4u * (uint32_t)(n))
#define CM_NVIC_IPR(irq) CM_REG8(0xE000E400u + (uint32_t)(irq))

/* SCB */
#define CM_SCB_VTOR CM_REG32(0xE000ED08u)
#define CM_SCB_AIRCR CM_REG32(0xE000ED0Cu)
#define CM_SCB_SHPR3 CM_REG32(0xE000ED20u) /* byte 3: SysTick priority */
#define CM_SCB_AIRCR_VECTKEY (0x05FAu << 16)
#define CM_SCB_AIRCR_SYSRESETREQ (1u << 2)

/* Enable interrupt irq (0..239) in the NVIC with priority prio (upper bits used). */
static inline void cm_nvic_enable(uint32_t irq, uint8_t prio)
{
    CM_NVIC_IPR(irq) = prio;
    CM_NVIC_ISER(irq >> 5) = 1u << (irq & 31u);
}

static inline void cm_irq_disable(void)
{
    __asm__ volatile("cpsid i" ::: "memory");
}

static inline void cm_irq_enable(void)
{
    __asm__ volatile("cpsie i" ::: "memory");
}

/* Sleep until the next interrupt. */
static inline void cm_wait_for_interrupt(void)
{
    __asm__ volatile("wfi" ::: "memory");
}

#endif /* CORTEXM_REGS_H */
