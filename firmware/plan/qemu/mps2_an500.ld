/*
 * mps2_an500.ld - memory map of QEMU's mps2-an500 (Cortex-M7) for the planner harness.
 *
 * QEMU models the AN500 image's RAMs as plain RAM (hw/arm/mps2.c):
 *   0x00000000 - 0x003fffff  ZBT SSRAM1, 4 MiB: the vector table must sit at 0 (VTOR resets
 *                            to 0); here code, read-only data and .data's load image
 *   0x20000000 - 0x203fffff  ZBT SSRAM2 and 3, 4 MiB: .data, .bss, heap, stack
 *   0x60000000 - 0x60ffffff  PSRAM, 16 MiB (unused)
 * (0x00400000 and 0x20400000 mirror the first two.)  On the real board SSRAM1 is the
 * image the FPGA loads at power-up, so .data keeps a separate load address (LMA) in it and
 * the reset handler copies it (startup.S), exactly as it would from flash.
 */
ENTRY(reset_handler)

/* The main stack: the engine's worst case is measured by painting (harness.c), and the link
 * fails if .data + .bss + the heap reserve leave less than this. */
STACK_SIZE = 0x40000;  /* bytes: 256 KiB */
HEAP_MIN = 0x10000;    /* bytes: 64 KiB for newlib's stdio buffers (the engine has no heap) */

MEMORY
{
    CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    DATA (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > CODE

    /* libgcc / libm unwind tables (referenced, never used: no C++ exceptions) */
    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > CODE
    .ARM.exidx :
    {
        __exidx_start = .;
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
        __exidx_end = .;
    } > CODE

    .data : ALIGN(8)
    {
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(8);
        __data_end = .;
    } > DATA AT > CODE
    __data_load = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(8)
    {
        __bss_start = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(8);
        __bss_end = .;
    } > DATA

    /* newlib's _sbrk grows the heap from `end` up towards the stack pointer */
    end = .;
    __end__ = .;

    __stack_top = ORIGIN(DATA) + LENGTH(DATA);
    __stack_bottom = __stack_top - STACK_SIZE;
    ASSERT(end + HEAP_MIN <= __stack_bottom, "mps2_an500.ld: .data + .bss leave no room for heap and stack")
}
