// Bare-metal start-up for the Cortex-M7 QEMU build: a 16-entry vector table and a reset handler that
// enables the FPU (CPACR CP10/CP11 full access) before any floating-point instruction, then enters
// newlib's crt0 (_start: zeroes .bss, sets up semihosting, runs constructors, calls main, exits with
// main's return value, which QEMU turns into its exit code).
#include <stdint.h>

extern "C" void _start();
extern "C" uint32_t __stack;

extern "C" void reset_handler() {
  volatile uint32_t* const cpacr = reinterpret_cast<volatile uint32_t*>(0xE000ED88u);
  *cpacr |= 0xFu << 20;
  __asm volatile("dsb\n\tisb" ::: "memory");
  _start();
  for (;;) {
  }
}

extern "C" void fault_handler() {
  // Semihosting SYS_EXIT with ADP_Stopped_RunTimeError: QEMU exits non-zero instead of hanging.
  register uint32_t op asm("r0") = 0x18;
  register uint32_t arg asm("r1") = 0x20023;
  __asm volatile("bkpt 0xab" : : "r"(op), "r"(arg) : "memory");
  for (;;) {
  }
}

using Vector = void (*)();
__attribute__((section(".vectors"), used)) const Vector kVectors[16] = {
    reinterpret_cast<Vector>(&__stack), reset_handler, fault_handler, fault_handler, fault_handler, fault_handler,
    fault_handler, nullptr, nullptr, nullptr, nullptr, fault_handler, fault_handler, nullptr, fault_handler,
    fault_handler,
};
