/* SPDX-License-Identifier: MIT */
/* STM32F405/407 VCU image: 1 MiB flash at 0x0800 0000 (aliased at 0 on boot
 * from flash), 112 + 16 KiB contiguous SRAM1/2 at 0x2000 0000 (the 64 KiB
 * CCM RAM at 0x1000 0000 is left unused). The stack is reserved at
 * the bottom of SRAM and counts as static RAM. */
ENTRY(startup_reset)

STACK_SIZE = 4096;

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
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
