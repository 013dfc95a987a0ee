/* libFuzzer harness: the generated wire C (shuttle_wire_glue.c over cantools' shuttle_wire.c): unpack and range
 * checks by frame ID on any payload of any length.
 *
 * Input: the frame ID (2 bytes, little endian, 11 bits), then the payload. Invariants (abort() = a finding): an
 * unknown ID or a payload shorter than the message is refused; an unpacked message packs back into the bytes
 * its signals hold (bits no signal covers cleared) and unpacks to the same raw values; a message in range stays
 * in range through that round trip. */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_check.h"

#include "shuttle_wire_glue.h"


int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    int64_t raw[WIRE_MAX_SIGNALS];
    int64_t again[WIRE_MAX_SIGNALS];
    uint8_t packed[64];
    uint8_t repacked[64];
    uint32_t id;
    int32_t index;
    int n;
    if (size < 2U) {
        return 0;
    }
    id = ((uint32_t)data[0] | ((uint32_t)data[1] << 8)) & 0x7FFU;
    index = wire_index(id);
    (void)memset(raw, 0x5A, sizeof raw);
    n = wire_unpack(id, &data[2], size - 2U, raw);
    if (index < 0) {
        check(n < 0);
        return 0;
    }
    if ((size - 2U) < wire_messages[index].dlc) {
        check(n < 0);
        return 0;
    }
    check(n == 0);
    {
        const uint8_t dlc = wire_messages[index].dlc;
        const bool in_range = wire_in_range(id, raw);
        check(wire_pack(id, raw, packed, sizeof packed) == (int)dlc);
        (void)memset(again, 0, sizeof again);
        check(wire_unpack(id, packed, dlc, again) == 0);
        check(memcmp(raw, again, wire_messages[index].signals * sizeof raw[0]) == 0);
        check(wire_in_range(id, again) == in_range);
        check(wire_pack(id, again, repacked, sizeof repacked) == (int)dlc);
        check(memcmp(packed, repacked, dlc) == 0);
    }
    return 0;
}
