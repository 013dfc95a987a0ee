/* A test application around the XCP slave (tests/test_xcp.py): a measurement area, a calibration segment of
 * parameters with limits, the identification strings. Addresses as an ECU's map would give them. */
#include <stddef.h>
#include <string.h>

#include "xcp.h"
#include "xcp_test_limits.h"

#define MEAS_ADDRESS (0x00010000UL)
#define CAL_ADDRESS (0x00020000UL)
#define ID_ADDRESS (0x00030000UL)
#define CAL_SIZE (64U)

static uint8_t meas[64];
static uint8_t reference[CAL_SIZE];
static uint8_t working[CAL_SIZE];
static const char ids[] = "shuttle-hil test slave" "test_a2l" "EPK 0123456789abcdef" "10ms";
static xcp_region_t regions[2];
static xcp_map_t map;
static xcp_t slave;

xcp_t *t_init(uint32_t seed, uint32_t secret_cal, uint32_t secret_daq)
{
    uint32_t i;
    for (i = 0U; i < CAL_SIZE; i++) {
        reference[i] = (uint8_t)(i < 16U ? 0U : i); /* parameters 0 (in range), table cells 16..31 */
    }
    reference[0] = 50U;
    memcpy(working, reference, sizeof(working));
    memset(meas, 0, sizeof(meas));
    regions[0] = (xcp_region_t){MEAS_ADDRESS, sizeof(meas), meas};
    regions[1] = (xcp_region_t){ID_ADDRESS, sizeof(ids) - 1U, (const uint8_t *)ids};
    map = (xcp_map_t){
        CAL_ADDRESS, CAL_SIZE, reference, working, limits, XCP_TEST_N_LIMITS, regions, 2U,
        {ID_ADDRESS, ID_ADDRESS + 22U, ID_ADDRESS + 30U}, {22U, 8U, 20U}, ID_ADDRESS + 50U, 4U,
        {secret_cal, secret_daq},
    };
    xcp_init(&slave, seed);
    return &slave;
}

bool t_command(const can_frame_t *cmd, can_frame_t *res) { return xcp_command(&slave, &map, cmd, res); }
uint32_t t_event(can_frame_t *out) { return xcp_event(&slave, &map, out); }
uint8_t t_ecu_page(void) { return xcp_ecu_page(&slave); }
uint8_t *t_meas(void) { return meas; }
uint8_t *t_working(void) { return working; }
uint8_t *t_reference(void) { return reference; }
