/* SPDX-License-Identifier: MIT */
/* STM32F405/407 VCU image: 1 MiB flash at 0x0800 0000 (aliased at 0 on boot
 * from flash), 112 + 16 KiB contiguous SRAM1/2 at 0x2000 0000 (the 64 KiB
 * CCM RAM at 0x1000 0000 is left unused). The stack is reserved at
 * the bottom of SRAM and counts as static RAM.
 * Flash: the code in sectors 0-3 (16 KiB each, 0x0800 0000 - 0x0800 FFFF:
 * the 64 KiB code budget, enforced here), the calibration alone in sector 4
 * (64 KiB at 0x0801 0000), so that `make flash-cal` erases and writes it
 * without touching the code. The sector holds one brake_calib_t (its header
 * first: magic, layout version, length, source hash; its CRC-32 last), the
 * generated calib_<VEHICLE> object's .rodata; the Makefile links only that
 * one and names it vcu_calib (--defsym). */
ENTRY(startup_reset)

STACK_SIZE = 4096;

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 64K
    CALIB (r)   : ORIGIN = 0x08010000, LENGTH = 64K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

SECTIONS
{
    /* The calibration sector, first so that the generated calibration's
     * .rodata matches here and not in .text below; nothing else lands in it. */
    .calib : ALIGN(4)
    {
        KEEP(*tables/generated/calib_*.o(.rodata .rodata.*))
    } > CALIB
    ASSERT(SIZEOF(.calib) > 0, "no calibration linked into the VCU image")

    .isr_vector : ALIGN(4)
    {
        KEEP(*(.isr_vector))
    } > FLASH

    .text : ALIGN(4)
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    /* Stack first, at the bottom of RAM: an overflow runs off the start of
     * RAM into a bus fault instead of silently corrupting .data or .bss. */
    .stack (NOLOAD) : ALIGN(8)
    {
        . = . + STACK_SIZE;
    } > RAM
    startup_stack_top = ADDR(.stack) + SIZEOF(.stack);

    .data : ALIGN(4)
    {
        startup_data_start = .;
        *(.data .data.*)
        . = ALIGN(4);
        startup_data_end = .;
    } > RAM AT > FLASH
    startup_data_load = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(4)
    {
        startup_bss_start = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        startup_bss_end = .;
    } > RAM
}
