/* The UDS server's services, inside the server (uds.c dispatches, uds_dtc.c holds the DTC services). Each takes
 * the whole request and writes its response, positive or negative, returning the response's length. */
#ifndef UDS_SERVICE_H
#define UDS_SERVICE_H

#include "uds.h"

#define UDS_NEGATIVE (0x7FU)
#define UDS_POSITIVE (0x40U) /* added to the SID */
#define NRC_SERVICE_NOT_SUPPORTED (0x11U)
#define NRC_SUBFUNCTION_NOT_SUPPORTED (0x12U)
#define NRC_WRONG_LENGTH (0x13U) /* incorrectMessageLengthOrInvalidFormat */
#define NRC_RESPONSE_TOO_LONG (0x14U)
#define NRC_BUSY_REPEAT (0x21U)
#define NRC_CONDITIONS_NOT_CORRECT (0x22U)
#define NRC_SEQUENCE_ERROR (0x24U)
#define NRC_OUT_OF_RANGE (0x31U)
#define NRC_SECURITY_DENIED (0x33U)
#define NRC_INVALID_KEY (0x35U)
#define NRC_EXCEEDED_ATTEMPTS (0x36U)
#define NRC_DELAY_NOT_EXPIRED (0x37U)
#define NRC_PENDING (0x78U)
#define NRC_SUBFUNCTION_NOT_IN_SESSION (0x7EU)
#define NRC_SERVICE_NOT_IN_SESSION (0x7FU)

uint16_t uds_negative(uint8_t *resp, uint8_t sid, uint8_t nrc);
void uds_put16(uint8_t *p, uint32_t v);
void uds_put24(uint8_t *p, uint32_t v);
uint32_t uds_get24(const uint8_t *p);

uint16_t uds_clear_dtc(uds_t *u, dtc_memory_t *dtc, const uint8_t *req, uint16_t n, uint8_t *resp); /* 0x14 */
uint16_t uds_read_dtc(const dtc_memory_t *dtc, const uint8_t *req, uint16_t n, uint8_t *resp);         /* 0x19 */
uint16_t uds_dtc_setting(uds_t *u, const uint8_t *req, uint16_t n, uint8_t *resp);                     /* 0x85 */
/* the bytes of a data identifier's value from its words (ascii DIDs: its text) */
uint16_t uds_encode_did(uint32_t index, const int32_t *words, uint8_t *out);

#endif /* UDS_SERVICE_H */
