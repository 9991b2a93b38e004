/*
 * Minimal Cortex-M4F start-up for the QEMU test harness: vector table, .data copy, .bss clear,
 * FPU enable, and ARM semihosting (console output and exit status). No libc.
 */
#include <stdint.h>

#include "semihosting.h"

extern uint32_t _data_load, _data_start, _data_end, _bss_start, _bss_end, _stack_top;
int main(void);
void reset_handler(void);
int *__errno(void);

/* newlib's tanhf (the drive train's smooth Coulomb friction) reports range errors through errno;
 * without a C library the image provides the one errno cell itself. */
int *__errno(void)
{
    static int errno_cell;
    return &errno_cell;
}
static void fault_handler(void);

/* Cortex-M vector table: initial stack pointer, then the exception handlers. */
__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))&_stack_top,
    reset_handler,
    fault_handler, /* NMI */
    fault_handler, /* HardFault */
    fault_handler, /* MemManage */
    fault_handler, /* BusFault */
    fault_handler, /* UsageFault (e.g. an FPU instruction with the FPU off) */
    0, 0, 0, 0,
    fault_handler, /* SVCall */
    fault_handler, /* DebugMonitor */
    0,
    fault_handler, /* PendSV */
    fault_handler, /* SysTick */
};

static void fault_handler(void)
{
    sh_puts("FAULT\n");
    sh_exit(1);
}

void reset_handler(void)
{
    uint32_t *src = &_data_load;
    for (uint32_t *dst = &_data_start; dst < &_data_end;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_bss_start; dst < &_bss_end;) {
        *dst++ = 0;
    }
    /* CPACR: full access to coprocessors 10 and 11 (the FPU). Without it the first VFP
     * instruction raises a UsageFault. */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    sh_exit(main());
}

/* GCC may emit calls to memset and memcpy for zeroing or copying loops and struct assignments
 * even in freestanding code (its documented requirement on a freestanding environment). These
 * byte loops keep the image free of any libc object; -fno-tree-loop-distribute-patterns keeps
 * GCC from turning them into calls to themselves. */
__attribute__((optimize("no-tree-loop-distribute-patterns"))) void *memset(void *dst, int c, unsigned n)
{
    unsigned char *d = dst;
    while (n--) {
        *d++ = (unsigned char)c;
    }
    return dst;
}

__attribute__((optimize("no-tree-loop-distribute-patterns"))) void *memcpy(void *dst, const void *src, unsigned n)
{
    unsigned char *d = dst;
    const unsigned char *s = src;
    while (n--) {
        *d++ = *s++;
    }
    return dst;
}
