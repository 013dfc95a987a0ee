/* libFuzzer harness: the whole ECU application (ecu.c) over a sequence of frames, every port at once: the
 * receive path (wire unpack, range checks, E2E, SecOC), the mailbox and the 10 ms step on each HIL_TICK, the XCP
 * slave and the ISO-TP/UDS server.
 *
 * Input: one configuration byte, then records of [id low, id high (11 bits), length | 0x80 for a CAN FD frame,
 * payload]. Configuration: bits 0-1 the bus (ecu_bus_t; 3, no bus, must be refused), bits 2-3 the strategy
 * (3, unknown, must be refused), bit 4 the tool logged in to XCP first (CONNECT, seed and key of every
 * resource), bit 5 a tester in UDS's extended session with security access first: so that the fuzzer reaches
 * what lies behind the keys. The SecOC keys: byte k of the key block is k * 7 + 1.
 *
 * Invariants, checked after every frame (abort() = a finding): every setpoint within the torque limits of the
 * page the step read, its magnitude grown at most that page's ramp since the step before; every
 * torque command frame carries the step's setpoint; after a tool's frame (XCP, UDS), the working page inside
 * every limit a download must keep; every frame sent a valid length for its kind. */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_check.h"

#include "cal_map.h"
#include "diag_tables.h"
#include "ecu.h"
#include "gamma_tables.h"
#include "seed_key.h"
#include "shuttle_wire.h"

#define CMD_FIRST_ID (SHUTTLE_WIRE_VCU_TRQ_CMD_FL_FRAME_ID) /* FR, RL, RR follow */
#define XCP_CONNECT (0xFFU)
#define XCP_GET_SEED (0xF8U)
#define XCP_UNLOCK (0xF7U)

static ecu_t ecu;
static can_frame_t out[ECU_TICK_FRAMES];
static int32_t previous[VCU_WHEELS];


static int32_t field(const uint8_t *page, const xcp_limit_t *l, uint32_t k)
{
    const uint8_t *p = &page[l->offset + (k * l->size)];
    uint32_t u = 0U;
    uint32_t b;
    for (b = 0U; b < l->size; b++) {
        u |= (uint32_t)p[b] << (8U * b);
    }
    if (l->is_signed && (l->size < 4U) && ((u >> ((8U * l->size) - 1U)) != 0U)) {
        u |= ~0U << (8U * l->size);
    }
    return l->is_signed ? (int32_t)u : (int32_t)(u & 0x7FFFFFFFU);
}

static void check_page(void)
{
    const uint8_t *page = (const uint8_t *)&ecu.working;
    uint32_t i;
    uint32_t k;
    for (i = 0U; i < CAL_MAP_LIMITS; i++) {
        const xcp_limit_t *l = &cal_map_limits[i];
        for (k = 0U; k < l->count; k++) {
            const int32_t v = field(page, l, k);
            check((v >= l->min) && (v <= l->max));
        }
    }
}

