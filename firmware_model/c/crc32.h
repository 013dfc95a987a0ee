/* CRC-32 of IEEE 802.3 (reflected polynomial 0xEDB88320, initial and final xor 0xFFFFFFFF; zlib's crc32):
 * XCP's BUILD_CHECKSUM (type XCP_CRC_32) and the DTC memory's non-volatile image. Bitwise, no table. */
#ifndef CRC32_H
#define CRC32_H

#include <stdint.h>

uint32_t crc32_ieee(const uint8_t *p, uint32_t n);

#endif /* CRC32_H */
