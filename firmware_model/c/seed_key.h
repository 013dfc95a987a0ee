/* Seed and key, one design for the ECU's two tool ports: XCP's GET_SEED/UNLOCK (xcp/) and UDS's SecurityAccess
 * (uds/). A seed is not a secret (a tool sees it); the key function's secret is, one per resource or level. */
#ifndef SEED_KEY_H
#define SEED_KEY_H

#include <stdint.h>

/* xorshift32 (Marsaglia 2003): the next seed from *state (never 0 for a state that is not 0) */
uint32_t seed_key_next(uint32_t *state);
/* The key for a seed: the seed xored with the secret, then a 32-bit integer hash (two multiply-xorshift rounds).
 * It keeps a tool without the secret out; it is not cryptography. */
uint32_t seed_key_key(uint32_t seed, uint32_t secret);

#endif /* SEED_KEY_H */
