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
    uint8_t tag[AES128_BLOCK_BYTES];
    uint32_t i;
    if (tx->freshness == SECOC_FRESHNESS_MAX) {
        return false;
    }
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
    return true;
}

secoc_verdict_t secoc_verify(secoc_rx_t *rx, const cmac_key_t *key, uint16_t data_id, const uint8_t *frame,
                             uint32_t length)
{
    uint8_t tag[AES128_BLOCK_BYTES];
    uint32_t carried = 0U;
    uint32_t ahead;
    uint32_t window;
    uint32_t padding = 0U;
    uint32_t i;
    if (length != SECOC_FRAME_BYTES) {
        return SECOC_MALFORMED;
    }
    for (i = SECOC_MAC_OFFSET + SECOC_MAC_BYTES; i < SECOC_FRAME_BYTES; i++) {
        padding |= frame[i];
    }
    if (padding != 0U) {
        return SECOC_MALFORMED;
    }
    for (i = 0U; i < SECOC_FRESHNESS_BYTES; i++) {
        carried |= (uint32_t)frame[SECOC_FRESHNESS_OFFSET + i] << (8U * i);
    }
    ahead = (carried - rx->freshness) & (SECOC_CARRIED - 1U);
    if ((ahead == 0U) || (ahead > SECOC_AHEAD_MAX)) {
        return SECOC_REPLAYED;
    }
    window = SECOC_WINDOW + rx->silent_steps;
    if (window > SECOC_AHEAD_MAX) {
        window = SECOC_AHEAD_MAX;
    }
    if ((ahead > window) || (ahead > (SECOC_FRESHNESS_MAX - rx->freshness))) {
        return SECOC_OUT_OF_WINDOW;
    }
    authenticator(key, data_id, frame, rx->freshness + ahead, tag);
    if (!cmac_equal(tag, &frame[SECOC_MAC_OFFSET], SECOC_MAC_BYTES)) {
        return SECOC_MAC_FAILED;
    }
    rx->freshness += ahead;
    rx->silent_steps = 0U;
    return SECOC_AUTHENTIC;
}

void secoc_rx_step(secoc_rx_t *rx)
{
    if (rx->silent_steps < SECOC_AHEAD_MAX) {
        rx->silent_steps++;
    }
}
