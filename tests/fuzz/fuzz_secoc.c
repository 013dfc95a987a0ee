/* libFuzzer harness: SecOC's receiver (secoc/secoc.c) against a sender that holds the key and the fuzzer, which
 * does not: it hears every authentic frame, may deliver it, again, late, changed, or send frames of its own.
 *
 * Input: operations, each a byte and its operands: 0 the sender sends [8 PDU bytes] (the frame is heard, kept
 * among the last HISTORY), 1 deliver a kept frame [which], 2 deliver a kept frame changed [which, at, xor],
 * 3 deliver a frame of the fuzzer's [length, bytes], 4 a receiver step, 5 the sender's frames lost [how many].
 * Invariants (abort() = a finding): a frame is AUTHENTIC only if the sender made it, byte for byte, and its
 * freshness value is past the last accepted; the sender's next frame after the last accepted is AUTHENTIC. */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_check.h"

#include "secoc.h"

#define HISTORY (64U)
#define DATA_ID (0x2100U)

static struct {
    uint8_t frame[SECOC_FRAME_BYTES];
    uint32_t freshness;
} kept[HISTORY];
static uint32_t n_kept;


/* the freshness value of the sender's frame equal to this one, 0 if it made none */
static uint32_t made(const uint8_t *frame, uint32_t length)
{
    uint32_t i;
    if (length != SECOC_FRAME_BYTES) {
        return 0U;
    }
    for (i = 0U; (i < n_kept) && (i < HISTORY); i++) {
        if (memcmp(kept[i].frame, frame, SECOC_FRAME_BYTES) == 0) {
            return kept[i].freshness;
        }
    }
    return 0U;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const uint8_t secret[SECOC_KEY_BYTES] = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                                    0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};
    cmac_key_t key;
    secoc_tx_t tx = {0U};
    secoc_rx_t rx = {0U, 0U};
    uint32_t accepted = 0U; /* the last freshness value the receiver took */
    size_t at = 0U;
    cmac_init(&key, secret);
    n_kept = 0U;
    while (at < size) {
        const uint8_t op = (uint8_t)(data[at] % 6U);
        uint8_t frame[64];
        uint32_t length = SECOC_FRAME_BYTES;
        uint32_t genuine;
        at++;
        (void)memset(frame, 0, sizeof frame);
        if (op == 0U) {
            if ((at + SECOC_PDU_BYTES) > size) {
                break;
            }
            (void)memcpy(frame, &data[at], SECOC_PDU_BYTES);
            at += SECOC_PDU_BYTES;
            if (secoc_protect(&tx, &key, DATA_ID, frame)) {
                (void)memcpy(kept[n_kept % HISTORY].frame, frame, SECOC_FRAME_BYTES);
                kept[n_kept % HISTORY].freshness = tx.freshness;
                n_kept++;
            }
            continue;
        } else if (op == 4U) {
            secoc_rx_step(&rx);
            continue;
        } else if (op == 5U) {
            if (at >= size) {
                break;
            }
            tx.freshness += data[at]; /* frames sent that no one heard */
            at++;
            continue;
        } else if ((op == 1U) || (op == 2U)) {
            const uint32_t need = (op == 1U) ? 1U : 3U;
            if (((at + need) > size) || (n_kept == 0U)) {
                break;
            }
            (void)memcpy(frame, kept[data[at] % ((n_kept < HISTORY) ? n_kept : HISTORY)].frame, SECOC_FRAME_BYTES);
            if (op == 2U) {
                frame[data[at + 1U] % SECOC_FRAME_BYTES] ^= data[at + 2U];
            }
            at += need;
        } else {
            if (at >= size) {
                break;
            }
            length = data[at] % 65U;
            at++;
            length = ((size - at) < length) ? (uint32_t)(size - at) : length;
            (void)memcpy(frame, &data[at], length);
            at += length;
        }
        genuine = made(frame, length);
        {
            const bool next = (genuine != 0U) && (genuine == accepted + 1U);
            const secoc_verdict_t v = secoc_verify(&rx, &key, DATA_ID, frame, length);
            if (v == SECOC_AUTHENTIC) {
                check((genuine != 0U) && (genuine > accepted));
                accepted = genuine;
            }
            check(!next || (v == SECOC_AUTHENTIC));
        }
    }
    return 0;
}
