/* The UDS server: dispatch, sessions, security, data identifiers, reset, tester present. See uds.h; clause
 * numbers are ISO 14229-1:2020's, the order of each service's checks its figure's (general: 7.5, Figure 5). */
#include "uds_service.h"

#include <string.h>

#include "seed_key.h"

#define SID_SESSION (0x10U)
#define SID_RESET (0x11U)
#define SID_CLEAR (0x14U)
#define SID_READ_DTC (0x19U)
#define SID_READ_DID (0x22U)
#define SID_SECURITY (0x27U)
#define SID_WRITE_DID (0x2EU)
#define SID_TESTER_PRESENT (0x3EU)
#define SID_DTC_SETTING (0x85U)
#define SUPPRESS_BIT (0x80U) /* suppressPosRspMsgIndicationBit of a sub-function */
#define HARD_RESET (0x01U)
#define REQUEST_SEED (0x01U)
#define SEND_KEY (0x02U)
#define KEY_BYTES (4U)

uint16_t uds_negative(uint8_t *resp, uint8_t sid, uint8_t nrc)
{
    resp[0] = (uint8_t)UDS_NEGATIVE;
    resp[1] = sid;
    resp[2] = nrc;
    return 3U;
}

void uds_put16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 8U);
    p[1] = (uint8_t)v;
}

void uds_put24(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 16U);
    uds_put16(&p[1], v);
}

static void put_be32(uint8_t *p, uint32_t v)
{
    uds_put16(p, v >> 16U);
    uds_put16(&p[2], v);
}

uint32_t uds_get24(const uint8_t *p)
{
    return ((uint32_t)p[0] << 16U) | ((uint32_t)p[1] << 8U) | (uint32_t)p[2];
}

static uint32_t get_be32(const uint8_t *p)
{
    return (uds_get24(p) << 8U) | (uint32_t)p[3];
}

void uds_init(uds_t *u, uint32_t seed_start)
{
    (void)memset(u, 0, sizeof(*u));
    u->session = (uint8_t)UDS_DEFAULT_SESSION;
    u->dtc_setting_on = 1U;
    u->seed_state = (seed_start == 0U) ? 0x9E3779B9U : seed_start;
}

/* a session change locks the server again (10.2); back in the default session DTC setting is on (10.8) */
static void enter_session(uds_t *u, uint8_t session)
{
    u->session = session;
    u->unlocked = 0U;
    u->seed_sent = 0U;
    if (session == (uint8_t)UDS_DEFAULT_SESSION) {
        u->dtc_setting_on = 1U;
    }
}

uint16_t uds_encode_did(uint32_t index, const int32_t *words, uint8_t *out)
{
    const diag_did_t *d = &diag_dids[index];
    uint16_t len = 0U;
    uint32_t k;
    for (k = 0U; k < d->count; k++) {
        if (d->kind == (uint8_t)DIAG_ASCII) {
            out[len] = (uint8_t)d->text[k];
            len++;
        } else if (d->kind == (uint8_t)DIAG_I32) {
            put_be32(&out[len], (uint32_t)words[k]);
            len = (uint16_t)(len + 4U);
        } else {
            out[len] = (uint8_t)words[k];
            len++;
        }
    }
    return len;
}

static int32_t did_index(uint32_t number)
{
    int32_t found = -1;
    uint32_t i;
    for (i = 0U; (found < 0) && (i < DIAG_DIDS); i++) {
        if (diag_dids[i].number == number) {
            found = (int32_t)i;
        }
    }
    return found;
}

static uint16_t session_control(uds_t *u, const uint8_t *req, uint16_t n, uint8_t *resp)
{
    const uint8_t sub = (uint8_t)(req[1] & 0x7FU);
    uint16_t len;
    if ((sub != (uint8_t)UDS_DEFAULT_SESSION) && (sub != (uint8_t)UDS_EXTENDED_SESSION)) {
        len = uds_negative(resp, SID_SESSION, NRC_SUBFUNCTION_NOT_SUPPORTED);
    } else if (n != 2U) {
        len = uds_negative(resp, SID_SESSION, NRC_WRONG_LENGTH);
    } else {
        enter_session(u, sub);
        resp[0] = (uint8_t)(SID_SESSION + UDS_POSITIVE);
        resp[1] = sub;
        uds_put16(&resp[2], DIAG_P2_SERVER_MS);           /* sessionParameterRecord (10.2.3, Table 29) */
        uds_put16(&resp[4], DIAG_P2_STAR_SERVER_MS / 10U); /* P2*server_max in 10 ms */
        len = 6U;
    }
    return len;
}

