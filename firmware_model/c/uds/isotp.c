/* ISO-TP, the server's side; see isotp.h. Clause numbers are ISO 15765-2:2016's. */
#include "isotp.h"

#include <string.h>

#define PCI_SF (0U)
#define PCI_FF (1U)
#define PCI_CF (2U)
#define PCI_FC (3U)
#define FS_CTS (0U)
#define FS_WAIT (1U)
#define FS_OVFLW (2U)
#define SF_MAX (7U)      /* bytes of a classical single frame (9.6.2) */
#define FF_BYTES (6U)
#define CF_BYTES (7U)
#define SN_MASK (0x0FU)
#define STMIN_MAX_MS (0x7FU)
#define TICK_MS (10U)

#define RX_IDLE (0U)
#define RX_RECEIVING (1U)
#define RX_COMPLETE (2U)
#define TX_IDLE (0U)
#define TX_FIRST (1U)
#define TX_WAIT_FC (2U)
#define TX_SENDING (3U)

void isotp_init(isotp_t *t)
{
    (void)memset(t, 0, sizeof(*t));
}

static void start_frame(can_frame_t *out, uint8_t pci)
{
    (void)memset(out, 0, sizeof(*out));
    (void)memset(out->data, DIAG_ISOTP_PADDING, CAN_MAX_DLEN);
    out->dlc = (uint8_t)CAN_MAX_DLEN;
    out->data[0] = pci;
}

/* 9.6.5.4: STmin's steps; 0xF1..0xF9 (100-900 us) send at once, reserved values count as 127 ms */
static uint16_t gap_of(uint8_t st_min)
{
    uint32_t ms = st_min;
    if ((st_min >= 0xF1U) && (st_min <= 0xF9U)) {
        ms = 0U;
    } else if (st_min > STMIN_MAX_MS) {
        ms = STMIN_MAX_MS;
    } else {
        /* milliseconds */
    }
    return (uint16_t)((ms + TICK_MS - 1U) / TICK_MS);
}

static void on_flow_control(isotp_t *t, const can_frame_t *f)
{
    const uint32_t fs = (uint32_t)f->data[0] & 0x0FU;
    if ((t->tx_state == (uint8_t)TX_WAIT_FC) && (f->dlc >= 3U)) {
        if (fs == FS_CTS) {
            t->block_size = f->data[1];
            t->block_left = f->data[1];
            t->gap_ticks = gap_of(f->data[2]);
            t->gap_left = 0U;
            t->waits = 0U;
            t->tx_state = (uint8_t)TX_SENDING;
        } else if ((fs == FS_WAIT) && (t->waits < (uint8_t)DIAG_ISOTP_MAX_WAIT)) {
            t->waits++;
            t->tx_timer = 0U;
        } else {
            t->tx_state = (uint8_t)TX_IDLE; /* overflow, too many WAITs or an invalid FS: abandoned */
        }
    }
}

static bool on_single(isotp_t *t, const can_frame_t *f)
{
    const uint32_t n = (uint32_t)f->data[0] & 0x0FU;
    const bool valid = (n >= 1U) && (n <= SF_MAX) && (n < (uint32_t)f->dlc);
    if (valid) {
        (void)memcpy(t->rx, &f->data[1], n);
        t->rx_length = (uint16_t)n;
        t->rx_have = (uint16_t)n;
        t->rx_state = (uint8_t)RX_COMPLETE;
        t->fc_pending = 0U;
    }
    return valid;
}

static void on_first(isotp_t *t, const can_frame_t *f)
{
    const uint32_t n = (((uint32_t)f->data[0] & 0x0FU) << 8U) | (uint32_t)f->data[1];
    if (f->dlc == CAN_MAX_DLEN) {
        if ((n == 0U) || (n > (uint32_t)DIAG_ISOTP_RX_BYTES)) { /* 0: the escape to a 32-bit length (9.6.3.2) */
            t->rx_state = (uint8_t)RX_IDLE;
            t->fc_pending = (uint8_t)(1U + FS_OVFLW);
        } else if (n > SF_MAX) {
            (void)memcpy(t->rx, &f->data[2], FF_BYTES);
            t->rx_length = (uint16_t)n;
            t->rx_have = (uint16_t)FF_BYTES;
            t->rx_sn = 1U;
            t->rx_timer = 0U;
            t->rx_state = (uint8_t)RX_RECEIVING;
            t->fc_pending = (uint8_t)(1U + FS_CTS);
        } else {
            /* a length a single frame carries: not a valid first frame, ignored (9.6.3.2) */
        }
    }
}

static bool on_consecutive(isotp_t *t, const can_frame_t *f)
{
    bool complete = false;
    if (t->rx_state == (uint8_t)RX_RECEIVING) {
        const uint32_t left = (uint32_t)t->rx_length - (uint32_t)t->rx_have;
        const uint32_t n = (left < CF_BYTES) ? left : CF_BYTES;
        if (((uint32_t)f->data[0] & SN_MASK) != (uint32_t)t->rx_sn) {
            t->rx_state = (uint8_t)RX_IDLE; /* N_WRONG_SN: the reception is abandoned */
        } else if ((uint32_t)f->dlc > n) {
            (void)memcpy(&t->rx[t->rx_have], &f->data[1], n);
            t->rx_have = (uint16_t)(t->rx_have + n);
            t->rx_sn = (uint8_t)((t->rx_sn + 1U) & SN_MASK);
            t->rx_timer = 0U;
            complete = t->rx_have == t->rx_length;
            t->rx_state = complete ? (uint8_t)RX_COMPLETE : (uint8_t)RX_RECEIVING;
        } else {
            /* shorter than the bytes it must carry: ignored */
        }
    }
    return complete;
}

