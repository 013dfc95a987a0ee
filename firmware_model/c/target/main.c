/* The PIL firmware's scheduler: requests from the bench (frames, then a tick or a step) in, frames out.
 *
 * Each request is a pil_request_t and room for PIL_MAX_FRAMES frames, of which its count are used, read in one
 * semihosting call; the answer a pil_reply_t and its frames, written in one (pil_protocol.h, generated with the
 * host's side of the bridge): the XCP slave's answers to the request's XCP commands first, in their order, then
 * the step's frames (its DAQ packets among them).  The ECU's work on a request (the frames' receive path and the
 * step) is timed with SysTick on the processor clock; the semihosting calls around it are not. */
#include <stddef.h>
#include <stdint.h>

#include "can_port.h"
#include "ecu.h"
#include "nv_port.h"
#include "pil_protocol.h"
#include "startup.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010U)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014U)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018U)
#define SYST_ENABLE_PROCESSOR_CLOCK (0x5U)
#define SYST_MASK (0xFFFFFFU)

typedef struct {
    pil_request_t head;
    can_frame_t frames[PIL_MAX_FRAMES];
} request_t;

/* the tool ports' answers to a request's frames (an XCP answer, or ISO-TP frames: at most DIAG_ISOTP_BURST in
 * a row; what finds no room waits in the ECU for the next request), then a step's frames */
#define REPLY_FRAMES (PIL_MAX_FRAMES + DIAG_ISOTP_BURST + ECU_TICK_FRAMES)

typedef struct {
    pil_reply_t head;
    can_frame_t frames[REPLY_FRAMES];
} reply_t;

typedef struct {
    pil_reply_t head;
    pil_stats_t stats;
} stats_reply_t;

static ecu_t ecu; /* its section, .bss.ecu, the linker puts at the XCP address map's RAM address */
static request_t request;
static reply_t reply;

static uint32_t serve(void)
{
    static can_frame_t stepped[ECU_TICK_FRAMES];
    uint32_t n_out = 0U;
    uint32_t n_step = 0U;
    uint32_t i;
    for (i = 0U; i < request.head.count; i++) {
        uint32_t tick = 0U;
        const uint32_t rx_start = SYST_CVR;
        const bool is_tick = ecu_receive(&ecu, &request.frames[i], &tick);
        reply.head.systick_rx += (rx_start - SYST_CVR) & SYST_MASK; /* the receive path alone (SecOC's checks) */
        if (is_tick) {
            reply.head.has_tick = 1U;
            reply.head.tick = tick;
            if (request.head.command == PIL_LOCKSTEP) {
                n_step = ecu_on_tick(&ecu, tick, stepped); /* two ticks in one request: the last one's answer */
            }
        } else {
            while ((n_out < (REPLY_FRAMES - ECU_TICK_FRAMES)) && ecu_reply(&ecu, &reply.frames[n_out])) {
                n_out++; /* an XCP command's answer, the diagnostic port's frames; or nothing */
            }
        }
    }
    if (request.head.command == PIL_STEP) {
        n_step = ecu_step(&ecu, stepped);
    }
    for (i = 0U; i < n_step; i++) {
        reply.frames[n_out + i] = stepped[i];
    }
    n_out += n_step;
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

/* the DTC memory's image to the emulated flash when it changed (a failed write is tried again next time); once
 * stored, a request waiting on it is answered (after n frames of the reply; returns the reply's frames) */
static uint32_t store_nv(uint32_t n)
{
    uint32_t n_out = n;
    uint32_t size = 0U;
    const uint8_t *image = ecu_nv_image(&ecu, &size);
    if ((image != NULL) && (nv_port_store(image, size) != 0U)) {
        ecu.dtc.dirty = 1U;
    } else {
        ecu_nv_stored(&ecu);
        while ((n_out < REPLY_FRAMES) && ecu_reply(&ecu, &reply.frames[n_out])) {
            n_out++;
        }
    }
    return n_out;
}

static void fill_stats(pil_stats_t *s)
{
    uint32_t i;
    s->accepted = ecu.counts.accepted;
    for (i = 0U; i < (uint32_t)ECU_REJECTIONS; i++) {
        s->rejected[i] = ecu.counts.rejected[i];
    }
    s->steps = ecu.counts.steps;
    s->stack_used = stack_used_bytes();
    s->stack_size = stack_bytes();
    for (i = 0U; i < (uint32_t)SECOC_VERDICTS; i++) {
        s->secoc[i] = ecu_secoc_verdicts(&ecu)[i];
    }
}

int main(void)
{
    bool running = can_port_open();
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0U;
    SYST_CSR = SYST_ENABLE_PROCESSOR_CLOCK;
    while (running && can_port_read(&request, (uint32_t)sizeof(request))) {
        const uint32_t command = request.head.command;
        reply.head.count = 0U;
        reply.head.has_tick = 0U;
        reply.head.tick = 0U;
        reply.head.systick = 0U;
        reply.head.systick_rx = 0U;
        if ((request.head.count > PIL_MAX_FRAMES) || (command == PIL_QUIT)) {
            running = false;
        } else if (command == PIL_INIT) {
            /* an unknown strategy: the firmware refuses to run and the bench sees its port close */
            running = ecu_init(&ecu, (int32_t)request.head.argument);
            if (running) {
                /* the DTC memory from the emulated flash: an image this build refuses leaves it empty */
                static uint8_t nv_image[sizeof(dtc_nv_t)];
                (void)ecu_restore_nv(&ecu, nv_image, nv_port_load(nv_image, (uint32_t)sizeof(nv_image)));
                (void)store_nv(0U);
                running = can_port_write(&reply.head, (uint32_t)sizeof(reply.head));
            }
        } else if (command == PIL_BUS) {
            /* the CAN FD bus; its keys the request's first bytes (a refused setting: the port closes) */
            const uint8_t *keys = (const uint8_t *)request.frames;
            running = ecu_set_bus(&ecu, request.head.argument, keys, WIRE_SECOC_SENDERS * SECOC_KEY_BYTES) &&
                      can_port_write(&reply.head, (uint32_t)sizeof(reply.head));
        } else if (command == PIL_STATS) {
            stats_reply_t s;
            s.head = reply.head; /* no frames, no tick */
            fill_stats(&s.stats);
            running = can_port_write(&s, (uint32_t)sizeof(s));
        } else if ((command != PIL_LOCKSTEP) && (command != PIL_FILE) && (command != PIL_STEP)) {
            running = false; /* a request this firmware does not know: the bench sees its port close */
        } else {
            const uint32_t start = SYST_CVR;
            reply.head.count = serve();
            reply.head.systick = (start - SYST_CVR) & SYST_MASK; /* a down-counter */
            reply.head.count = store_nv(reply.head.count); /* a ClearDiagnosticInformation: answered once stored */
            running = can_port_write(&reply, (uint32_t)(sizeof(reply.head) + (reply.head.count * sizeof(can_frame_t))));
        }
    }
    return 0;
}
