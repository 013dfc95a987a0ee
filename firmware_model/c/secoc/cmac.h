/* AES-CMAC (NIST SP 800-38B; RFC 4493) with AES-128, and a constant-time comparison of tags. */
#ifndef CMAC_H
#define CMAC_H

#include <stdbool.h>
#include <stdint.h>

#include "aes128.h"

typedef struct {
    aes128_key_t schedule;
    uint8_t k1[AES128_BLOCK_BYTES]; /* the subkeys (SP 800-38B 6.1), derived once per key */
    uint8_t k2[AES128_BLOCK_BYTES];
} cmac_key_t;

void cmac_init(cmac_key_t *key, const uint8_t secret[AES128_KEY_BYTES]);
/* The full 16-byte tag of `length` bytes (SP 800-38B 6.2); a caller truncates to its most significant bytes. */
void cmac_tag(const cmac_key_t *key, const uint8_t *message, uint32_t length, uint8_t tag[AES128_BLOCK_BYTES]);
/* true when the first `length` bytes of a and b are equal, in a time that depends on `length` alone. */
bool cmac_equal(const uint8_t *a, const uint8_t *b, uint32_t length);

#endif /* CMAC_H */
