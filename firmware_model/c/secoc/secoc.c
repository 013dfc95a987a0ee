/* SecOC sender and receiver; see secoc.h and firmware_model/secoc.py. */
#include "secoc.h"

#define SECOC_INPUT_BYTES (2U + SECOC_PDU_BYTES + 4U) /* data ID | PDU | full freshness value */

/* The first SECOC_MAC_BYTES of AES-128-CMAC over the DataToAuthenticator. */
static void authenticator(const cmac_key_t *key, uint16_t data_id, const uint8_t *pdu, uint32_t freshness,
                          uint8_t tag[AES128_BLOCK_BYTES])
{
    uint8_t input[SECOC_INPUT_BYTES];
    uint32_t i;
    input[0] = (uint8_t)(data_id >> 8U);
    input[1] = (uint8_t)data_id;
    for (i = 0U; i < SECOC_PDU_BYTES; i++) {
        input[2U + i] = pdu[i];
    }
    for (i = 0U; i < 4U; i++) {
        input[2U + SECOC_PDU_BYTES + i] = (uint8_t)(freshness >> (8U * (3U - i)));
    }
    cmac_tag(key, input, SECOC_INPUT_BYTES, tag);
}

bool secoc_protect(secoc_tx_t *tx, const cmac_key_t *key, uint16_t data_id, uint8_t frame[SECOC_FRAME_BYTES])
{
    const bool fresh = tx->freshness != SECOC_FRESHNESS_MAX;
    if (fresh) {
        uint8_t tag[AES128_BLOCK_BYTES];
        uint32_t i;
        tx->freshness++;
        for (i = 0U; i < SECOC_FRESHNESS_BYTES; i++) {
            frame[SECOC_FRESHNESS_OFFSET + i] = (uint8_t)(tx->freshness >> (8U * i));
        }
        authenticator(key, data_id, frame, tx->freshness, tag);
        for (i = 0U; i < SECOC_MAC_BYTES; i++) {
            frame[SECOC_MAC_OFFSET + i] = tag[i];
        }
        for (i = SECOC_MAC_OFFSET + SECOC_MAC_BYTES; i < SECOC_FRAME_BYTES; i++) {
            frame[i] = 0U;
        }
    }
    return fresh;
}

/* How far ahead of the last accepted value the frame's carried bits put it (0: not ahead), or 0 when its form
 * (length, padding) is wrong, which *malformed says. */
static uint32_t ahead_of(const secoc_rx_t *rx, const uint8_t *frame, uint32_t length, bool *malformed)
{
    uint32_t carried = 0U;
    *malformed = length != SECOC_FRAME_BYTES;
    if (!*malformed) {
        uint32_t padding = 0U;
        uint32_t i;
        for (i = SECOC_MAC_OFFSET + SECOC_MAC_BYTES; i < SECOC_FRAME_BYTES; i++) {
            padding |= frame[i];
        }
        *malformed = padding != 0U;
        for (i = 0U; i < SECOC_FRESHNESS_BYTES; i++) {
            carried |= (uint32_t)frame[SECOC_FRESHNESS_OFFSET + i] << (8U * i);
        }
    }
    return *malformed ? 0U : ((carried - rx->freshness) & (SECOC_CARRIED - 1U));
}

secoc_verdict_t secoc_verify(secoc_rx_t *rx, const cmac_key_t *key, uint16_t data_id, const uint8_t *frame,
                             uint32_t length)
{
    bool malformed = false;
    const uint32_t ahead = ahead_of(rx, frame, length, &malformed);
    const uint32_t window = ((SECOC_WINDOW + rx->silent_steps) > SECOC_AHEAD_MAX) ? SECOC_AHEAD_MAX
                                                                                   : (SECOC_WINDOW + rx->silent_steps);
    secoc_verdict_t verdict;
    if (malformed) {
        verdict = SECOC_MALFORMED;
    } else if ((ahead == 0U) || (ahead > SECOC_AHEAD_MAX)) {
        verdict = SECOC_REPLAYED;
    } else if ((ahead > window) || (ahead > (SECOC_FRESHNESS_MAX - rx->freshness))) {
        verdict = SECOC_OUT_OF_WINDOW;
    } else {
        uint8_t tag[AES128_BLOCK_BYTES];
        authenticator(key, data_id, frame, rx->freshness + ahead, tag);
        verdict = cmac_equal(tag, &frame[SECOC_MAC_OFFSET], SECOC_MAC_BYTES) ? SECOC_AUTHENTIC : SECOC_MAC_FAILED;
    }
    if (verdict == SECOC_AUTHENTIC) {
        rx->freshness += ahead;
        rx->silent_steps = 0U;
    }
    return verdict;
}

void secoc_rx_step(secoc_rx_t *rx)
{
    if (rx->silent_steps < SECOC_AHEAD_MAX) {
        rx->silent_steps++;
    }
}
