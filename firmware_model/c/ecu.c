/* The ECU application; see ecu.h.  Integer only; no heap, no library call but memset. */
#include "ecu.h"

#include <stddef.h>
#include <string.h>

#include "shuttle_wire.h"
#include "vcu_config.h"

#define INV_FIRST_ID (SHUTTLE_WIRE_INV_FL_STATUS_FRAME_ID)
#define INV_LAST_ID (SHUTTLE_WIRE_INV_RR_STATUS_FRAME_ID)
#define CMD_FIRST_ID (SHUTTLE_WIRE_VCU_TRQ_CMD_FL_FRAME_ID)
#define STATUS_SIGNALS (3U + (uint32_t)VCU_N_FAULT_FLAGS + 1U) /* VCU_STATUS after CRC and counter */

static void reject(ecu_t *ecu, ecu_rejection_t why, int32_t rx_error)
{
    ecu->counts.rejected[why]++;
    ecu->inputs.rx_errors |= rx_error;
}

static int32_t fresh_bit(int32_t message)
{
    const uint32_t bit = 1U << (uint32_t)message;
    return (int32_t)bit;
}

/* rx_map.Mailbox.put: the raw signals of an accepted frame into the coming step's inputs. */
static void file(vcu_inputs_t *in, uint32_t frame_id, const int64_t *raw)
{
    if ((frame_id >= INV_FIRST_ID) && (frame_id <= INV_LAST_ID)) {
        const uint32_t w = frame_id - INV_FIRST_ID;
        in->inv_state[w] = (int32_t)raw[2];
        in->inv_derate[w] = (int32_t)raw[3];
        in->inv_speed[w] = (int32_t)raw[4];
        in->inv_torque[w] = (int32_t)raw[5];
        in->inv_current[w] = (int32_t)raw[6];
        in->rx_fresh |= fresh_bit(VCU_RX_INV0 + (int32_t)w);
    } else if (frame_id == SHUTTLE_WIRE_DRIVER_DEMAND_FRAME_ID) {
        in->drv_mode = (int32_t)raw[2];
        in->drv_ready = (int32_t)raw[3];
        in->drv_torque = (int32_t)raw[4];
        in->drv_brake = (int32_t)raw[5];
        in->rx_fresh |= fresh_bit(VCU_RX_DRIVER);
    } else if (frame_id == SHUTTLE_WIRE_BMS_STATUS_FRAME_ID) {
        in->bms_faults = (int32_t)(raw[2] + (raw[3] * 2) + (raw[4] * 4) + (raw[5] * 8)); /* one bit each */
        in->bms_voltage = (int32_t)raw[6];
        in->bms_current = (int32_t)raw[7];
        in->bms_soc = (int32_t)raw[8];
        in->rx_fresh |= fresh_bit(VCU_RX_BMS);
    } else if (frame_id == SHUTTLE_WIRE_BMS_LIMITS_FRAME_ID) {
        in->lim_discharge_power = (int32_t)raw[2];
        in->lim_charge_power = (int32_t)raw[3];
        in->lim_discharge_current = (int32_t)raw[4];
        in->lim_charge_current = (int32_t)raw[5];
        in->rx_fresh |= fresh_bit(VCU_RX_LIMITS);
    } else {
        /* HIL_TICK and the VCU's own messages: accepted, nothing to file */
    }
}

/* power on, or an ECUReset: everything but the counts and the DTC memory */
static bool start(ecu_t *ecu)
{
    uint32_t i;
    const bool known = vcu_init(&ecu->vcu, ecu->boot_strategy);
    (void)memset(&ecu->inputs, 0, sizeof(ecu->inputs));
    (void)memset(&ecu->out, 0, sizeof(ecu->out));
    (void)memset(ecu->tx_counter, 0, sizeof(ecu->tx_counter));
    ecu_xcp_init(ecu);
    for (i = 0U; i < WIRE_MESSAGES; i++) {
        e2e_p01_receiver_init(&ecu->rx[i], wire_messages[i].data_id, (uint8_t)E2E_P01_MAX_DELTA_COUNTER);
    }
    ecu_diag_init(ecu);
    return known;
}

bool ecu_init(ecu_t *ecu, int32_t strategy)
{
    (void)memset(ecu, 0, sizeof(*ecu));
    ecu->boot_strategy = strategy;
    dtc_init(&ecu->dtc);
    return start(ecu);
}

bool ecu_restore_nv(ecu_t *ecu, const uint8_t *image, uint32_t size)
{
    return dtc_restore(&ecu->dtc, image, size);
}

const uint8_t *ecu_nv_image(ecu_t *ecu, uint32_t *size)
{
    const uint8_t *image = NULL;
    *size = 0U;
    if (ecu->dtc.dirty != 0U) {
        image = dtc_image(&ecu->dtc, size);
        ecu->dtc.dirty = 0U;
    }
    return image;
}

const uint8_t *ecu_dtc_image(ecu_t *ecu, uint32_t *size)
{
    return dtc_image(&ecu->dtc, size);
}

