/* Frames of 0 and 1 byte through the E2E functions, each in a heap block of exactly its size (built with
 * AddressSanitizer by tests/test_e2e.py: a read or write past the frame aborts). Prints dlc, status, CRC. */
#include <stdio.h>
#include <stdlib.h>

#include "e2e_p01.h"

int main(void)
{
    size_t dlc;
    for (dlc = 0U; dlc < E2E_P01_HEADER_BYTES; dlc++) {
        uint8_t *frame = malloc(dlc); /* malloc(0): a block that owns no byte */
        e2e_p01_receiver_t rx;
        if (frame == NULL && dlc > 0U) {
            return 2;
        }
        if (dlc > 0U) {
            frame[0] = 0x5AU;
        }
        e2e_p01_receiver_init(&rx, 0x10A0U, E2E_P01_MAX_DELTA_COUNTER);
        e2e_p01_protect(frame, dlc, 0x10A0U, 3U);
        printf("%u %d %u\n", (unsigned)dlc, (int)e2e_p01_check(&rx, frame, dlc),
               (unsigned)e2e_p01_crc(frame, dlc, 0x10A0U));
        free(frame);
    }
    return 0;
}
