/* Test driver: the whole ECU application (ecu.c) over frames read from stdin, its answers to stdout (binary,
 * host byte order). Each record is one can_frame_t; an accepted HIL_TICK is answered by ecu_on_tick. For every
 * frame read, a uint32 count of answer frames follows, then those frames. Built with the sanitizers by
 * tests/test_ecu_c.py; the strategy is argv[1]; argv[2], if given, the bus (ecu_bus_t), whose keys are then the
 * first WIRE_SECOC_SENDERS * SECOC_KEY_BYTES bytes of stdin. */
#include <stdio.h>
#include <stdlib.h>

#include "ecu.h"

int main(int argc, char **argv)
{
    static ecu_t ecu;
    can_frame_t frame;
    can_frame_t out[ECU_TICK_FRAMES];
    static uint8_t keys[WIRE_SECOC_SENDERS * SECOC_KEY_BYTES];
    if ((argc < 2) || (argc > 3) || !ecu_init(&ecu, (int32_t)atoi(argv[1]))) {
        return 2;
    }
    if (argc == 3) {
        const uint32_t bus = (uint32_t)atoi(argv[2]);
        if ((fread(keys, sizeof keys, 1U, stdin) != 1U) || !ecu_set_bus(&ecu, bus, keys, (uint32_t)sizeof keys)) {
            return 2;
        }
    }
    while (fread(&frame, sizeof frame, 1U, stdin) == 1U) {
        uint32_t tick = 0U;
        uint32_t n = 0U;
        if (ecu_receive(&ecu, &frame, &tick)) {
            n = ecu_on_tick(&ecu, tick, out);
        }
        if ((fwrite(&n, sizeof n, 1U, stdout) != 1U) || (fwrite(out, sizeof out[0], n, stdout) != n)) {
            return 3;
        }
    }
    return 0;
}
