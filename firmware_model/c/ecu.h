/* The ECU application: frames in -> the 10 ms step (vcu.c) -> frames out.
 * The C twin of firmware_model/wire_rx.py + rx_map.py (receive path and mailbox), tx_map.py and
 * hil/bench/vcu_node.py's VcuLogic (transmit and the lockstep tick); held bit-exact by tests. */
#ifndef ECU_H
#define ECU_H

#include <stdbool.h>
#include <stdint.h>

#include "can_frame.h"
#include "dtc.h"
#include "e2e_p01.h"
#include "isotp.h"
#include "secoc.h"
#include "shuttle_wire_glue.h"
#include "uds.h"
#include "vcu.h"
#include "xcp.h"

#define ECU_CONTROL_FRAMES (5U)                          /* four torque commands, VCU_STATUS */
/* and at most this many XCP DAQ packets and ISO-TP frames of a diagnostic response */
#define ECU_STEP_FRAMES (ECU_CONTROL_FRAMES + XCP_DAQ_ODTS + DIAG_ISOTP_BURST)
#define ECU_TICK_FRAMES (ECU_STEP_FRAMES + 1U)           /* and HIL_TICK_ACK */
#define ECU_TICK_START (0xFFFFFFFEU)              /* HIL_TICK(START): answered with its acknowledgement alone */
#define ECU_TICK_END (0xFFFFFFFFU)                /* HIL_TICK(END): not answered */

/* Why a frame was rejected: the order of firmware_model.wire_rx.Rejection. */
typedef enum {
    ECU_REJECT_UNKNOWN_ID = 0,
    ECU_REJECT_WRONG_DLC = 1,
    ECU_REJECT_BAD_CRC = 2,
    ECU_REJECT_COUNTER_REPEAT = 3,
    ECU_REJECT_COUNTER_JUMP = 4,
    ECU_REJECT_OUT_OF_RANGE = 5,
    ECU_REJECT_AUTHENTICATION = 6, /* SecOC refused it (ecu_t.secoc_verdicts says why) */
    ECU_REJECTIONS = 7
} ecu_rejection_t;

/* The bus the ECU is on (ecu_set_bus): classical CAN; CAN FD, the secured messages as 20-byte FD frames with
 * SecOC's fields zero and unchecked; CAN FD with SecOC. */
typedef enum {
    ECU_BUS_CLASSICAL = 0,
    ECU_BUS_FD = 1,
    ECU_BUS_FD_SECOC = 2
} ecu_bus_t;

typedef struct {
    uint32_t accepted;
    uint32_t rejected[ECU_REJECTIONS];
    uint32_t steps;
} ecu_counts_t;

/* The ECU's state. Its first members, up to `working`, are the XCP measurement area and `working` the calibration
 * segment (ecu_xcp.c: their XCP addresses are CAL_MAP_RAM_ADDRESS plus their offsets, the target's linker puts
 * the state there); no pointer, so that its bytes are all of it (a snapshot). */
typedef struct ecu_s {
    ecu_counts_t counts; /* first: the host reads it from the start of the state */
    vcu_inputs_t inputs; /* the mailbox: raw values held, fresh bits and errors of the coming step */
    vcu_state_t vcu;
    vcu_outputs_t out;   /* the last step's outputs */
    gt_cal_t working;    /* the working page (XCP page 1), a copy of the reference at start */
    e2e_p01_receiver_t rx[WIRE_MESSAGES];
    uint8_t tx_counter[WIRE_MESSAGES];
    xcp_t xcp;
    can_frame_t xcp_reply; /* the answer to the last XCP command, until ecu_reply takes it */
    uint8_t xcp_pending;
    uint8_t reserved[3];
    isotp_t isotp;         /* the diagnostic port: ISO-TP, then the UDS server */
    uds_t uds;
    uint32_t diag_burst;   /* ISO-TP frames sent in a row */
    int32_t boot_strategy; /* the strategy of ecu_init: an ECUReset starts on it again */
    dtc_memory_t dtc;      /* the DTC memory: an ECUReset keeps it (the platform stores its image) */
    /* the bus and SecOC: an ECUReset keeps them (a freshness value must not go back); the keys last, beyond
     * the XCP measurement area and calibration segment */
    ecu_bus_t bus;
    uint32_t secoc_verdicts[SECOC_VERDICTS]; /* the secured frames checked, by verdict */
    secoc_rx_t secoc_rx[WIRE_MESSAGES];
    secoc_tx_t secoc_tx[WIRE_MESSAGES];
    cmac_key_t secoc_keys[WIRE_SECOC_SENDERS];
} ecu_t;

