/* Reset and fault handling of the PIL firmware: the vector table, .data/.bss initialisation, the stack painted
 * for its high-water mark, and a HardFault handler that reports the faulting PC and exits with status 3. */
#include <stdint.h>

#include "semihost.h"
#include "startup.h"

#define STACK_PAINT (0xA5A5A5A5U)
#define STACK_MARGIN (64U)
#define FAULT_STATUS (3U)
#define STACKED_PC (6U) /* the exception frame: r0-r3, r12, lr, pc, xpsr */

extern uint32_t _data_start, _data_end, _data_load, _bss_start, _bss_end, _stack_bottom, _stack_top;
extern int main(void);

void reset_handler(void);
void hardfault_handler(void);
void fault_report(const uint32_t *frame);
static void other_exception(void);

typedef void (*vector_t)(void);
typedef struct {
    uint32_t *initial_sp;
    vector_t handlers[15];
} vector_table_t;

__attribute__((section(".vectors"), used)) static const vector_table_t vectors = {
    &_stack_top,
    {
        reset_handler, other_exception, hardfault_handler,  /* reset, NMI, HardFault */
        other_exception, other_exception, other_exception, /* MemManage, BusFault, UsageFault */
        0, 0, 0, 0, other_exception, other_exception, 0,   /* SVCall, DebugMonitor */
        other_exception, other_exception,                  /* PendSV, SysTick */
    },
};

void reset_handler(void)
{
    uint32_t *dst = &_data_start;
    const uint32_t *src = &_data_load;
    uint32_t *paint = &_stack_bottom;
    uintptr_t sp;
    while (dst < &_data_end) {
        *dst++ = *src++;
    }
    for (dst = &_bss_start; dst < &_bss_end; dst++) {
        *dst = 0U;
    }
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    while (((uintptr_t)paint + STACK_MARGIN) < sp) { /* below this frame, with a margin */
        *paint++ = STACK_PAINT;
    }
    semihost_exit((uint32_t)main());
}

uint32_t stack_used_bytes(void)
{
    const uint32_t *p = &_stack_bottom;
    while ((p < &_stack_top) && (*p == STACK_PAINT)) {
        p++;
    }
    return (uint32_t)((uintptr_t)&_stack_top - (uintptr_t)p);
}

uint32_t stack_bytes(void)
{
    return (uint32_t)((uintptr_t)&_stack_top - (uintptr_t)&_stack_bottom);
}

/* The stacked frame is on MSP or PSP, as EXC_RETURN bit 2 says. */
__attribute__((naked)) void hardfault_handler(void)
{
    __asm__ volatile("tst lr, #4\n"
                     "ite eq\n"
                     "mrseq r0, msp\n"
                     "mrsne r0, psp\n"
                     "b fault_report\n");
}

void fault_report(const uint32_t *frame)
{
    static char text[] = "HardFault at PC 0x00000000\n";
    const uint32_t pc = frame[STACKED_PC];
    uint32_t i;
    for (i = 0U; i < 8U; i++) {
        const uint32_t nibble = (pc >> (28U - (4U * i))) & 0xFU;
        text[18U + i] = (char)((nibble < 10U) ? ('0' + nibble) : ('a' + (nibble - 10U)));
    }
    semihost_write0(text);
    semihost_exit(FAULT_STATUS);
}

static void other_exception(void)
{
    semihost_write0("unexpected exception\n");
    semihost_exit(FAULT_STATUS);
}
