/* The test calibration segment's parameters (64 bytes), for the XCP test slave (xcp_test_app.c) and its fuzz
 * harness (tests/fuzz/fuzz_xcp.c): u8 0 [0, 100]; i16 2 [-1000, 1000]; u16 4 [0, 60000]; i32 8
 * [-100000, 100000]; i8 12 [-50, 50]; sixteen u8 16..31 [0, 200]; bytes 1, 6, 7, 13..15 and 32..63 belong to no
 * parameter. */
#ifndef XCP_TEST_LIMITS_H
#define XCP_TEST_LIMITS_H
#include "xcp.h"
#define XCP_TEST_N_LIMITS (6U)
static const xcp_limit_t limits[XCP_TEST_N_LIMITS] = {
    {0U, 1U, 1U, 0U, 0, 100}, {2U, 1U, 2U, 1U, -1000, 1000}, {4U, 1U, 2U, 0U, 0, 60000},
    {8U, 1U, 4U, 1U, -100000, 100000}, {12U, 1U, 1U, 1U, -50, 50}, {16U, 16U, 1U, 0U, 0, 200},
};
#endif /* XCP_TEST_LIMITS_H */
