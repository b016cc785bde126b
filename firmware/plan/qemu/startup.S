/*
 * startup.S - vector table and reset handler of the QEMU harness (mps2-an500, Cortex-M7).
 *
 * QEMU's ELF loader places every section at its load address (LMA), and the core fetches
 * the initial stack pointer and the reset vector from the table at 0x00000000 (VTOR resets
 * to 0).  The reset handler does what a real boot ROM-less start must do before any C:
 *   1. enable the FPU: CPACR CP10 and CP11 full access, then DSB + ISB so that the next
 *      instruction already sees it (any VFP instruction before this is a UsageFault);
 *   2. copy .data from its load address in code RAM to its run address in data RAM;
 *   3. zero .bss;
 * then it calls harness_boot() (harness.c), which never returns: it exits through
 * semihosting so that QEMU terminates with the program's status.
 * Written in assembly so that no compiler-generated VFP code can run before step 1.
 */
    .syntax unified
    .cpu cortex-m7
    .fpu fpv5-d16
    .thumb

    .section .vectors, "a", %progbits
    .align 2
    .global vector_table
vector_table:
    .word __stack_top          /* 0: initial main stack pointer (linker script) */
    .word reset_handler        /* 1: reset */
    .word fault_handler        /* 2: NMI */
    .word fault_handler        /* 3: HardFault */
    .word fault_handler        /* 4: MemManage */
    .word fault_handler        /* 5: BusFault */
    .word fault_handler        /* 6: UsageFault */
    .word 0, 0, 0, 0           /* 7-10: reserved */
    .word fault_handler        /* 11: SVCall */
    .word fault_handler        /* 12: DebugMonitor */
    .word 0                    /* 13: reserved */
    .word fault_handler        /* 14: PendSV */
    .word fault_handler        /* 15: SysTick */
    .rept 32                   /* 16-47: the board's 32 external interrupts (none enabled) */
    .word fault_handler
    .endr

    .text
    .thumb_func
    .global reset_handler
    .type reset_handler, %function
reset_handler:
    /* 1. FPU: CPACR (0xE000ED88) bits 23:20 = 0b1111 (CP10, CP11 full access) */
    ldr     r0, =0xE000ED88
    ldr     r1, [r0]
    orr     r1, r1, #(0xF << 20)
    str     r1, [r0]
    dsb
    isb
    /* 2. .data: words from __data_load to [__data_start, __data_end) */
    ldr     r0, =__data_load
    ldr     r1, =__data_start
    ldr     r2, =__data_end
1:  cmp     r1, r2
    bhs     2f
    ldr     r3, [r0], #4
    str     r3, [r1], #4
    b       1b
    /* 3. .bss: zero [__bss_start, __bss_end) */
2:  ldr     r1, =__bss_start
    ldr     r2, =__bss_end
    movs    r3, #0
3:  cmp     r1, r2
    bhs     4f
    str     r3, [r1], #4
    b       3b
4:  bl      harness_boot
5:  b       5b                 /* not reached: harness_boot exits through semihosting */
    .size reset_handler, . - reset_handler
