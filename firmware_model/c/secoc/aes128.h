/* AES-128 encryption (FIPS 197): all CMAC (NIST SP 800-38B) needs; no decryption.
 * The state and round keys are four 32-bit columns, row 0 in the low byte. */
#ifndef AES128_H
#define AES128_H

#include <stdint.h>

#define AES128_BLOCK_BYTES (16U)
#define AES128_KEY_BYTES (16U)
#define AES128_ROUNDS (10U)
#define AES128_KEY_WORDS (4U * (AES128_ROUNDS + 1U)) /* FIPS 197 5.2: Nb (Nr + 1) */

typedef struct {
    uint32_t round_key[AES128_KEY_WORDS];
} aes128_key_t;

/* KeyExpansion (FIPS 197 5.2), once per key: the blocks then need only `aes128_encrypt`. */
void aes128_expand(aes128_key_t *schedule, const uint8_t key[AES128_KEY_BYTES]);
/* Cipher (FIPS 197 5.1); `in` and `out` may be the same buffer. */
void aes128_encrypt(const aes128_key_t *schedule, const uint8_t in[AES128_BLOCK_BYTES],
                    uint8_t out[AES128_BLOCK_BYTES]);

#endif /* AES128_H */
