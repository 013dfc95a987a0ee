/* The PIL firmware's scheduler: requests from the bench (frames, then a tick or a step) in, frames out.
 *
 * Each request is a pil_request_t and its frames; the answer a pil_reply_t and its frames (pil_protocol.h,
 * generated with the host's side of the bridge).  The ECU's work on a request (the frames' receive path and the
 * step) is timed with SysTick on the processor clock; the semihosting calls around it are not. */
#include <stddef.h>
#include <stdint.h>

#include "can_port.h"
#include "ecu.h"
#include "pil_protocol.h"
#include "startup.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010U)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014U)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018U)
#define SYST_ENABLE_PROCESSOR_CLOCK (0x5U)
#define SYST_MASK (0xFFFFFFU)

static ecu_t ecu;
static can_frame_t rx[PIL_MAX_FRAMES];
static can_frame_t tx[ECU_TICK_FRAMES];

static uint32_t serve(const pil_request_t *request, pil_reply_t *reply)
{
    uint32_t n_out = 0U;
    uint32_t i;
    for (i = 0U; i < request->count; i++) {
        uint32_t tick = 0U;
        if (ecu_receive(&ecu, &rx[i], &tick)) {
            reply->has_tick = 1U;
            reply->tick = tick;
            if (request->command == PIL_LOCKSTEP) {
                n_out = ecu_on_tick(&ecu, tick, tx);
            }
        }
    }
    if (request->command == PIL_STEP) {
        n_out = ecu_step(&ecu, tx);
    }
#ifdef PIL_TEST_FAULT_AT_STEP /* test builds only: the bench's report of a fault, checked by tests/test_pil.py */
    if (ecu.counts.steps == (uint32_t)PIL_TEST_FAULT_AT_STEP) {
        __asm__ volatile("udf #0");
    }
#endif
#ifdef PIL_TEST_HANG_AT_STEP /* and of a firmware that stops answering */
    while (ecu.counts.steps == (uint32_t)PIL_TEST_HANG_AT_STEP) {
    }
#endif
    return n_out;
}

static void stats(pil_stats_t *s)
{
    uint32_t i;
    s->accepted = ecu.counts.accepted;
    for (i = 0U; i < (uint32_t)ECU_REJECTIONS; i++) {
        s->rejected[i] = ecu.counts.rejected[i];
    }
    s->steps = ecu.counts.steps;
    s->stack_used = stack_used_bytes();
    s->stack_size = stack_bytes();
}

int main(void)
{
    pil_request_t request;
    bool running = can_port_open();
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0U;
    SYST_CSR = SYST_ENABLE_PROCESSOR_CLOCK;
    while (running && can_port_read(&request, (uint32_t)sizeof(request))) {
        pil_reply_t reply = {0U, 0U, 0U, 0U};
        if ((request.count > PIL_MAX_FRAMES) ||
            !can_port_read(rx, request.count * (uint32_t)sizeof(can_frame_t))) {
            running = false;
        } else if (request.command == PIL_INIT) {
            ecu_init(&ecu, (int32_t)request.argument);
            running = can_port_write(&reply, (uint32_t)sizeof(reply));
        } else if (request.command == PIL_STATS) {
            pil_stats_t s;
            stats(&s);
            running = can_port_write(&reply, (uint32_t)sizeof(reply)) && can_port_write(&s, (uint32_t)sizeof(s));
        } else if (request.command == PIL_QUIT) {
            running = false;
        } else {
            const uint32_t start = SYST_CVR;
            reply.count = serve(&request, &reply);
            reply.systick = (start - SYST_CVR) & SYST_MASK; /* a down-counter */
            running = can_port_write(&reply, (uint32_t)sizeof(reply)) &&
                      ((reply.count == 0U) || can_port_write(tx, reply.count * (uint32_t)sizeof(can_frame_t)));
        }
    }
    return 0;
}
