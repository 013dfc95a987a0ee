/* The ECU's diagnostic port: ISO-TP (uds/isotp.c) on the DBC's DIAG_REQUEST / DIAG_FUNCTIONAL / DIAG_RESPONSE,
 * the UDS server (uds/uds.c) on top, the DTC memory (uds/dtc.c) fed by the fault word every step, and the
 * application's side of the server: the data identifiers' values, standstill, the strategy write. */
#include "ecu.h"
#include "shuttle_wire.h"

#define UDS_SEED_START (0x2F6B3A91U)

bool uds_app_standstill(const ecu_t *ecu)
{
    bool still = true;
    uint32_t w;
    for (w = 0U; w < (uint32_t)VCU_WHEELS; w++) {
        const int32_t speed = ecu->inputs.inv_speed[w];
        still = still && (speed < DIAG_STANDSTILL_SPEED_RAW) && (speed > -DIAG_STANDSTILL_SPEED_RAW);
    }
    return still;
}

void uds_app_did_words(const ecu_t *ecu, uint32_t index, int32_t *words)
{
    const vcu_inputs_t *s = &ecu->inputs; /* the mailbox: the values last received */
    uint32_t w;
    if (index == DIAG_DID_CYCLE_TIME) {
        words[0] = (int32_t)ecu->dtc.cycle_steps;
    } else if (index == DIAG_DID_WHEEL_SPEEDS) {
        for (w = 0U; w < (uint32_t)VCU_WHEELS; w++) {
            words[w] = s->inv_speed[w];
        }
    } else if (index == DIAG_DID_SOC) {
        words[0] = s->bms_soc;
    } else if (index == DIAG_DID_VDC) {
        words[0] = ecu->out.vdc_used;
    } else if (index == DIAG_DID_DRIVER_DEMAND) {
        words[0] = s->drv_torque;
    } else if (index == DIAG_DID_VCU_MODE) {
        words[0] = ecu->out.vcu_mode;
    } else {
        words[0] = ecu->vcu.strategy; /* DIAG_DID_STRATEGY */
    }
}

uint8_t uds_app_write_did(ecu_t *ecu, uint32_t index, const int32_t *words)
{
    uint8_t nrc = 0x31U; /* requestOutOfRange: not a strategy */
    (void)index;         /* the strategy, the one writable DID */
    if (vcu_strategy_known(words[0])) {
        ecu->vcu.strategy = words[0];
        nrc = 0U;
    }
    return nrc;
}

void ecu_diag_init(ecu_t *ecu)
{
    isotp_init(&ecu->isotp);
    uds_init(&ecu->uds, UDS_SEED_START ^ ecu->counts.steps);
    ecu->diag_burst = 0U;
}

void ecu_diag_frame(ecu_t *ecu, const can_frame_t *frame, bool functional)
{
    ecu->diag_burst = 0U;
    if (isotp_receive(&ecu->isotp, frame, functional)) {
        uint8_t resp[DIAG_ISOTP_TX_BYTES];
        uint16_t n;
        const uint8_t *req = isotp_request(&ecu->isotp, &n);
        const uint16_t len = uds_request(&ecu->uds, ecu, &ecu->dtc, req, n, functional, resp);
        if (len > 0U) {
            (void)isotp_send(&ecu->isotp, resp, len); /* a response still going out is abandoned for it */
        }
    }
}

void ecu_nv_stored(ecu_t *ecu)
{
    uint8_t resp[DIAG_ISOTP_TX_BYTES];
    const uint16_t len = uds_stored(&ecu->uds, resp);
    if (len > 0U) {
        (void)isotp_send(&ecu->isotp, resp, len);
        ecu->diag_burst = 0U;
    }
}

bool ecu_diag_poll(ecu_t *ecu, can_frame_t *out)
{
    const bool any = isotp_poll(&ecu->isotp, out, &ecu->diag_burst);
    if (any) {
        out->id = SHUTTLE_WIRE_DIAG_RESPONSE_FRAME_ID;
    }
    return any;
}

uint32_t ecu_diag_step(ecu_t *ecu, can_frame_t *out)
{
    int32_t conditions[DTC_SNAPSHOT_WORDS - 1U];
    uint32_t n = 0U;
    uint32_t d;
    uint32_t w = 0U;
    for (d = DIAG_DID_CYCLE_TIME + 1U; d <= DIAG_DID_VCU_MODE; d++) { /* the snapshot's DIDs after the time */
        uds_app_did_words(ecu, d, &conditions[w]);
        w += diag_dids[d].count;
    }
    dtc_step(&ecu->dtc, ecu->out.fault_flags, conditions, ecu->uds.dtc_setting_on != 0U);
    uds_tick(&ecu->uds);
    isotp_tick(&ecu->isotp);
    ecu->diag_burst = 0U;
    while (ecu_diag_poll(ecu, &out[n])) {
        n++;
    }
    return n;
}
