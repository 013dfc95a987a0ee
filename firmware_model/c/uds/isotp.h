/* ISO-TP (ISO 15765-2:2016), the server's side on classical CAN: normal 11-bit addressing, one physical and one
 * functional request ID in, one response ID out (the DBC's DIAG_* messages; the caller routes frames by ID).
 *
 * Reception: single frames (physical or functional), first and consecutive frames (physical only), answered by
 * a flow control CTS with block size 0 and STmin 0 (the whole request at once), or FC overflow for a first frame
 * announcing more than DIAG_ISOTP_RX_BYTES (or the 32-bit escape length). A new single or first frame abandons
 * a reception in progress (9.8.3); a consecutive frame out of sequence abandons it (N_WRONG_SN); a frame shorter
 * than its PCI says is ignored; N_Cr = DIAG_ISOTP_N_CR_TICKS steps between consecutive frames.
 * Transmission: a single frame, or a first frame then consecutive frames as the tester's flow control allows
 * (BS, STmin: 0 and 100-900 us send at once; 1-127 ms one frame every ceil(STmin / 10 ms) steps; a reserved
 * value as 127 ms; WAIT restarts N_Bs up to DIAG_ISOTP_MAX_WAIT times; overflow or an invalid FS abandons it),
 * at most DIAG_ISOTP_BURST frames in a row (then at the next step). N_Bs = DIAG_ISOTP_N_BS_TICKS steps.
 * Every frame sent is 8 bytes, padded with DIAG_ISOTP_PADDING. N_As and N_Ar (the bus's own transmission time)
 * are not timed: a frame is handed to the CAN port at once. */
#ifndef ISOTP_H
#define ISOTP_H

#include <stdbool.h>
#include <stdint.h>

#include "can_frame.h"
#include "diag_tables.h"

typedef struct {
    uint8_t rx[DIAG_ISOTP_RX_BYTES];
    uint16_t rx_length; /* announced by the first frame */
    uint16_t rx_have;
    uint16_t rx_timer; /* steps since the last frame of the reception (N_Cr) */
    uint8_t rx_state;
    uint8_t rx_sn;      /* the next consecutive frame's sequence number */
    uint8_t fc_pending; /* a flow control to send: 1 + its flow status */
    uint8_t tx_state;
    uint8_t tx[DIAG_ISOTP_TX_BYTES];
    uint16_t tx_length;
    uint16_t tx_sent;
    uint16_t tx_timer;   /* steps waiting for the tester's flow control (N_Bs) */
    uint16_t gap_ticks;  /* steps between consecutive frames, from STmin */
    uint16_t gap_left;
    uint8_t tx_sn;
    uint8_t block_size;  /* 0: no further flow control */
    uint8_t block_left;
    uint8_t waits;       /* FC WAIT in a row */
} isotp_t;

void isotp_init(isotp_t *t);
/* A frame on a request ID; true when it completed a request: isotp_request then gives it (and only then) */
bool isotp_receive(isotp_t *t, const can_frame_t *frame, bool functional);
const uint8_t *isotp_request(const isotp_t *t, uint16_t *length);
/* Start sending a response (a transmission in progress is abandoned); false for an empty or too long one */
bool isotp_send(isotp_t *t, const uint8_t *data, uint16_t length);
/* The next frame to send now, if any (a flow control first); at most DIAG_ISOTP_BURST in a row */
bool isotp_poll(isotp_t *t, can_frame_t *out, uint32_t *burst);
/* Each 10 ms step: the N_Bs and N_Cr timeouts and the STmin pacing */
void isotp_tick(isotp_t *t);

#endif /* ISOTP_H */
