/* SecOC (AUTOSAR Secure Onboard Communication) on one message: its sender and receiver. The C twin of
 * firmware_model/secoc.py, whose docstring gives the frame's layout; secoc_profile.h (generated from it) its
 * constants. */
#ifndef SECOC_H
#define SECOC_H

#include <stdbool.h>
#include <stdint.h>

#include "cmac.h"
#include "secoc_profile.h"

/* The order firmware_model.secoc.Verdict gives, the order of the checks. */
typedef enum {
    SECOC_AUTHENTIC = 0,
    SECOC_MAC_FAILED = 1,
    SECOC_REPLAYED = 2,
    SECOC_OUT_OF_WINDOW = 3,
    SECOC_MALFORMED = 4,
    SECOC_VERDICTS = 5
} secoc_verdict_t;

typedef struct {
    uint32_t freshness;    /* the last value accepted (0: none yet) */
    uint32_t silent_steps; /* receiver steps since, up to SECOC_AHEAD_MAX */
} secoc_rx_t;

typedef struct {
    uint32_t freshness; /* the last value sent */
} secoc_tx_t;

/* frame[0..7] holds the authentic PDU (zero padded); fills bytes 8..19 with the next freshness value and the
 * authenticator. false, the frame untouched, once the value is exhausted (SECOC_FRESHNESS_MAX): send nothing. */
bool secoc_protect(secoc_tx_t *tx, const cmac_key_t *key, uint16_t data_id, uint8_t frame[SECOC_FRAME_BYTES]);
/* The frame's verdict; SECOC_AUTHENTIC makes its freshness value the last accepted. */
secoc_verdict_t secoc_verify(secoc_rx_t *rx, const cmac_key_t *key, uint16_t data_id, const uint8_t *frame,
                             uint32_t length);
/* One receiver step has passed: the window grows by one. */
void secoc_rx_step(secoc_rx_t *rx);

#endif /* SECOC_H */