static void check_frames(uint32_t n)
{
    static const uint8_t fd_lengths[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
    int64_t raw[WIRE_MAX_SIGNALS];
    uint32_t i;
    check(n <= ECU_TICK_FRAMES);
    for (i = 0U; i < n; i++) {
        const can_frame_t *f = &out[i];
        if ((f->flags & CAN_FRAME_FDF) != 0U) {
            check(memchr(fd_lengths, f->dlc, sizeof fd_lengths) != NULL);
        } else {
            check(f->dlc <= CAN_MAX_DLEN);
        }
        if ((f->id >= CMD_FIRST_ID) && (f->id < (CMD_FIRST_ID + (uint32_t)VCU_WHEELS))) {
            const uint32_t w = f->id - CMD_FIRST_ID;
            check(wire_unpack(f->id, f->data, f->dlc < CAN_MAX_DLEN ? f->dlc : CAN_MAX_DLEN, raw) == 0);
            check(raw[4] == (vcu_has_motor((int32_t)w) ? ecu.out.setpoint[w] : 0)); /* CRC, counter, then 3 */
        }
    }
}

static int32_t table_max(const uint16_t *table, uint32_t n)
{
    int32_t most = 0;
    uint32_t i;
    for (i = 0U; i < n; i++) {
        most = ((int32_t)table[i] > most) ? (int32_t)table[i] : most;
    }
    return most;
}

/* after a step, on the page it read: each setpoint within that page's motoring and generating limits, and its
 * magnitude grown at most that page's ramp (the larger of NORMAL's and SAFE's) since the step before (0 after an
 * ECUReset; from 0 where it changed sign). It may fall faster: a limit that drops (DEGRADED's derate, a sagging
 * V_dc) clamps it at once. */
static void check_setpoints(bool reset)
{
    const gt_cal_t *page = ecu_xcp_page(&ecu);
    const int32_t ramp = (page->rate_per_tick > page->safe_ramp_per_tick) ? page->rate_per_tick
                                                                          : page->safe_ramp_per_tick;
    const int32_t motoring = table_max(page->motoring_limit, sizeof page->motoring_limit / sizeof(uint16_t));
    const int32_t generating = table_max(page->generating_limit, sizeof page->generating_limit / sizeof(uint16_t));
    uint32_t w;
    for (w = 0U; w < (uint32_t)VCU_WHEELS; w++) {
        const int32_t s = ecu.out.setpoint[w];
        const int32_t was = reset ? 0 : previous[w];
        const int32_t from = (((s > 0) && (was < 0)) || ((s < 0) && (was > 0))) ? 0 : was; /* through zero */
        const int32_t grew = ((s < 0) ? -s : s) - ((from < 0) ? -from : from);
        check((s <= motoring) && (s >= -generating));
        check(grew <= ramp);
        previous[w] = s;
    }
}

/* one frame in, its answers out, the invariants */
static void deliver(const can_frame_t *frame)
{
    uint32_t tick = 0U;
    uint32_t n = 0U;
    if (ecu_receive(&ecu, frame, &tick)) {
        const bool reset = ecu.uds.reset_requested != 0U;
        const uint32_t steps = ecu.counts.steps;
        n = ecu_on_tick(&ecu, tick, out);
        check_frames(n);
        if (ecu.counts.steps != steps) {
            check_setpoints(reset);
        }
    }
    while (ecu_reply(&ecu, &out[0])) {
        check_frames(1U);
    }
    if ((frame->id == SHUTTLE_WIRE_XCP_CMD_FRAME_ID) || (frame->id == SHUTTLE_WIRE_DIAG_REQUEST_FRAME_ID) ||
        (frame->id == SHUTTLE_WIRE_DIAG_FUNCTIONAL_FRAME_ID)) {
        check_page(); /* only a tool's frames write the page */
    }
}

/* a request frame in, its reply out (the first one, if any, into *reply) */
static bool ask(uint32_t id, const uint8_t *data, uint8_t dlc, can_frame_t *reply)
{
    can_frame_t f;
    uint32_t tick = 0U;
    bool any = false;
    (void)memset(&f, 0, sizeof f);
    f.id = id;
    f.dlc = dlc;
    (void)memcpy(f.data, data, dlc);
    (void)ecu_receive(&ecu, &f, &tick);
    while (ecu_reply(&ecu, &out[0])) {
        if (!any) {
            *reply = out[0];
        }
        any = true;
    }
    return any;
}

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint32_t be32(const uint8_t *p)
{
    return ((uint32_t)p[0] << 24) | ((uint32_t)p[1] << 16) | ((uint32_t)p[2] << 8) | (uint32_t)p[3];
}

static void xcp_login(void)
{
    static const uint8_t resources[] = {XCP_RES_CALPAG, XCP_RES_DAQ};
    static const uint32_t secrets[] = {CAL_MAP_SECRET_CALPAG, CAL_MAP_SECRET_DAQ};
    const uint8_t connect[2] = {XCP_CONNECT, 0x00U};
    can_frame_t r;
    uint32_t i;
    (void)ask(SHUTTLE_WIRE_XCP_CMD_FRAME_ID, connect, 2U, &r);
    for (i = 0U; i < 2U; i++) {
        const uint8_t get_seed[3] = {XCP_GET_SEED, 0x00U, resources[i]};
        if (ask(SHUTTLE_WIRE_XCP_CMD_FRAME_ID, get_seed, 3U, &r) && (r.data[0] == 0xFFU) && (r.data[1] == 4U)) {
            const uint32_t key = seed_key_key(le32(&r.data[2]), secrets[i]);
            const uint8_t unlock[6] = {XCP_UNLOCK, 4U, (uint8_t)key, (uint8_t)(key >> 8), (uint8_t)(key >> 16),
                                       (uint8_t)(key >> 24)};
            (void)ask(SHUTTLE_WIRE_XCP_CMD_FRAME_ID, unlock, 6U, &r);
        }
    }
}

static void uds_login(void)
{
    static const uint8_t session[3] = {0x02U, 0x10U, UDS_EXTENDED_SESSION};
    static const uint8_t seed[3] = {0x02U, 0x27U, 0x01U};
    can_frame_t r;
    (void)ask(SHUTTLE_WIRE_DIAG_REQUEST_FRAME_ID, session, 3U, &r);
    if (ask(SHUTTLE_WIRE_DIAG_REQUEST_FRAME_ID, seed, 3U, &r) && (r.data[1] == 0x67U)) {
        const uint32_t key = seed_key_key(be32(&r.data[3]), DIAG_SECURITY_SECRET);
        const uint8_t send[7] = {0x06U, 0x27U, 0x02U, (uint8_t)(key >> 24), (uint8_t)(key >> 16),
                                 (uint8_t)(key >> 8), (uint8_t)key};
        (void)ask(SHUTTLE_WIRE_DIAG_REQUEST_FRAME_ID, send, 7U, &r);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static uint8_t keys[WIRE_SECOC_SENDERS * SECOC_KEY_BYTES];
    size_t at = 1U;
    uint32_t bus;
    uint32_t k;
    if (size < 1U) {
        return 0;
    }
    bus = data[0] & 3U;
    if (!ecu_init(&ecu, (int32_t)((data[0] >> 2) & 3U))) {
        check(((data[0] >> 2) & 3U) == 3U); /* only the unknown strategy is refused */
        return 0;
    }
    for (k = 0U; k < sizeof keys; k++) {
        keys[k] = (uint8_t)(k * 7U + 1U);
    }
    if (bus == (uint32_t)ECU_BUS_CLASSICAL) {
        /* as ecu_init leaves it */
    } else if (bus == 3U) {
        check(!ecu_set_bus(&ecu, bus, keys, (uint32_t)sizeof keys)); /* no such bus: refused */
    } else {
        check(ecu_set_bus(&ecu, bus, keys, (uint32_t)sizeof keys));
    }
    (void)memset(previous, 0, sizeof previous);
    if ((data[0] & 0x10U) != 0U) {
        xcp_login();
    }
    if ((data[0] & 0x20U) != 0U) {
        uds_login();
    }
    while ((at + 3U) <= size) {
        can_frame_t f;
        const uint8_t length = data[at + 2U] & 0x7FU;
        const uint8_t dlc = (length > CANFD_MAX_DLEN) ? (uint8_t)CANFD_MAX_DLEN : length;
        (void)memset(&f, 0, sizeof f);
        f.id = ((uint32_t)data[at] | ((uint32_t)data[at + 1U] << 8)) & 0x7FFU;
        f.flags = ((data[at + 2U] & 0x80U) != 0U) ? (uint8_t)(CAN_FRAME_FDF | CAN_FRAME_BRS) : 0U;
        at += 3U;
        f.dlc = (uint8_t)(((size - at) < dlc) ? (size - at) : dlc);
        (void)memcpy(f.data, &data[at], f.dlc);
        at += f.dlc;
        deliver(&f);
    }
    return 0;
}
