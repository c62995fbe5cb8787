/* SPDX-License-Identifier: MIT */
#include "startup.h"

#include <stddef.h>

/* Section bounds from the linker script. */
extern uint32_t startup_data_load;
extern uint32_t startup_data_start;
extern uint32_t startup_data_end;
extern uint32_t startup_bss_start;
extern uint32_t startup_bss_end;
extern uint32_t startup_stack_top;

void startup_reset(void);
void startup_isr_default(void);

/* Faults and unused interrupts stop here; on the VCU the independent
 * watchdog then resets into a clean start, with actuators off. */
void startup_isr_default(void)
{
    for (;;) {
        __asm__ volatile("" ::: "memory");
    }
}

void startup_isr_nmi(void) __attribute__((weak, alias("startup_isr_default")));
void startup_isr_hard_fault(void) __attribute__((weak, alias("startup_isr_default")));
void startup_isr_mem_manage(void) __attribute__((weak, alias("startup_isr_default")));
void startup_isr_bus_fault(void) __attribute__((weak, alias("startup_isr_default")));
void startup_isr_usage_fault(void) __attribute__((weak, alias("startup_isr_default")));
void startup_isr_svcall(void) __attribute__((weak, alias("startup_isr_default")));
void startup_isr_debug_mon(void) __attribute__((weak, alias("startup_isr_default")));
void startup_isr_pendsv(void) __attribute__((weak, alias("startup_isr_default")));
void startup_isr_systick(void) __attribute__((weak, alias("startup_isr_default")));
void startup_isr_can1_tx(void) __attribute__((weak, alias("startup_isr_default")));
void startup_isr_can1_rx0(void) __attribute__((weak, alias("startup_isr_default")));

typedef void (*startup_vector_t)(void);

#define CORE_VECTORS 16u
#define IRQ_CAN1_TX 19u
#define IRQ_CAN1_RX0 20u

/* Entry 0 is the initial stack pointer, the core loads it before the reset
 * handler runs; the table sits at the start of flash (VTOR reset value). */
__attribute__((section(".isr_vector"), used)) const startup_vector_t startup_vectors[CORE_VECTORS + STARTUP_IRQS] = {
    [0] = (startup_vector_t)(uintptr_t)&startup_stack_top,
    [1] = startup_reset,
    [2] = startup_isr_nmi,
    [3] = startup_isr_hard_fault,
    [4] = startup_isr_mem_manage,
    [5] = startup_isr_bus_fault,
    [6] = startup_isr_usage_fault,
    [11] = startup_isr_svcall,
    [12] = startup_isr_debug_mon,
    [14] = startup_isr_pendsv,
    [15] = startup_isr_systick,
    [CORE_VECTORS + IRQ_CAN1_TX] = startup_isr_can1_tx,
    [CORE_VECTORS + IRQ_CAN1_RX0] = startup_isr_can1_rx0,
};

/* The copy loops must not become memcpy/memset calls: nothing is initialised
 * yet, and volatile keeps them as plain word loops. */
void startup_reset(void)
{
    const uint32_t *src = &startup_data_load;
    for (volatile uint32_t *dst = &startup_data_start; dst < &startup_data_end; dst++) {
        *dst = *src++;
    }
    for (volatile uint32_t *dst = &startup_bss_start; dst < &startup_bss_end; dst++) {
        *dst = 0u;
    }
    (void)main();
    for (;;) {
        __asm__ volatile("" ::: "memory");
    }
}