static uint16_t ecu_reset(uds_t *u, const struct ecu_s *app, const uint8_t *req, uint16_t n, uint8_t *resp)
{
    uint16_t len;
    if (((uint32_t)req[1] & 0x7FU) != HARD_RESET) {
        len = uds_negative(resp, SID_RESET, NRC_SUBFUNCTION_NOT_SUPPORTED);
    } else if (u->session != (uint8_t)UDS_EXTENDED_SESSION) {
        len = uds_negative(resp, SID_RESET, NRC_SUBFUNCTION_NOT_IN_SESSION);
    } else if (n != 2U) {
        len = uds_negative(resp, SID_RESET, NRC_WRONG_LENGTH);
    } else if (!uds_app_standstill(app)) {
        len = uds_negative(resp, SID_RESET, NRC_CONDITIONS_NOT_CORRECT);
    } else {
        u->reset_requested = 1U; /* after the answer has left: at the ECU's next step */
        resp[0] = (uint8_t)(SID_RESET + UDS_POSITIVE);
        resp[1] = (uint8_t)HARD_RESET;
        len = 2U;
    }
    return len;
}

static uint16_t send_key(uds_t *u, const uint8_t *req, uint8_t *resp)
{
    uint16_t len;
    if (u->seed_sent == 0U) {
        len = uds_negative(resp, SID_SECURITY, NRC_SEQUENCE_ERROR);
    } else if (get_be32(&req[2]) == seed_key_key(u->seed, DIAG_SECURITY_SECRET)) {
        u->seed_sent = 0U;
        u->unlocked = 1U;
        u->attempts = 0U;
        resp[0] = (uint8_t)(SID_SECURITY + UDS_POSITIVE);
        resp[1] = (uint8_t)SEND_KEY;
        len = 2U;
    } else {
        u->seed_sent = 0U;
        u->attempts++;
        if (u->attempts >= (uint8_t)DIAG_SECURITY_ATTEMPTS) {
            u->attempts = 0U;
            u->delay_ticks = (uint16_t)DIAG_SECURITY_DELAY_TICKS;
            len = uds_negative(resp, SID_SECURITY, NRC_EXCEEDED_ATTEMPTS);
        } else {
            len = uds_negative(resp, SID_SECURITY, NRC_INVALID_KEY);
        }
    }
    return len;
}

static uint16_t security_access(uds_t *u, const uint8_t *req, uint16_t n, uint8_t *resp)
{
    const uint32_t sub = (uint32_t)req[1] & 0x7FU;
    uint16_t len;
    if ((sub != REQUEST_SEED) && (sub != SEND_KEY)) {
        len = uds_negative(resp, SID_SECURITY, NRC_SUBFUNCTION_NOT_SUPPORTED);
    } else if (n != ((sub == REQUEST_SEED) ? 2U : (2U + KEY_BYTES))) {
        len = uds_negative(resp, SID_SECURITY, NRC_WRONG_LENGTH);
    } else if (sub == SEND_KEY) {
        len = send_key(u, req, resp);
    } else if (u->delay_ticks != 0U) {
        len = uds_negative(resp, SID_SECURITY, NRC_DELAY_NOT_EXPIRED);
    } else {
        u->seed = 0U; /* unlocked already: the seed is zero (10.4.1) */
        if (u->unlocked == 0U) {
            u->seed = seed_key_next(&u->seed_state);
            u->seed_sent = 1U;
        }
        resp[0] = (uint8_t)(SID_SECURITY + UDS_POSITIVE);
        resp[1] = (uint8_t)REQUEST_SEED;
        put_be32(&resp[2], u->seed);
        len = 6U;
    }
    return len;
}