bool ecu_set_bus(ecu_t *ecu, uint32_t bus, const uint8_t *keys, uint32_t length)
{
    bool ok = false;
    if (bus == (uint32_t)ECU_BUS_FD) {
        ecu->bus = ECU_BUS_FD;
        ok = true;
    } else if ((bus == (uint32_t)ECU_BUS_FD_SECOC) && (keys != NULL) &&
               (length == (WIRE_SECOC_SENDERS * SECOC_KEY_BYTES))) {
        uint32_t i;
        for (i = 0U; i < WIRE_SECOC_SENDERS; i++) {
            cmac_init(&ecu->secoc_keys[i], &keys[i * SECOC_KEY_BYTES]);
        }
        ecu->bus = ECU_BUS_FD_SECOC;
        ok = true;
    } else {
        /* ECU_BUS_CLASSICAL is the state ecu_init leaves; anything else is refused */
    }
    return ok;
}

const uint32_t *ecu_secoc_verdicts(const ecu_t *ecu)
{
    return ecu->secoc_verdicts;
}

/* The classical bytes of an identified message: E2E (CRC, then alive counter), then the DBC ranges. */
static bool accept_frame(ecu_t *ecu, int32_t index, const can_frame_t *frame, uint32_t *tick)
{
    bool is_tick = false;
    const uint8_t dlc = wire_messages[index].dlc;
    const e2e_p01_status_t status = e2e_p01_check(&ecu->rx[index], frame->data, dlc);
    int64_t raw[WIRE_MAX_SIGNALS];
    if (status == E2E_P01_WRONG_CRC) {
        reject(ecu, ECU_REJECT_BAD_CRC, VCU_RXERR_CRC);
    } else if (status == E2E_P01_REPEATED) {
        reject(ecu, ECU_REJECT_COUNTER_REPEAT, VCU_RXERR_COUNTER);
    } else if (status == E2E_P01_WRONG_SEQUENCE) {
        reject(ecu, ECU_REJECT_COUNTER_JUMP, VCU_RXERR_COUNTER);
    } else if ((wire_unpack(frame->id, frame->data, dlc, raw) != 0) || !wire_in_range(frame->id, raw)) {
        reject(ecu, ECU_REJECT_OUT_OF_RANGE, 0);
    } else {
        ecu->counts.accepted++;
        file(&ecu->inputs, frame->id, raw);
        if (frame->id == SHUTTLE_WIRE_HIL_TICK_FRAME_ID) {
            *tick = (uint32_t)raw[2];
            is_tick = true;
        }
    }
    return is_tick;
}

/* secoc_port.SecocPort.check: a secured frame's verdict (AUTHENTIC on the FD bus without SecOC); the ECU's own
 * messages it does not check, so a frame of one is refused */
static secoc_verdict_t check(ecu_t *ecu, int32_t index, const can_frame_t *frame)
{
    secoc_verdict_t verdict = SECOC_AUTHENTIC;
    if (ecu->bus == ECU_BUS_FD_SECOC) {
        const uint8_t sender = wire_messages[index].sender;
        verdict = (sender == WIRE_SECOC_SENDER_VCU)
                      ? SECOC_MAC_FAILED
                      : secoc_verify(&ecu->secoc_rx[index], &ecu->secoc_keys[sender],
                                     wire_messages[index].secoc_data_id, frame->data, frame->dlc);
    }
    ecu->secoc_verdicts[verdict]++;
    return verdict;
}

/* wire_rx.WireReceiver.receive: identifier, length (on the FD bus, a secured message's 20 bytes and SecOC),
 * then `accept_frame`. */
bool ecu_receive(ecu_t *ecu, const can_frame_t *frame, uint32_t *tick)
{
    bool is_tick = false;
    const bool standard = (frame->flags & CAN_FRAME_IDE) == 0U;
    const int32_t index = standard ? wire_index(frame->id) : -1;
    if (standard && (frame->id == SHUTTLE_WIRE_XCP_CMD_FRAME_ID)) {
        ecu_xcp_command(ecu, frame); /* XCP's own: not a message of signals, neither accepted nor rejected */
    } else if (standard && ((frame->id == SHUTTLE_WIRE_DIAG_REQUEST_FRAME_ID) ||
                            (frame->id == SHUTTLE_WIRE_DIAG_FUNCTIONAL_FRAME_ID))) {
        ecu_diag_frame(ecu, frame, frame->id == SHUTTLE_WIRE_DIAG_FUNCTIONAL_FRAME_ID); /* ISO-TP's, the same */
    } else if (index < 0) {
        reject(ecu, ECU_REJECT_UNKNOWN_ID, 0);
    } else if ((ecu->bus != ECU_BUS_CLASSICAL) && (wire_messages[index].secoc_data_id != 0U)) {
        if (frame->dlc != SECOC_FRAME_BYTES) {
            reject(ecu, ECU_REJECT_WRONG_DLC, 0);
        } else if (check(ecu, index, frame) != SECOC_AUTHENTIC) {
            reject(ecu, ECU_REJECT_AUTHENTICATION, VCU_RXERR_AUTH);
        } else {
            is_tick = accept_frame(ecu, index, frame, tick);
        }
    } else if (frame->dlc != wire_messages[index].dlc) {
        reject(ecu, ECU_REJECT_WRONG_DLC, 0);
    } else {
        is_tick = accept_frame(ecu, index, frame, tick);
    }
    return is_tick;
}

