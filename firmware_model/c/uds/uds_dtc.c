/* The UDS server's DTC services (ISO 14229-1:2020 clause 11): ClearDiagnosticInformation, ReadDTCInformation,
 * and ControlDTCSetting (clause 10.8). See uds.h. */
#include "uds_service.h"

#define SID_CLEAR (0x14U)
#define SID_READ_DTC (0x19U)
#define SID_DTC_SETTING (0x85U)
#define REPORT_NUMBER_BY_MASK (0x01U)
#define REPORT_BY_MASK (0x02U)
#define REPORT_SNAPSHOT (0x04U)
#define REPORT_EXTENDED (0x06U)
#define REPORT_SUPPORTED (0x0AU)
#define FORMAT_ISO14229_1 (0x01U) /* DTCFormatIdentifier */
#define ALL_RECORDS (0xFFU)
#define DTC_SETTING_ON (0x01U)
#define DTC_SETTING_OFF (0x02U)

uint16_t uds_clear_dtc(uds_t *u, dtc_memory_t *dtc, const uint8_t *req, uint16_t n, uint8_t *resp)
{
    uint16_t len;
    if (n != 4U) {
        len = uds_negative(resp, SID_CLEAR, NRC_WRONG_LENGTH);
    } else if (!dtc_clear(dtc, uds_get24(&req[1]))) {
        len = uds_negative(resp, SID_CLEAR, NRC_OUT_OF_RANGE);
    } else {
        u->pending_sid = (uint8_t)SID_CLEAR; /* done when the platform has stored the memory (uds_stored) */
        len = uds_negative(resp, SID_CLEAR, NRC_PENDING);
    }
    return len;
}

static uint16_t dtc_and_status(const dtc_memory_t *dtc, uint32_t i, uint8_t *p)
{
    uds_put24(p, diag_dtcs[i].number);
    p[3] = (uint8_t)(dtc->nv.record[i].status & DIAG_STATUS_AVAILABILITY);
    return 4U;
}

static uint16_t by_mask(const dtc_memory_t *dtc, uint32_t sub, uint32_t mask, uint8_t *resp)
{
    uint16_t len = 3U;
    uint32_t count = 0U;
    uint32_t i;
    resp[2] = (uint8_t)DIAG_STATUS_AVAILABILITY;
    for (i = 0U; i < DIAG_DTCS; i++) {
        const uint32_t status = dtc->nv.record[i].status;
        if ((sub == REPORT_SUPPORTED) || ((status & mask & DIAG_STATUS_AVAILABILITY) != 0U)) {
            count++;
            if (sub != REPORT_NUMBER_BY_MASK) {
                len = (uint16_t)(len + dtc_and_status(dtc, i, &resp[len]));
            }
        }
    }
    if (sub == REPORT_NUMBER_BY_MASK) {
        resp[3] = (uint8_t)FORMAT_ISO14229_1;
        uds_put16(&resp[4], count);
        len = 6U;
    }
    return len;
}

static uint16_t snapshot(const dtc_memory_t *dtc, uint32_t i, uint32_t record, uint8_t *resp)
{
    const dtc_record_t *r = &dtc->nv.record[i];
    uint16_t len = (uint16_t)(2U + dtc_and_status(dtc, i, &resp[2]));
    if ((r->stored != 0U) && ((record == DIAG_SNAPSHOT_RECORD) || (record == ALL_RECORDS))) {
        uint32_t w = 0U;
        uint32_t d;
        resp[len] = (uint8_t)DIAG_SNAPSHOT_RECORD;
        resp[len + 1U] = (uint8_t)DIAG_SNAPSHOT_DIDS;
        len = (uint16_t)(len + 2U);
        for (d = 0U; d < DIAG_DIDS; d++) {
            if (diag_dids[d].snapshot != 0U) {
                uds_put16(&resp[len], diag_dids[d].number);
                len = (uint16_t)(len + 2U + uds_encode_did(d, &r->snapshot[w], &resp[len + 2U]));
                w += diag_dids[d].count;
            }
        }
    }
    return len;
}

