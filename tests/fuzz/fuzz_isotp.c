/* libFuzzer harness: the server's ISO-TP (uds/isotp.c) against two models written here from ISO 15765-2:2016:
 * a receiver (single frames of 1..7 bytes; a first frame of 8 bytes announcing 8..DIAG_ISOTP_RX_BYTES, then
 * consecutive frames in sequence, N_Cr in steps; the rules isotp.h states for what is ignored or abandons) and a
 * tester that reassembles what the server sends.
 *
 * Input: operations, each a byte and its operands: 0 a request frame [dlc, bytes] (bit 7 of the operation:
 * functional), 1 a step, 2 a response to send [length low, length high, fill], 3 the frames due now.
 * Invariants (abort() = a finding): a request completes exactly when the model's does, with its bytes; every frame
 * sent is 8 bytes; a response the tester reassembles is the one sent. */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_check.h"

#include "isotp.h"

static isotp_t server;

/* the receiver's model */
static struct {
    int receiving;
    uint32_t length;
    uint32_t have;
    uint32_t sn;
    uint32_t timer;
    uint8_t bytes[DIAG_ISOTP_RX_BYTES];
} rx;

/* the tester, reassembling the server's frames */
static struct {
    uint8_t sent[DIAG_ISOTP_TX_BYTES];
    uint32_t sent_length;
    int receiving;
    uint32_t length;
    uint32_t have;
    uint32_t sn;
    uint8_t bytes[DIAG_ISOTP_TX_BYTES];
} tester;


/* the model's verdict on a request frame: 1 when it completes a request */
static int model_receive(const uint8_t *d, uint32_t dlc, int functional)
{
    const uint32_t pci = (dlc >= 1U) ? (uint32_t)(d[0] >> 4) : 0xFFU;
    int complete = 0;
    if ((dlc < 1U) || (dlc > 8U)) {
        return 0;
    }
    if (pci == 0U) {
        const uint32_t n = d[0] & 0x0FU;
        if ((n >= 1U) && (n <= 7U) && (dlc >= n + 1U)) {
            (void)memcpy(rx.bytes, &d[1], n);
            rx.length = n;
            rx.receiving = 0;
            complete = 1;
        }
    } else if (functional) {
        /* single frames only */
    } else if ((pci == 1U) && (dlc == 8U)) {
        const uint32_t n = ((uint32_t)(d[0] & 0x0FU) << 8) | d[1];
        if ((n == 0U) || (n > DIAG_ISOTP_RX_BYTES)) {
            rx.receiving = 0;
        } else if (n >= 8U) {
            (void)memcpy(rx.bytes, &d[2], 6U);
            rx.length = n;
            rx.have = 6U;
            rx.sn = 1U;
            rx.timer = 0U;
            rx.receiving = 1;
        }
    } else if ((pci == 2U) && rx.receiving) {
        const uint32_t want = (rx.length - rx.have < 7U) ? rx.length - rx.have : 7U;
        if ((d[0] & 0x0FU) != rx.sn) {
            rx.receiving = 0;
        } else if (dlc >= want + 1U) {
            (void)memcpy(&rx.bytes[rx.have], &d[1], want);
            rx.have += want;
            rx.sn = (rx.sn + 1U) & 0x0FU;
            rx.timer = 0U;
            if (rx.have == rx.length) {
                rx.receiving = 0;
                complete = 1;
            }
        }
    }
    return complete;
}

static void tester_hears(const can_frame_t *f)
{
    const uint32_t pci = f->data[0] >> 4;
    check(f->dlc == 8U);
    if (pci == 0U) { /* a single frame */
        const uint32_t n = f->data[0] & 0x0FU;
        check((n >= 1U) && (n <= 7U) && (n == tester.sent_length));
        check(memcmp(&f->data[1], tester.sent, n) == 0);
        tester.receiving = 0;
    } else if (pci == 1U) {
        tester.length = ((uint32_t)(f->data[0] & 0x0FU) << 8) | f->data[1];
        check((tester.length == tester.sent_length) && (tester.length > 7U));
        (void)memcpy(tester.bytes, &f->data[2], 6U);
        tester.have = 6U;
        tester.sn = 1U;
        tester.receiving = 1;
    } else if (pci == 2U) {
        const uint32_t want = (tester.length - tester.have < 7U) ? tester.length - tester.have : 7U;
        check(tester.receiving && ((f->data[0] & 0x0FU) == tester.sn));
        (void)memcpy(&tester.bytes[tester.have], &f->data[1], want);
        tester.have += want;
        tester.sn = (tester.sn + 1U) & 0x0FU;
        if (tester.have == tester.length) {
            check(memcmp(tester.bytes, tester.sent, tester.length) == 0);
            tester.receiving = 0;
        }
    } else {
        check(pci == 3U); /* the server's own flow control */
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t at = 0U;
    isotp_init(&server);
    (void)memset(&rx, 0, sizeof rx);
    (void)memset(&tester, 0, sizeof tester);
    while (at < size) {
        const uint8_t op = data[at];
        at++;
        if ((op & 0x7FU) % 4U == 0U) {
            can_frame_t f;
            uint32_t dlc;
            int expected;
            bool got;
            uint16_t length = 0U;
            const uint8_t *request;
            if (at >= size) {
                break;
            }
            (void)memset(&f, 0, sizeof f);
            dlc = data[at] % 10U; /* 9: longer than a classical frame */
            at++;
            dlc = ((size - at) < dlc) ? (uint32_t)(size - at) : dlc;
            f.id = 0x7E0U;
            f.dlc = (uint8_t)dlc;
            (void)memcpy(f.data, &data[at], dlc);
            at += dlc;
            expected = model_receive(f.data, dlc, (op & 0x80U) != 0U);
            got = isotp_receive(&server, &f, (op & 0x80U) != 0U);
            check(got == (expected != 0));
            if (got) {
                request = isotp_request(&server, &length);
                check((length == rx.length) && (memcmp(request, rx.bytes, length) == 0));
            }
        } else if ((op & 0x7FU) % 4U == 1U) {
            isotp_tick(&server);
            if (rx.receiving) {
                rx.timer++;
                if (rx.timer >= DIAG_ISOTP_N_CR_TICKS) {
                    rx.receiving = 0;
                }
            }
        } else if ((op & 0x7FU) % 4U == 2U) {
            uint32_t n;
            uint32_t i;
            if ((at + 3U) > size) {
                break;
            }
            n = ((uint32_t)data[at] | ((uint32_t)data[at + 1U] << 8)) % (DIAG_ISOTP_TX_BYTES + 2U);
            for (i = 0U; (i < n) && (i < DIAG_ISOTP_TX_BYTES); i++) {
                tester.sent[i] = (uint8_t)(data[at + 2U] + i);
            }
            at += 3U;
            if (isotp_send(&server, tester.sent, (uint16_t)n)) {
                check((n >= 1U) && (n <= DIAG_ISOTP_TX_BYTES));
                tester.sent_length = n;
                tester.receiving = 0;
            } else {
                check((n == 0U) || (n > DIAG_ISOTP_TX_BYTES));
            }
        } else {
            can_frame_t out;
            uint32_t burst = 0U;
            while (isotp_poll(&server, &out, &burst)) {
                check(burst <= DIAG_ISOTP_BURST);
                tester_hears(&out);
            }
        }
    }
    return 0;
}