/* frames.Transmitter.frame: the raw payload (after CRC and counter) packed, with the next alive counter and
 * the CRC. */
static void transmit(ecu_t *ecu, uint32_t frame_id, const int64_t *payload, uint32_t n, can_frame_t *out)
{
    const int32_t index = wire_index(frame_id);
    const uint8_t counter = ecu->tx_counter[index];
    int64_t raw[WIRE_MAX_SIGNALS];
    uint32_t i;
    raw[0] = 0;
    raw[1] = (int64_t)counter;
    for (i = 0U; i < n; i++) {
        raw[i + 2U] = payload[i];
    }
    (void)memset(out, 0, sizeof(*out));
    out->id = frame_id;
    out->dlc = wire_messages[index].dlc;
    (void)wire_pack(frame_id, raw, out->data, out->dlc);
    e2e_p01_protect(out->data, out->dlc, wire_messages[index].data_id, counter);
    ecu->tx_counter[index] = e2e_p01_next_counter(counter);
    if ((ecu->bus != ECU_BUS_CLASSICAL) && (wire_messages[index].secoc_data_id != 0U)) {
        out->dlc = (uint8_t)SECOC_FRAME_BYTES; /* SecOC's fields zero: without SecOC, or the value exhausted */
        out->flags = (uint8_t)(CAN_FRAME_FDF | CAN_FRAME_BRS);
        if (ecu->bus == ECU_BUS_FD_SECOC) {
            (void)secoc_protect(&ecu->secoc_tx[index], &ecu->secoc_keys[WIRE_SECOC_SENDER_VCU],
                                wire_messages[index].secoc_data_id, out->data);
        }
    }
}

bool ecu_reply(ecu_t *ecu, can_frame_t *out)
{
    bool any = ecu->xcp_pending != 0U;
    if (any) {
        *out = ecu->xcp_reply;
        ecu->xcp_pending = 0U;
    } else {
        any = ecu_diag_poll(ecu, out);
    }
    return any;
}

uint32_t ecu_step(ecu_t *ecu, can_frame_t *out)
{
    vcu_outputs_t o;
    uint32_t w;
    uint32_t n;
    if (ecu->uds.reset_requested != 0U) { /* ECUReset: as at power on, a new operation cycle */
        (void)start(ecu);
        dtc_start_cycle(&ecu->dtc);
    }
    vcu_step_with(&ecu->vcu, ecu_xcp_page(ecu), &ecu->inputs, &o);
    ecu->out = o;
    ecu->inputs.rx_fresh = 0; /* values are held; the next step starts with no fresh bit and no error */
    ecu->inputs.rx_errors = 0;
    for (w = 0U; w < WIRE_MESSAGES; w++) {
        secoc_rx_step(&ecu->secoc_rx[w]);
    }
    for (w = 0U; w < (uint32_t)VCU_WHEELS; w++) { /* tx_map.command_payload: OFF and 0 Nm where no motor is */
        const bool motor = vcu_has_motor((int32_t)w);
        const int64_t command[3] = {motor ? o.enable : 0, motor ? o.cmd_mode : VCU_CMD_OFF, motor ? o.setpoint[w] : 0};
        transmit(ecu, CMD_FIRST_ID + w, command, 3U, &out[w]);
    }
    { /* tx_map.status_payload: the fault word's bits one signal each */
        int64_t status[STATUS_SIGNALS];
        uint32_t b;
        status[0] = o.vcu_mode;
        status[1] = o.strategy;
        status[2] = o.gamma;
        for (b = 0U; b < (uint32_t)VCU_N_FAULT_FLAGS; b++) {
            const uint32_t bit = ((uint32_t)o.fault_flags >> b) & 1U;
            status[3U + b] = (int64_t)bit;
        }
        status[STATUS_SIGNALS - 1U] = o.vdc_used;
        transmit(ecu, SHUTTLE_WIRE_VCU_STATUS_FRAME_ID, status, STATUS_SIGNALS, &out[VCU_WHEELS]);
    }
    ecu->counts.steps++;
    n = ECU_CONTROL_FRAMES + ecu_xcp_event(ecu, &out[ECU_CONTROL_FRAMES]);
    return n + ecu_diag_step(ecu, &out[n]);
}

uint32_t ecu_on_tick(ecu_t *ecu, uint32_t tick, can_frame_t *out)
{
    uint32_t n = 0U;
    if (tick != ECU_TICK_END) {
        const int64_t ack[1] = {(int64_t)tick};
        if (tick != ECU_TICK_START) {
            n = ecu_step(ecu, out);
        }
        transmit(ecu, SHUTTLE_WIRE_HIL_TICK_ACK_FRAME_ID, ack, 1U, &out[n]);
        n++;
    }
    return n;
}
