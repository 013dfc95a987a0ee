/* AES-128 encryption, FIPS 197; see aes128.h.
 *
 * Timing: no branch and no loop bound depends on the key or the data; xtime is computed with masks. SubBytes
 * is the one lookup indexed by secret bytes (a bitsliced S-box costs several times the instructions, past the
 * step's budget): its table is in SRAM (`.data`, not `const` in flash), which the Cortex-M4 reaches in a fixed
 * time with no cache; flash is not used for it because flash accelerators (STM32F4's ART) cache data. On a
 * host with data caches (the host build is a test twin, not a deployment) the lookup is a cache-timing channel. */
#include "aes128.h"

/* FIPS 197 Figure 7, computed from its definition (multiplicative inverse in GF(2^8), then the affine map). */
static uint8_t aes_sbox[256] = {
    0x63U, 0x7CU, 0x77U, 0x7BU, 0xF2U, 0x6BU, 0x6FU, 0xC5U, 0x30U, 0x01U, 0x67U, 0x2BU, 0xFEU, 0xD7U, 0xABU, 0x76U,
    0xCAU, 0x82U, 0xC9U, 0x7DU, 0xFAU, 0x59U, 0x47U, 0xF0U, 0xADU, 0xD4U, 0xA2U, 0xAFU, 0x9CU, 0xA4U, 0x72U, 0xC0U,
    0xB7U, 0xFDU, 0x93U, 0x26U, 0x36U, 0x3FU, 0xF7U, 0xCCU, 0x34U, 0xA5U, 0xE5U, 0xF1U, 0x71U, 0xD8U, 0x31U, 0x15U,
    0x04U, 0xC7U, 0x23U, 0xC3U, 0x18U, 0x96U, 0x05U, 0x9AU, 0x07U, 0x12U, 0x80U, 0xE2U, 0xEBU, 0x27U, 0xB2U, 0x75U,
    0x09U, 0x83U, 0x2CU, 0x1AU, 0x1BU, 0x6EU, 0x5AU, 0xA0U, 0x52U, 0x3BU, 0xD6U, 0xB3U, 0x29U, 0xE3U, 0x2FU, 0x84U,
    0x53U, 0xD1U, 0x00U, 0xEDU, 0x20U, 0xFCU, 0xB1U, 0x5BU, 0x6AU, 0xCBU, 0xBEU, 0x39U, 0x4AU, 0x4CU, 0x58U, 0xCFU,
    0xD0U, 0xEFU, 0xAAU, 0xFBU, 0x43U, 0x4DU, 0x33U, 0x85U, 0x45U, 0xF9U, 0x02U, 0x7FU, 0x50U, 0x3CU, 0x9FU, 0xA8U,
    0x51U, 0xA3U, 0x40U, 0x8FU, 0x92U, 0x9DU, 0x38U, 0xF5U, 0xBCU, 0xB6U, 0xDAU, 0x21U, 0x10U, 0xFFU, 0xF3U, 0xD2U,
    0xCDU, 0x0CU, 0x13U, 0xECU, 0x5FU, 0x97U, 0x44U, 0x17U, 0xC4U, 0xA7U, 0x7EU, 0x3DU, 0x64U, 0x5DU, 0x19U, 0x73U,
    0x60U, 0x81U, 0x4FU, 0xDCU, 0x22U, 0x2AU, 0x90U, 0x88U, 0x46U, 0xEEU, 0xB8U, 0x14U, 0xDEU, 0x5EU, 0x0BU, 0xDBU,
    0xE0U, 0x32U, 0x3AU, 0x0AU, 0x49U, 0x06U, 0x24U, 0x5CU, 0xC2U, 0xD3U, 0xACU, 0x62U, 0x91U, 0x95U, 0xE4U, 0x79U,
    0xE7U, 0xC8U, 0x37U, 0x6DU, 0x8DU, 0xD5U, 0x4EU, 0xA9U, 0x6CU, 0x56U, 0xF4U, 0xEAU, 0x65U, 0x7AU, 0xAEU, 0x08U,
    0xBAU, 0x78U, 0x25U, 0x2EU, 0x1CU, 0xA6U, 0xB4U, 0xC6U, 0xE8U, 0xDDU, 0x74U, 0x1FU, 0x4BU, 0xBDU, 0x8BU, 0x8AU,
    0x70U, 0x3EU, 0xB5U, 0x66U, 0x48U, 0x03U, 0xF6U, 0x0EU, 0x61U, 0x35U, 0x57U, 0xB9U, 0x86U, 0xC1U, 0x1DU, 0x9EU,
    0xE1U, 0xF8U, 0x98U, 0x11U, 0x69U, 0xD9U, 0x8EU, 0x94U, 0x9BU, 0x1EU, 0x87U, 0xE9U, 0xCEU, 0x55U, 0x28U, 0xDFU,
    0x8CU, 0xA1U, 0x89U, 0x0DU, 0xBFU, 0xE6U, 0x42U, 0x68U, 0x41U, 0x99U, 0x2DU, 0x0FU, 0xB0U, 0x54U, 0xBBU, 0x16U,
};

