/* The ECU application: frames in -> the 10 ms step (vcu.c) -> frames out.
 * The C twin of firmware_model/wire_rx.py + rx_map.py (receive path and mailbox), tx_map.py and
 * hil/bench/vcu_node.py's VcuLogic (transmit and the lockstep tick); held bit-exact by tests. */
#ifndef ECU_H
#define ECU_H

#include <stdbool.h>
#include <stdint.h>

#include "can_frame.h"
#include "e2e_p01.h"
#include "shuttle_wire_glue.h"
#include "vcu.h"

#define ECU_STEP_FRAMES (5U)                      /* four torque commands, VCU_STATUS */
#define ECU_TICK_FRAMES (ECU_STEP_FRAMES + 1U)    /* and HIL_TICK_ACK */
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
    ECU_REJECTIONS = 6
} ecu_rejection_t;

typedef struct {
    uint32_t accepted;
    uint32_t rejected[ECU_REJECTIONS];
    uint32_t steps;
} ecu_counts_t;

typedef struct {
    ecu_counts_t counts; /* first: the host reads it from the start of the state */
    vcu_inputs_t inputs; /* the mailbox: raw values held, fresh bits and errors of the coming step */
    vcu_state_t vcu;
    e2e_p01_receiver_t rx[WIRE_MESSAGES];
    uint8_t tx_counter[WIRE_MESSAGES];
} ecu_t;

bool ecu_init(ecu_t *ecu, int32_t strategy); /* false: an unknown strategy (see vcu_init) */
/* Judge one frame and file an accepted one in the mailbox; true when it was an accepted HIL_TICK (its value in
 * *tick). */
bool ecu_receive(ecu_t *ecu, const can_frame_t *frame, uint32_t *tick);
/* One 10 ms step on what has been filed: writes ECU_STEP_FRAMES frames, returns their number. */
uint32_t ecu_step(ecu_t *ecu, can_frame_t *out);
/* Lockstep: the answer to HIL_TICK(tick), at most ECU_TICK_FRAMES frames; returns their number. */
uint32_t ecu_on_tick(ecu_t *ecu, uint32_t tick, can_frame_t *out);

#endif /* ECU_H */
