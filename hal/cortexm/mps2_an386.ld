/* SPDX-License-Identifier: MIT */
/* qemu mps2-an386 (Cortex-M4) PIL image: code at 0x0000 0000 (SSRAM1, where
 * qemu starts with VTOR 0), data at 0x2000 0000 (SSRAM2). Only the PIL image
 * uses this script; the VCU image is stm32f405.ld. */
ENTRY(startup_reset)

STACK_SIZE = 16384;

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 1024K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 1024K
}

SECTIONS
{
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
