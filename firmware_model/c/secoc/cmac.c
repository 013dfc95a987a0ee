/* AES-CMAC, NIST SP 800-38B; see cmac.h. No branch depends on the key, the message's bytes or the tag. */
#include "cmac.h"

#define CMAC_RB (0x87U) /* R_128 (SP 800-38B 5.3) */

/* out = in << 1, then xor R_b when the bit shifted out was set (SP 800-38B 6.1 steps 2-3), without a branch. */
static void double_block(const uint8_t in[AES128_BLOCK_BYTES], uint8_t out[AES128_BLOCK_BYTES])
{
    uint32_t carry = ((uint32_t)in[0] >> 7U);
    uint32_t i;
    for (i = 0U; i < (AES128_BLOCK_BYTES - 1U); i++) {
        out[i] = (uint8_t)(((uint32_t)in[i] << 1U) | ((uint32_t)in[i + 1U] >> 7U));
    }
    out[AES128_BLOCK_BYTES - 1U] = (uint8_t)(((uint32_t)in[AES128_BLOCK_BYTES - 1U] << 1U) ^ ((0U - carry) & CMAC_RB));
}

void cmac_init(cmac_key_t *key, const uint8_t secret[AES128_KEY_BYTES])
{
    uint8_t l[AES128_BLOCK_BYTES];
    uint32_t i;
    for (i = 0U; i < AES128_BLOCK_BYTES; i++) {
        l[i] = 0U;
    }
    aes128_expand(&key->schedule, secret);
    aes128_encrypt(&key->schedule, l, l); /* L = CIPH_K(0^128) */
    double_block(l, key->k1);
    double_block(key->k1, key->k2);
}

void cmac_tag(const cmac_key_t *key, const uint8_t *message, uint32_t length, uint8_t tag[AES128_BLOCK_BYTES])
{
    /* n blocks, the last complete or padded with 10..0 (SP 800-38B 6.2 steps 2-4); the empty message is one
     * padded block */
    uint32_t blocks = (length == 0U) ? 1U : ((length + AES128_BLOCK_BYTES - 1U) / AES128_BLOCK_BYTES);
    uint32_t last = (blocks - 1U) * AES128_BLOCK_BYTES;
    uint32_t tail = length - last; /* bytes in the last block, 0..16 */
    const uint8_t *subkey = (tail == AES128_BLOCK_BYTES) ? key->k1 : key->k2;
    uint8_t c[AES128_BLOCK_BYTES];
    uint32_t b;
    uint32_t i;
    for (i = 0U; i < AES128_BLOCK_BYTES; i++) {
        c[i] = 0U;
    }
    for (b = 0U; b < (blocks - 1U); b++) { /* C_i = CIPH_K(C_i-1 xor M_i) */
        for (i = 0U; i < AES128_BLOCK_BYTES; i++) {
            c[i] ^= message[(b * AES128_BLOCK_BYTES) + i];
        }
        aes128_encrypt(&key->schedule, c, c);
    }
    for (i = 0U; i < AES128_BLOCK_BYTES; i++) {
        uint8_t m;
        if (i < tail) {
            m = message[last + i];
        } else {
            m = (i == tail) ? 0x80U : 0x00U;
        }
        c[i] ^= (uint8_t)(m ^ subkey[i]);
    }
    aes128_encrypt(&key->schedule, c, tag);
}

bool cmac_equal(const uint8_t *a, const uint8_t *b, uint32_t length)
{
    uint32_t diff = 0U;
    uint32_t i;
    for (i = 0U; i < length; i++) {
        diff |= (uint32_t)a[i] ^ (uint32_t)b[i];
    }
    return diff == 0U;
}