bool ecu_init(ecu_t *ecu, int32_t strategy); /* false: an unknown strategy (see vcu_init) */
/* After ecu_init, on the CAN FD bus: ECU_BUS_FD, or ECU_BUS_FD_SECOC with the senders' keys (WIRE_SECOC_SENDERS
 * of SECOC_KEY_BYTES, in their order: `length` must be all of them). false, the bus unchanged: another value. */
bool ecu_set_bus(ecu_t *ecu, uint32_t bus, const uint8_t *keys, uint32_t length);
const uint32_t *ecu_secoc_verdicts(const ecu_t *ecu); /* SECOC_VERDICTS counts, by secoc_verdict_t */
/* After ecu_init: the DTC memory a non-volatile image holds (false: refused, the memory stays empty) */
bool ecu_restore_nv(ecu_t *ecu, const uint8_t *image, uint32_t size);
/* The DTC memory's image, when it changed since the last call (else NULL): the platform stores it, then says
 * so (ecu_nv_stored): a ClearDiagnosticInformation answered 0x78 gets its final answer then (ecu_reply) */
const uint8_t *ecu_nv_image(ecu_t *ecu, uint32_t *size);
void ecu_nv_stored(ecu_t *ecu);
const uint8_t *ecu_dtc_image(ecu_t *ecu, uint32_t *size); /* the image as it stands (a bench reads it) */
/* Judge one frame and file an accepted one in the mailbox; true when it was an accepted HIL_TICK (its value in
 * *tick). */
bool ecu_receive(ecu_t *ecu, const can_frame_t *frame, uint32_t *tick);
/* The frames to send at once after a frame ecu_receive took, one a call until false: the answer to an XCP
 * command, or the diagnostic port's (ISO-TP flow control, a response or its next frames). */
bool ecu_reply(ecu_t *ecu, can_frame_t *out);
/* One 10 ms step on what has been filed, on the calibration page XCP has the ECU use, then the XCP event and
 * the diagnostics' (DTC monitors, UDS and ISO-TP timers): writes ECU_CONTROL_FRAMES frames, the running DAQ
 * lists' packets and a diagnostic response's next frames (at most ECU_STEP_FRAMES), returns their number. An
 * ECUReset answered since the last step resets the ECU first (as at power on; the DTC memory and counts kept). */
uint32_t ecu_step(ecu_t *ecu, can_frame_t *out);
/* Lockstep: the answer to HIL_TICK(tick), at most ECU_TICK_FRAMES frames; returns their number. */
uint32_t ecu_on_tick(ecu_t *ecu, uint32_t tick, can_frame_t *out);

/* ecu_xcp.c: the ECU's XCP slave (its map: the measurement area, the calibration segment, the identification) */
void ecu_xcp_init(ecu_t *ecu);
void ecu_xcp_command(ecu_t *ecu, const can_frame_t *cmd);
uint32_t ecu_xcp_event(ecu_t *ecu, can_frame_t *out);
const gt_cal_t *ecu_xcp_page(const ecu_t *ecu); /* the page the step reads */

/* ecu_uds.c: the diagnostic port (DIAG_REQUEST, DIAG_FUNCTIONAL in; DIAG_RESPONSE out) */
void ecu_diag_init(ecu_t *ecu);
void ecu_diag_frame(ecu_t *ecu, const can_frame_t *frame, bool functional);
bool ecu_diag_poll(ecu_t *ecu, can_frame_t *out);
uint32_t ecu_diag_step(ecu_t *ecu, can_frame_t *out);

#endif /* ECU_H */
