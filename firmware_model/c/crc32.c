/* CRC-32; see crc32.h. */
#include "crc32.h"

uint32_t crc32_ieee(const uint8_t *p, uint32_t n)
{
    uint32_t crc = 0xFFFFFFFFU;
    uint32_t i;
    uint32_t b;
    for (i = 0U; i < n; i++) {
        crc ^= p[i];
        for (b = 0U; b < 8U; b++) {
            uint32_t mask = 0U - (crc & 1U);
            crc = (crc >> 1U) ^ (0xEDB88320U & mask);
        }
    }
    return ~crc;
}
