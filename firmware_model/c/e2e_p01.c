/* AUTOSAR E2E Profile 1 style protection; see e2e_p01.h. */
#include "e2e_p01.h"

#include "e2e_crc8_table.h" /* generated: E2E_CRC8_TABLE, the initialiser of the 256-entry table */

#define CRC8_INIT (0xFFU)
#define CRC8_XOR (0xFFU)

uint8_t e2e_crc8(const uint8_t *data, size_t length, uint8_t start, bool first_call)
{
    static const uint8_t table[256] = E2E_CRC8_TABLE;
    uint8_t crc = first_call ? (uint8_t)CRC8_INIT : (uint8_t)(start ^ CRC8_XOR);
    size_t i;
    for (i = 0U; i < length; i++) {
        crc = table[(uint8_t)(crc ^ data[i])];
    }
    return (uint8_t)(crc ^ CRC8_XOR);
}

uint8_t e2e_p01_crc(const uint8_t *frame, size_t dlc, uint16_t data_id)
{
    const uint8_t id_low = (uint8_t)(data_id & 0xFFU);
    const uint8_t id_high = (uint8_t)(data_id >> 8U);
    uint8_t crc = e2e_crc8(&id_low, 1U, (uint8_t)CRC8_INIT, false);
    crc = e2e_crc8(&id_high, 1U, crc, false);
    if (dlc > 1U) { /* the bytes after the CRC; a frame of 0 or 1 byte has none */
        crc = e2e_crc8(&frame[1], dlc - 1U, crc, false);
    }
    return (uint8_t)(crc ^ CRC8_XOR);
}

void e2e_p01_protect(uint8_t *frame, size_t dlc, uint16_t data_id, uint8_t counter)
{
    if (dlc >= E2E_P01_HEADER_BYTES) {
        frame[1] = (uint8_t)((frame[1] & 0xF0U) | (counter & 0x0FU));
        frame[0] = e2e_p01_crc(frame, dlc, data_id);
    }
}

void e2e_p01_receiver_init(e2e_p01_receiver_t *rx, uint16_t data_id, uint8_t max_delta)
{
    rx->data_id = data_id;
    rx->max_delta = max_delta;
    rx->last_counter = 0U;
    rx->has_last = false;
}

e2e_p01_status_t e2e_p01_check(e2e_p01_receiver_t *rx, const uint8_t *frame, size_t dlc)
{
    e2e_p01_status_t status;
    if (dlc < E2E_P01_HEADER_BYTES) { /* no room for the CRC and the counter: nothing can be verified */
        status = E2E_P01_WRONG_CRC;
    } else if (frame[0] != e2e_p01_crc(frame, dlc, rx->data_id)) {
        status = E2E_P01_WRONG_CRC;
    } else {
        const uint8_t counter = (uint8_t)(frame[1] & 0x0FU);
        if (counter >= E2E_P01_COUNTER_MODULO) {
            status = E2E_P01_WRONG_SEQUENCE;
        } else if (!rx->has_last) {
            rx->last_counter = counter;
            rx->has_last = true;
            status = E2E_P01_INITIAL;
        } else {
            /* (counter - last) mod 15 without a negative intermediate */
            const uint8_t delta =
                (uint8_t)((counter + E2E_P01_COUNTER_MODULO - rx->last_counter) % E2E_P01_COUNTER_MODULO);
            if (delta == 0U) {
                status = E2E_P01_REPEATED;
            } else {
                rx->last_counter = counter; /* resynchronise on a jump; the jumped frame is still rejected */
                status = (delta <= rx->max_delta) ? E2E_P01_OK : E2E_P01_WRONG_SEQUENCE;
            }
        }
    }
    return status;
}

uint8_t e2e_p01_next_counter(uint8_t counter)
{
    return (uint8_t)((counter + 1U) % E2E_P01_COUNTER_MODULO);
}
