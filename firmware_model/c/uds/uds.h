/* A UDS server (ISO 14229-1:2020) for the ECU's workshop tester: DiagnosticSessionControl 0x10, ECUReset 0x11,
 * ClearDiagnosticInformation 0x14, ReadDTCInformation 0x19 (01, 02, 04, 06, 0A), ReadDataByIdentifier 0x22,
 * SecurityAccess 0x27 (level 1), WriteDataByIdentifier 0x2E, TesterPresent 0x3E, ControlDTCSetting 0x85.
 * It knows the DTC memory (dtc.h) and the data identifiers' table (diag_tables.h); the values of the data
 * identifiers, the standstill condition and the writes come from the application (uds_app_* below, which the
 * ECU defines: ecu_uds.c). docs/design/diagnostics.md gives every service's checks and their NRCs in order. */
#ifndef UDS_H
#define UDS_H

#include <stdbool.h>
#include <stdint.h>

#include "diag_tables.h"
#include "dtc.h"

struct ecu_s; /* the application, opaque here (ecu.h) */

#define UDS_DEFAULT_SESSION (0x01U)
#define UDS_EXTENDED_SESSION (0x03U)

typedef struct {
    uint32_t seed;
    uint32_t seed_state;   /* xorshift32 */
    uint16_t s3_ticks;     /* steps since the last request (a non-default session ends at DIAG_S3_TICKS) */
    uint16_t delay_ticks;  /* SecurityAccess's lockout delay left */
    uint8_t session;
    uint8_t unlocked;
    uint8_t seed_sent;     /* a seed given, its key awaited */
    uint8_t attempts;      /* wrong keys since the last good one or the last lockout */
    uint8_t dtc_setting_on;
    uint8_t pending_sid;   /* a request answered 0x78, its final answer once the DTC memory is stored */
    uint8_t reset_requested; /* ECUReset answered: the ECU resets at its next step */
    uint8_t reserved;
} uds_t;

void uds_init(uds_t *u, uint32_t seed_start);
/* One whole request (functional: it came on the functional ID); the response into resp, at most
 * DIAG_ISOTP_TX_BYTES; returns its length (0: no response). */
uint16_t uds_request(uds_t *u, struct ecu_s *app, dtc_memory_t *dtc, const uint8_t *req, uint16_t length,
                     bool functional, uint8_t *resp);
/* Each 10 ms step: the S3 and lockout timers */
void uds_tick(uds_t *u);
/* The platform has stored the DTC memory: the final answer of a request left pending on it (its length, or 0) */
uint16_t uds_stored(uds_t *u, uint8_t *resp);

/* The application's side (ecu_uds.c) */
bool uds_app_standstill(const struct ecu_s *app);
/* The words of numeric data identifier diag_dids[index] (diag_dids[index].count of them) */
void uds_app_did_words(const struct ecu_s *app, uint32_t index, int32_t *words);
/* Write numeric data identifier diag_dids[index] (its words decoded); returns 0 or the NRC refusing it */
uint8_t uds_app_write_did(struct ecu_s *app, uint32_t index, const int32_t *words);

#endif /* UDS_H */