bool isotp_receive(isotp_t *t, const can_frame_t *frame, bool functional)
{
    bool complete = false;
    if ((frame->dlc >= 1U) && (frame->dlc <= CAN_MAX_DLEN)) {
        const uint32_t pci = (uint32_t)frame->data[0] >> 4U;
        if (pci == PCI_SF) {
            complete = on_single(t, frame);
        } else if (functional) {
            /* functional addressing carries single frames only (9.2.3) */
        } else if (pci == PCI_FF) {
            on_first(t, frame);
        } else if (pci == PCI_CF) {
            complete = on_consecutive(t, frame);
        } else if (pci == PCI_FC) {
            on_flow_control(t, frame);
        } else {
            /* an unknown PCI: ignored */
        }
    }
    return complete;
}

const uint8_t *isotp_request(const isotp_t *t, uint16_t *length)
{
    *length = t->rx_length;
    return t->rx;
}

bool isotp_send(isotp_t *t, const uint8_t *data, uint16_t length)
{
    const bool fits = (length >= 1U) && (length <= (uint16_t)DIAG_ISOTP_TX_BYTES);
    t->tx_state = (uint8_t)TX_IDLE;
    if (fits) {
        (void)memcpy(t->tx, data, length);
        t->tx_length = length;
        t->tx_sent = 0U;
        t->tx_state = (uint8_t)TX_FIRST;
    }
    return fits;
}

static void next_consecutive(isotp_t *t, can_frame_t *out)
{
    const uint32_t left = (uint32_t)t->tx_length - (uint32_t)t->tx_sent;
    const uint32_t n = (left < CF_BYTES) ? left : CF_BYTES;
    start_frame(out, (uint8_t)((PCI_CF << 4U) | t->tx_sn));
    (void)memcpy(&out->data[1], &t->tx[t->tx_sent], n);
    t->tx_sent = (uint16_t)(t->tx_sent + n);
    t->tx_sn = (uint8_t)((t->tx_sn + 1U) & SN_MASK);
    t->gap_left = t->gap_ticks;
    if (t->tx_sent == t->tx_length) {
        t->tx_state = (uint8_t)TX_IDLE;
    } else if (t->block_size != 0U) {
        t->block_left--;
        if (t->block_left == 0U) {
            t->tx_state = (uint8_t)TX_WAIT_FC;
            t->tx_timer = 0U;
        }
    } else {
        /* no further flow control */
    }
}

static void first_of(isotp_t *t, can_frame_t *out)
{
    if (t->tx_length <= SF_MAX) {
        start_frame(out, (uint8_t)t->tx_length);
        (void)memcpy(&out->data[1], t->tx, t->tx_length);
        t->tx_state = (uint8_t)TX_IDLE;
    } else {
        start_frame(out, (uint8_t)((PCI_FF << 4U) | ((uint32_t)t->tx_length >> 8U)));
        out->data[1] = (uint8_t)(t->tx_length & 0xFFU);
        (void)memcpy(&out->data[2], t->tx, FF_BYTES);
        t->tx_sent = (uint16_t)FF_BYTES;
        t->tx_sn = 1U;
        t->waits = 0U;
        t->tx_timer = 0U;
        t->tx_state = (uint8_t)TX_WAIT_FC;
    }
}

bool isotp_poll(isotp_t *t, can_frame_t *out, uint32_t *burst)
{
    bool sent = true;
    if (t->fc_pending != 0U) {
        start_frame(out, (uint8_t)((PCI_FC << 4U) | (uint32_t)(t->fc_pending - 1U)));
        out->data[1] = 0U; /* block size 0: the rest at once */
        out->data[2] = 0U; /* STmin 0 */
        t->fc_pending = 0U;
    } else if (*burst >= (uint32_t)DIAG_ISOTP_BURST) {
        sent = false;
    } else if (t->tx_state == (uint8_t)TX_FIRST) {
        first_of(t, out);
    } else if ((t->tx_state == (uint8_t)TX_SENDING) && (t->gap_left == 0U)) {
        next_consecutive(t, out);
    } else {
        sent = false;
    }
    if (sent) {
        (*burst)++;
    }
    return sent;
}

void isotp_tick(isotp_t *t)
{
    if (t->rx_state == (uint8_t)RX_RECEIVING) {
        t->rx_timer++;
        if (t->rx_timer >= (uint16_t)DIAG_ISOTP_N_CR_TICKS) {
            t->rx_state = (uint8_t)RX_IDLE; /* N_Cr timeout */
        }
    }
    if (t->tx_state == (uint8_t)TX_WAIT_FC) {
        t->tx_timer++;
        if (t->tx_timer >= (uint16_t)DIAG_ISOTP_N_BS_TICKS) {
            t->tx_state = (uint8_t)TX_IDLE; /* N_Bs timeout */
        }
    }
    if (t->gap_left > 0U) {
        t->gap_left--;
    }
}
