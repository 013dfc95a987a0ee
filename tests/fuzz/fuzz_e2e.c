/* libFuzzer harness: the E2E Profile 1 check (e2e_p01.c) against a model written here from the profile's
 * definition: the CRC bit by bit (CRC-8 SAE J1850, polynomial 0x1D; over the data ID's low and high byte, then the
 * frame's bytes after the CRC; chained as Profile 1 chains Crc_CalculateCRC8, so start 0x00 and no final XOR),
 * the counter's status by its delta modulo 15.
 *
 * Input: the data ID (2 bytes, little endian), the largest delta accepted, then frames of [length, bytes].
 * Every frame's status must be the model's (abort() = a finding). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "e2e_p01.h"

static uint8_t crc_bitwise(const uint8_t *bytes, size_t n)
{
    uint8_t crc = 0x00U;
    size_t i;
    for (i = 0U; i < n; i++) {
        int b;
        crc ^= bytes[i];
        for (b = 0; b < 8; b++) {
            crc = (uint8_t)(((crc & 0x80U) != 0U) ? ((crc << 1) ^ 0x1DU) : (crc << 1));
        }
    }
    return crc;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    e2e_p01_receiver_t rx;
    uint16_t data_id;
    uint8_t max_delta;
    int has_last = 0;
    uint8_t last = 0U;
    size_t at = 3U;
    if (size < 3U) {
        return 0;
    }
    data_id = (uint16_t)(data[0] | (data[1] << 8));
    max_delta = (uint8_t)(data[2] % 15U);
    e2e_p01_receiver_init(&rx, data_id, max_delta);
    while (at < size) {
        uint8_t message[2 + 64];
        const size_t dlc = ((size_t)data[at] % 65U) < (size - at - 1U) ? (size_t)data[at] % 65U : size - at - 1U;
        const uint8_t *frame = &data[at + 1U];
        e2e_p01_status_t expected;
        e2e_p01_status_t got;
        at += 1U + dlc;
        message[0] = (uint8_t)data_id;
        message[1] = (uint8_t)(data_id >> 8);
        if (dlc > 1U) {
            (void)memcpy(&message[2], &frame[1], dlc - 1U);
        }
        if ((dlc < 2U) || (frame[0] != crc_bitwise(message, 1U + dlc))) {
            expected = E2E_P01_WRONG_CRC;
        } else if ((frame[1] & 0x0FU) >= 15U) {
            expected = E2E_P01_WRONG_SEQUENCE;
        } else {
            const uint8_t counter = (uint8_t)(frame[1] & 0x0FU);
            const int delta = ((int)counter - (int)last + 15) % 15;
            if (!has_last) {
                expected = E2E_P01_INITIAL;
            } else if (delta == 0) {
                expected = E2E_P01_REPEATED;
            } else {
                expected = (delta <= max_delta) ? E2E_P01_OK : E2E_P01_WRONG_SEQUENCE;
            }
            if (has_last == 0 || delta != 0) {
                last = counter;
            }
            has_last = 1;
        }
        got = e2e_p01_check(&rx, frame, dlc);
        if (got != expected) {
            (void)fprintf(stderr, "invariant broken: status %d, the model's %d\n", (int)got, (int)expected);
            abort();
        }
    }
    return 0;
}
