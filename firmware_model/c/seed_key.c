/* Seed and key; see seed_key.h. */
#include "seed_key.h"

uint32_t seed_key_next(uint32_t *state)
{
    uint32_t s = *state;
    s ^= s << 13U;
    s ^= s >> 17U;
    s ^= s << 5U;
    *state = s;
    return s;
}

uint32_t seed_key_key(uint32_t seed, uint32_t secret)
{
    uint32_t k = seed ^ secret;
    k = (k ^ (k >> 16U)) * 0x045D9F3BU;
    k = (k ^ (k >> 16U)) * 0x045D9F3BU;
    return k ^ (k >> 16U);
}
