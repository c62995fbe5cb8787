/* SPDX-License-Identifier: MIT */
/*
 * Cortex-M4 start-up shared by the VCU and the qemu PIL image: the vector
 * table (16 core entries + STARTUP_IRQS device interrupts, STM32F405/407
 * numbering) and the reset handler, which copies .data from flash, zeroes
 * .bss and calls the image's main() (firmware/app/vcu_main.c,
 * tests/target/pil_main.c). Every handler is a weak alias of the default
 * handler, so an image defines only those it uses. The linker scripts
 * (stm32f405.ld, mps2_an386.ld) provide the section symbols. Vector entries
 * of unused device interrupts are 0: those interrupts are never enabled.
 */
#ifndef STARTUP_H
#define STARTUP_H

#include <stdint.h>

#define STARTUP_IRQS 82u /* STM32F405/407 device interrupts; unused ones are harmless on mps2 */

/* Handlers an image may define (weak defaults spin: the watchdog resets the VCU). */
void startup_isr_hard_fault(void);
void startup_isr_systick(void);
void startup_isr_can1_tx(void);
void startup_isr_can1_rx0(void);

int main(void);

#endif /* STARTUP_H */
