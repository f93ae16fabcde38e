/* Reset for an STM32F405 (Cortex-M4F) under QEMU's netduinoplus2 or on the chip: the vector
   table at 0x08000000 (flash), the FPU switched on before any float instruction, .data
   copied from flash and .bss zeroed, then semihosting's handles, main, and exit. */
#include <stdint.h>

extern uint32_t __stack_top, __data_load, __data_start, __data_end, __bss_start__, __bss_end__;
extern void initialise_monitor_handles(void); /* librdimon: stdin/stdout over semihosting */
extern int main(void);
extern void _exit(int status); /* librdimon: semihosting SYS_EXIT */

void reset_handler(void) {
  uint32_t *source = &__data_load, *target;
  /* CPACR: full access to coprocessors 10 and 11 (the FPU); barriers before its first use. */
  *(volatile uint32_t*)0xE000ED88u |= 0xFu << 20;
  __asm__ volatile("dsb\n\tisb" ::: "memory");
  for (target = &__data_start; target < &__data_end;) *target++ = *source++;
  for (target = &__bss_start__; target < &__bss_end__;) *target++ = 0;
  initialise_monitor_handles();
  _exit(main());
}

static void halt(void) {
  for (;;) {
  }
}

/* Initial stack pointer, then reset, NMI, hard fault, memory, bus and usage faults, SVC,
   debug monitor, PendSV, SysTick. No peripheral interrupts are used. */
__attribute__((section(".isr_vector"), used)) static void (*const vector_table[16])(void) = {
    (void (*)(void)) & __stack_top,
    reset_handler,
    halt,
    halt,
    halt,
    halt,
    halt,
    0,
    0,
    0,
    0,
    halt,
    halt,
    0,
    halt,
    halt};
