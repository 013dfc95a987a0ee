/* libFuzzer harness: the XCP slave (xcp/) alone, on a memory map laid out in one arena with guard bytes between
 * its parts: a measurement area, the calibration segment's reference and working pages, the identification.
 *
 * Input: one configuration byte (bit 0: the master logs in first, CONNECT and seed and key of both resources),
 * then commands of [n, n bytes] for n <= 8; n = 0x0F is the 10 ms event instead (DAQ).
 * Invariants after every command (abort() = a finding): no byte written outside the working page (guards,
 * reference, measurements, identification unchanged); on the working page, the bytes no parameter covers
 * unchanged and every parameter inside its limits; answers and DTOs of at most 8 bytes, at most XCP_DAQ_ODTS
 * DTOs an event. */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_check.h"

#include "seed_key.h"
#include "xcp.h"
#include "../c/xcp_test_limits.h" /* the test slave's parameters */

#define PART (64U)
#define MEAS_ADDRESS (0x00010000UL)
#define CAL_ADDRESS (0x00020000UL)
#define ID_ADDRESS (0x00030000UL)
#define SECRET_CAL (0x11223344UL)
#define SECRET_DAQ (0x55667788UL)
#define EVENT (0x0FU)

/* guard | measurements | guard | reference | guard | working | guard | identification | guard */
static uint8_t arena[9U * PART];
static uint8_t before[sizeof arena];
static xcp_region_t regions[2];
static xcp_map_t map;
static xcp_t slave;

static uint8_t *part(uint32_t k) { return &arena[k * PART]; }


static int32_t value(const uint8_t *page, const xcp_limit_t *l, uint32_t k)
{
    const uint8_t *p = &page[l->offset + (k * l->size)];
    if (l->size == 1U) {
        return l->is_signed ? (int32_t)(int8_t)p[0] : (int32_t)p[0];
    }
    if (l->size == 2U) {
        const uint16_t u = (uint16_t)(p[0] | (p[1] << 8));
        return l->is_signed ? (int32_t)(int16_t)u : (int32_t)u;
    }
    return (int32_t)((uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24));
}

static void check_memory(void)
{
    const uint8_t *working = part(5U);
    uint8_t covered[PART] = {0};
    uint32_t i;
    uint32_t k;
    for (i = 0U; i < XCP_TEST_N_LIMITS; i++) {
        for (k = 0U; k < limits[i].count; k++) {
            const int32_t v = value(working, &limits[i], k);
            check((v >= limits[i].min) && (v <= limits[i].max));
        }
        (void)memset(&covered[limits[i].offset], 1, limits[i].count * limits[i].size);
    }
    for (i = 0U; i < sizeof arena; i++) {
        const bool on_working = (i >= (5U * PART)) && (i < (6U * PART));
        if (!on_working || (covered[i - (5U * PART)] == 0U)) {
            check(arena[i] == before[i]);
        }
    }
}

static bool command(const uint8_t *bytes, uint8_t n, can_frame_t *res)
{
    can_frame_t cmd;
    bool answered;
    (void)memset(&cmd, 0, sizeof cmd);
    (void)memset(res, 0, sizeof *res);
    cmd.id = 0x6E0U;
    cmd.dlc = n;
    (void)memcpy(cmd.data, bytes, n);
    answered = xcp_command(&slave, &map, &cmd, res);
    check(res->dlc <= XCP_MAX_CTO);
    check_memory();
    return answered;
}

static void login(void)
{
    static const uint8_t resources[2] = {XCP_RES_CALPAG, XCP_RES_DAQ};
    static const uint32_t secrets[2] = {SECRET_CAL, SECRET_DAQ};
    const uint8_t connect[2] = {0xFFU, 0x00U};
    can_frame_t res;
    uint32_t i;
    (void)command(connect, 2U, &res);
    for (i = 0U; i < 2U; i++) {
        const uint8_t get_seed[3] = {0xF8U, 0x00U, resources[i]};
        if (command(get_seed, 3U, &res) && (res.data[0] == 0xFFU) && (res.data[1] == 4U)) {
            const uint32_t seed = (uint32_t)res.data[2] | ((uint32_t)res.data[3] << 8) |
                                  ((uint32_t)res.data[4] << 16) | ((uint32_t)res.data[5] << 24);
            const uint32_t key = seed_key_key(seed, secrets[i]);
            const uint8_t unlock[6] = {0xF7U, 4U, (uint8_t)key, (uint8_t)(key >> 8), (uint8_t)(key >> 16),
                                       (uint8_t)(key >> 24)};
            (void)command(unlock, 6U, &res);
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char ids[] = "fuzzed slave" "fuzz_a2l" "EPK 0123456789abcdef" "10ms";
    size_t at = 1U;
    uint32_t i;
    if (size < 1U) {
        return 0;
    }
    for (i = 0U; i < sizeof arena; i++) {
        arena[i] = (uint8_t)(0xA5U ^ i);
    }
    (void)memset(part(3U), 0, PART); /* every parameter 0: inside its limits */
    (void)memcpy(part(7U), ids, sizeof ids - 1U);
    (void)memcpy(part(5U), part(3U), PART);
    (void)memcpy(before, arena, sizeof arena);
    regions[0] = (xcp_region_t){MEAS_ADDRESS, PART, part(1U)};
    regions[1] = (xcp_region_t){ID_ADDRESS, (uint32_t)sizeof ids - 1U, part(7U)};
    map = (xcp_map_t){
        CAL_ADDRESS, PART, part(3U), part(5U), limits, XCP_TEST_N_LIMITS, regions, 2U,
        {ID_ADDRESS, ID_ADDRESS + 12U, ID_ADDRESS + 20U}, {12U, 8U, 20U}, ID_ADDRESS + 40U, 4U,
        {SECRET_CAL, SECRET_DAQ},
    };
    xcp_init(&slave, 1U);
    if ((data[0] & 1U) != 0U) {
        login();
    }
    while (at < size) {
        const uint8_t n = data[at];
        at++;
        if (n == EVENT) {
            can_frame_t out[XCP_DAQ_ODTS];
            const uint32_t dtos = xcp_event(&slave, &map, out);
            check(dtos <= XCP_DAQ_ODTS);
            for (i = 0U; i < dtos; i++) {
                check(out[i].dlc <= XCP_MAX_DTO);
            }
            check_memory();
        } else if (n <= 8U) {
            can_frame_t res;
            const uint8_t take = (uint8_t)(((size - at) < n) ? (size - at) : n);
            (void)command(&data[at], take, &res);
            at += take;
        } else {
            /* a byte that is no length: skipped */
        }
    }
    return 0;
}