static uint16_t read_did(const struct ecu_s *app, const uint8_t *req, uint16_t n, uint8_t *resp)
{
    uint16_t len = 1U;
    bool any = false;
    bool too_long = false;
    uint32_t k;
    resp[0] = (uint8_t)(SID_READ_DID + UDS_POSITIVE);
    for (k = 1U; (n >= 3U) && ((n % 2U) == 1U) && (k < n) && !too_long; k += 2U) {
        const int32_t i = did_index(((uint32_t)req[k] << 8U) | (uint32_t)req[k + 1U]);
        if (i >= 0) { /* a DID not supported is left out; none supported: NRC 0x31 (10.2.2) */
            if (((uint32_t)len + 2U + diag_dids[i].size) > (uint32_t)DIAG_ISOTP_TX_BYTES) {
                too_long = true;
            } else {
                int32_t words[DIAG_DID_MAX_WORDS];
                if (diag_dids[i].kind != (uint8_t)DIAG_ASCII) {
                    uds_app_did_words(app, (uint32_t)i, words);
                }
                resp[len] = req[k];
                resp[len + 1U] = req[k + 1U];
                len = (uint16_t)(len + 2U + uds_encode_did((uint32_t)i, words, &resp[len + 2U]));
                any = true;
            }
        }
    }
    if ((n < 3U) || ((n % 2U) == 0U)) {
        len = uds_negative(resp, SID_READ_DID, NRC_WRONG_LENGTH);
    } else if (too_long) {
        len = uds_negative(resp, SID_READ_DID, NRC_RESPONSE_TOO_LONG);
    } else if (!any) {
        len = uds_negative(resp, SID_READ_DID, NRC_OUT_OF_RANGE);
    } else {
        /* the positive response */
    }
    return len;
}

/* a writable DID's value: u8 words (firmware_model/render_diag.py refuses a writable DID of another kind) */
static void decode_words(uint32_t index, const uint8_t *data, int32_t *words)
{
    uint32_t k;
    for (k = 0U; k < diag_dids[index].count; k++) {
        words[k] = (int32_t)data[k];
    }
}

static uint16_t write_did(const uds_t *u, struct ecu_s *app, const uint8_t *req, uint16_t n, uint8_t *resp)
{
    const int32_t i = (n >= 4U) ? did_index(((uint32_t)req[1] << 8U) | (uint32_t)req[2]) : -1;
    uint16_t len;
    if (n < 4U) {
        len = uds_negative(resp, SID_WRITE_DID, NRC_WRONG_LENGTH);
    } else if ((i < 0) || (diag_dids[i].writable == 0U)) {
        len = uds_negative(resp, SID_WRITE_DID, NRC_OUT_OF_RANGE);
    } else if (u->unlocked == 0U) {
        len = uds_negative(resp, SID_WRITE_DID, NRC_SECURITY_DENIED);
    } else if ((uint32_t)n != (3U + (uint32_t)diag_dids[i].size)) {
        len = uds_negative(resp, SID_WRITE_DID, NRC_WRONG_LENGTH);
    } else if (!uds_app_standstill(app)) {
        len = uds_negative(resp, SID_WRITE_DID, NRC_CONDITIONS_NOT_CORRECT);
    } else {
        int32_t words[DIAG_DID_MAX_WORDS];
        uint8_t nrc;
        decode_words((uint32_t)i, &req[3], words);
        nrc = uds_app_write_did(app, (uint32_t)i, words);
        if (nrc != 0U) {
            len = uds_negative(resp, SID_WRITE_DID, nrc);
        } else {
            resp[0] = (uint8_t)(SID_WRITE_DID + UDS_POSITIVE);
            resp[1] = req[1];
            resp[2] = req[2];
            len = 3U;
        }
    }
    return len;
}

static uint16_t tester_present(const uint8_t *req, uint16_t n, uint8_t *resp)
{
    uint16_t len;
    if (((uint32_t)req[1] & 0x7FU) != 0U) {
        len = uds_negative(resp, SID_TESTER_PRESENT, NRC_SUBFUNCTION_NOT_SUPPORTED);
    } else if (n != 2U) {
        len = uds_negative(resp, SID_TESTER_PRESENT, NRC_WRONG_LENGTH);
    } else {
        resp[0] = (uint8_t)(SID_TESTER_PRESENT + UDS_POSITIVE);
        resp[1] = 0U;
        len = 2U;
    }
    return len;
}

static bool has_subfunction(uint32_t sid)
{
    return (sid == SID_SESSION) || (sid == SID_RESET) || (sid == SID_READ_DTC) || (sid == SID_SECURITY) ||
           (sid == SID_TESTER_PRESENT) || (sid == SID_DTC_SETTING);
}