static uint32_t sub_word(uint32_t w)
{
    return (uint32_t)aes_sbox[w & 0xFFU] | ((uint32_t)aes_sbox[(w >> 8U) & 0xFFU] << 8U) |
           ((uint32_t)aes_sbox[(w >> 16U) & 0xFFU] << 16U) | ((uint32_t)aes_sbox[w >> 24U] << 24U);
}

/* {02} times each byte of w (FIPS 197 4.2.1), all four at once, without a branch. */
static uint32_t xtime4(uint32_t w)
{
    return ((w & 0x7F7F7F7FU) << 1U) ^ (((w >> 7U) & 0x01010101U) * 0x1BU);
}

static uint32_t rotr8(uint32_t w) /* byte i of the result is byte i + 1 of w */
{
    return (w >> 8U) | (w << 24U);
}

/* MixColumns on one column (FIPS 197 5.1.3): b_i = {02} a_i + {03} a_i+1 + a_i+2 + a_i+3. */
static uint32_t mix_column(uint32_t a)
{
    uint32_t r1 = rotr8(a);
    return xtime4(a ^ r1) ^ r1 ^ rotr8(r1) ^ rotr8(rotr8(r1));
}

static uint32_t load32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8U) | ((uint32_t)p[2] << 16U) | ((uint32_t)p[3] << 24U);
}

static void store32(uint8_t *p, uint32_t w)
{
    p[0] = (uint8_t)w;
    p[1] = (uint8_t)(w >> 8U);
    p[2] = (uint8_t)(w >> 16U);
    p[3] = (uint8_t)(w >> 24U);
}

void aes128_expand(aes128_key_t *schedule, const uint8_t key[AES128_KEY_BYTES])
{
    uint32_t rcon = 0x01U;
    uint32_t i;
    for (i = 0U; i < 4U; i++) {
        schedule->round_key[i] = load32(&key[4U * i]);
    }
    for (i = 4U; i < AES128_KEY_WORDS; i++) {
        uint32_t t = schedule->round_key[i - 1U];
        if ((i % 4U) == 0U) { /* the loop index, not a secret */
            t = sub_word(rotr8(t)) ^ rcon; /* RotWord, SubWord, Rcon in the first byte */
            rcon = xtime4(rcon) & 0xFFU;
        }
        schedule->round_key[i] = schedule->round_key[i - 4U] ^ t;
    }
}

void aes128_encrypt(const aes128_key_t *schedule, const uint8_t in[AES128_BLOCK_BYTES],
                    uint8_t out[AES128_BLOCK_BYTES])
{
    const uint32_t *rk = schedule->round_key;
    uint32_t s[4];
    uint32_t t[4];
    uint32_t c;
    uint32_t round;
    for (c = 0U; c < 4U; c++) {
        s[c] = load32(&in[4U * c]) ^ rk[c];
    }
    for (round = 1U; round <= AES128_ROUNDS; round++) {
        for (c = 0U; c < 4U; c++) { /* SubBytes and ShiftRows: row r of column c from column c + r */
            t[c] = (uint32_t)aes_sbox[s[c] & 0xFFU] | ((uint32_t)aes_sbox[(s[(c + 1U) % 4U] >> 8U) & 0xFFU] << 8U) |
                   ((uint32_t)aes_sbox[(s[(c + 2U) % 4U] >> 16U) & 0xFFU] << 16U) |
                   ((uint32_t)aes_sbox[s[(c + 3U) % 4U] >> 24U] << 24U);
        }
        for (c = 0U; c < 4U; c++) { /* MixColumns, but in the last round (FIPS 197 5.1), and AddRoundKey */
            s[c] = ((round < AES128_ROUNDS) ? mix_column(t[c]) : t[c]) ^ rk[(4U * round) + c];
        }
    }
    for (c = 0U; c < 4U; c++) {
        store32(&out[4U * c], s[c]);
    }
}
