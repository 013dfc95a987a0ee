/* AUTOSAR E2E Profile 1 style protection for the shuttle-hil VCU.
 * Mirrors firmware_model/e2e.py bit for bit (tested from Python).
 * Byte 0: CRC-8 SAE J1850; byte 1 bits 0..3: alive counter 0..14. */
#ifndef E2E_P01_H
#define E2E_P01_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define E2E_P01_COUNTER_MODULO (15U)
#define E2E_P01_MAX_DELTA_COUNTER (2U)
#define E2E_P01_HEADER_BYTES (2U) /* CRC, counter: a shorter frame is checked as WRONG_CRC, protected not at all */

typedef enum {
    E2E_P01_OK = 0,
    E2E_P01_INITIAL = 1,
    E2E_P01_REPEATED = 2,
    E2E_P01_WRONG_SEQUENCE = 3,
    E2E_P01_WRONG_CRC = 4
} e2e_p01_status_t;

typedef struct {
    uint16_t data_id;
    uint8_t max_delta;
    uint8_t last_counter;
    bool has_last;
} e2e_p01_receiver_t;

/* Crc_CalculateCRC8: init 0xFF, final XOR 0xFF, chainable with first_call = false. */
uint8_t e2e_crc8(const uint8_t *data, size_t length, uint8_t start, bool first_call);
uint8_t e2e_p01_crc(const uint8_t *frame, size_t dlc, uint16_t data_id);
void e2e_p01_protect(uint8_t *frame, size_t dlc, uint16_t data_id, uint8_t counter);
void e2e_p01_receiver_init(e2e_p01_receiver_t *rx, uint16_t data_id, uint8_t max_delta);
e2e_p01_status_t e2e_p01_check(e2e_p01_receiver_t *rx, const uint8_t *frame, size_t dlc);
uint8_t e2e_p01_next_counter(uint8_t counter);

#endif /* E2E_P01_H */