static bool extended_only(uint32_t sid)
{
    return (sid == SID_SECURITY) || (sid == SID_WRITE_DID) || (sid == SID_DTC_SETTING);
}

static uint16_t answer(uds_t *u, struct ecu_s *app, dtc_memory_t *dtc, const uint8_t *req, uint16_t n,
                       uint8_t *resp)
{
    const uint32_t sid = req[0];
    uint16_t len;
    if (sid == SID_SESSION) {
        len = session_control(u, req, n, resp);
    } else if (sid == SID_RESET) {
        len = ecu_reset(u, app, req, n, resp);
    } else if (sid == SID_CLEAR) {
        len = uds_clear_dtc(u, dtc, req, n, resp);
    } else if (sid == SID_READ_DTC) {
        len = uds_read_dtc(dtc, req, n, resp);
    } else if (sid == SID_READ_DID) {
        len = read_did(app, req, n, resp);
    } else if (sid == SID_SECURITY) {
        len = security_access(u, req, n, resp);
    } else if (sid == SID_WRITE_DID) {
        len = write_did(u, app, req, n, resp);
    } else if (sid == SID_TESTER_PRESENT) {
        len = tester_present(req, n, resp);
    } else {
        len = uds_dtc_setting(u, req, n, resp);
    }
    return len;
}

static bool known(uint32_t sid)
{
    return has_subfunction(sid) || (sid == SID_CLEAR) || (sid == SID_READ_DID) || (sid == SID_WRITE_DID);
}

/* 7.5 Table 6: a functionally addressed request gets none of these negative responses */
static bool quiet_when_functional(uint32_t nrc)
{
    return (nrc == NRC_SERVICE_NOT_SUPPORTED) || (nrc == NRC_SUBFUNCTION_NOT_SUPPORTED) ||
           (nrc == NRC_OUT_OF_RANGE) || (nrc == NRC_SUBFUNCTION_NOT_IN_SESSION) ||
           (nrc == NRC_SERVICE_NOT_IN_SESSION);
}

uint16_t uds_request(uds_t *u, struct ecu_s *app, dtc_memory_t *dtc, const uint8_t *req, uint16_t length,
                     bool functional, uint8_t *resp)
{
    const uint8_t sid = req[0];
    uint16_t len;
    u->s3_ticks = 0U;
    if (!known(sid)) {
        len = uds_negative(resp, sid, NRC_SERVICE_NOT_SUPPORTED);
    } else if (extended_only(sid) && (u->session != (uint8_t)UDS_EXTENDED_SESSION)) {
        len = uds_negative(resp, sid, NRC_SERVICE_NOT_IN_SESSION);
    } else if (has_subfunction(sid) && (length < 2U)) {
        len = uds_negative(resp, sid, NRC_WRONG_LENGTH);
    } else if (u->pending_sid != 0U) {
        len = uds_negative(resp, sid, NRC_BUSY_REPEAT);
    } else {
        len = answer(u, app, dtc, req, length, resp);
    }
    if (resp[0] == (uint8_t)UDS_NEGATIVE) {
        if (functional && quiet_when_functional(resp[2])) {
            len = 0U;
        }
    } else if (has_subfunction(sid) && ((req[1] & SUPPRESS_BIT) != 0U)) {
        len = 0U; /* suppressPosRspMsgIndicationBit (7.5): the positive response is not sent */
    } else {
        /* the positive response */
    }
    return len;
}

uint16_t uds_stored(uds_t *u, uint8_t *resp)
{
    uint16_t len = 0U;
    if (u->pending_sid != 0U) { /* ClearDiagnosticInformation: the memory has been stored since */
        resp[0] = (uint8_t)(u->pending_sid + UDS_POSITIVE);
        u->pending_sid = 0U;
        len = 1U;
    }
    return len;
}

void uds_tick(uds_t *u)
{
    if (u->delay_ticks != 0U) {
        u->delay_ticks--;
    }
    if (u->session != (uint8_t)UDS_DEFAULT_SESSION) {
        u->s3_ticks++;
        if (u->s3_ticks >= (uint16_t)DIAG_S3_TICKS) {
            enter_session(u, (uint8_t)UDS_DEFAULT_SESSION); /* S3server expired */
        }
    }
}