static uint16_t extended(const dtc_memory_t *dtc, uint32_t i, uint32_t record, uint8_t *resp)
{
    const dtc_record_t *r = &dtc->nv.record[i];
    uint16_t len = (uint16_t)(2U + dtc_and_status(dtc, i, &resp[2]));
    if ((record == DIAG_EXTENDED_OCCURRENCE) || (record == ALL_RECORDS)) {
        resp[len] = (uint8_t)DIAG_EXTENDED_OCCURRENCE;
        resp[len + 1U] = r->occurrence;
        len = (uint16_t)(len + 2U);
    }
    if ((record == DIAG_EXTENDED_AGING) || (record == ALL_RECORDS)) {
        resp[len] = (uint8_t)DIAG_EXTENDED_AGING;
        resp[len + 1U] = r->aging;
        len = (uint16_t)(len + 2U);
    }
    return len;
}

static bool record_known(uint32_t sub, uint32_t record)
{
    const bool snap = (sub == REPORT_SNAPSHOT) && (record == DIAG_SNAPSHOT_RECORD);
    const bool ext = (sub == REPORT_EXTENDED) && ((record == DIAG_EXTENDED_OCCURRENCE) ||
                                                  (record == DIAG_EXTENDED_AGING));
    return snap || ext || (record == ALL_RECORDS);
}

uint16_t uds_read_dtc(const dtc_memory_t *dtc, const uint8_t *req, uint16_t n, uint8_t *resp)
{
    const uint32_t sub = (uint32_t)req[1] & 0x7FU;
    const bool mask_sub = (sub == REPORT_NUMBER_BY_MASK) || (sub == REPORT_BY_MASK);
    const bool dtc_sub = (sub == REPORT_SNAPSHOT) || (sub == REPORT_EXTENDED);
    uint16_t len;
    if (!mask_sub && !dtc_sub && (sub != REPORT_SUPPORTED)) {
        len = uds_negative(resp, SID_READ_DTC, NRC_SUBFUNCTION_NOT_SUPPORTED);
    } else if ((mask_sub && (n != 3U)) || (dtc_sub && (n != 6U)) || ((sub == REPORT_SUPPORTED) && (n != 2U))) {
        len = uds_negative(resp, SID_READ_DTC, NRC_WRONG_LENGTH);
    } else {
        resp[0] = (uint8_t)(SID_READ_DTC + UDS_POSITIVE);
        resp[1] = (uint8_t)sub;
        if (!dtc_sub) {
            len = by_mask(dtc, sub, mask_sub ? (uint32_t)req[2] : 0U, resp);
        } else {
            const int32_t i = dtc_find(uds_get24(&req[2]));
            const uint32_t record = req[5];
            if ((i < 0) || !record_known(sub, record)) {
                len = uds_negative(resp, SID_READ_DTC, NRC_OUT_OF_RANGE);
            } else if (sub == REPORT_SNAPSHOT) {
                len = snapshot(dtc, (uint32_t)i, record, resp);
            } else {
                len = extended(dtc, (uint32_t)i, record, resp);
            }
        }
    }
    return len;
}

uint16_t uds_dtc_setting(uds_t *u, const uint8_t *req, uint16_t n, uint8_t *resp)
{
    const uint32_t sub = (uint32_t)req[1] & 0x7FU;
    uint16_t len;
    if ((sub != DTC_SETTING_ON) && (sub != DTC_SETTING_OFF)) {
        len = uds_negative(resp, SID_DTC_SETTING, NRC_SUBFUNCTION_NOT_SUPPORTED);
    } else if ((n != 2U) && (n != 5U)) {
        len = uds_negative(resp, SID_DTC_SETTING, NRC_WRONG_LENGTH);
    } else if ((n == 5U) && (uds_get24(&req[2]) != DTC_ALL_GROUPS)) {
        len = uds_negative(resp, SID_DTC_SETTING, NRC_OUT_OF_RANGE); /* the option record: all DTCs only */
    } else {
        u->dtc_setting_on = (sub == DTC_SETTING_ON) ? 1U : 0U;
        resp[0] = (uint8_t)(SID_DTC_SETTING + UDS_POSITIVE);
        resp[1] = (uint8_t)sub;
        len = 2U;
    }
    return len;
}
