/* The VCU's 10 ms task: the C twin of firmware_model/vcu.py (held bit-exact by tests).
 * All values are raw DBC units (see firmware_model/io.py); arrays are FL, FR, RL, RR. */
#ifndef VCU_H
#define VCU_H

#include <stdbool.h>
#include <stdint.h>

#include "gamma_tables.h"

#define VCU_WHEELS 4
#define VCU_RX_MESSAGES 7

typedef struct {
    int32_t drv_torque;
    int32_t drv_brake;
    int32_t drv_mode;
    int32_t drv_ready;
    int32_t bms_voltage;
    int32_t bms_current;
    int32_t bms_soc;
    int32_t bms_faults;
    int32_t lim_discharge_power;
    int32_t lim_charge_power;
    int32_t lim_discharge_current;
    int32_t lim_charge_current;
    int32_t inv_state[VCU_WHEELS];
    int32_t inv_derate[VCU_WHEELS];
    int32_t inv_speed[VCU_WHEELS];
    int32_t inv_torque[VCU_WHEELS];
    int32_t inv_current[VCU_WHEELS];
    int32_t rx_fresh;
    int32_t rx_errors;
} vcu_inputs_t;

typedef struct {
    int32_t setpoint[VCU_WHEELS];
    int32_t enable;
    int32_t cmd_mode;
    int32_t vcu_mode;
    int32_t strategy;
    int32_t gamma;
    int32_t fault_flags;
    int32_t vdc_used;
} vcu_outputs_t;

typedef struct {
    int32_t strategy;
    vcu_inputs_t store; /* the last valid value of every input */
    int32_t age[VCU_RX_MESSAGES];
    int32_t mode;
    int32_t recovery;
    int32_t setpoint[VCU_WHEELS];
} vcu_state_t;

/* false for a strategy that is not UNIFORM, VNORM or VDCLINK: the state is then initialised for UNIFORM and the
 * caller must not run it (ecu_init passes the answer on; the Python model refuses such a strategy) */
bool vcu_init(vcu_state_t *state, int32_t strategy);
bool vcu_strategy_known(int32_t strategy); /* UNIFORM, VNORM or VDCLINK */
/* One 10 ms step on the reference calibration (the tables in flash) */
void vcu_step(vcu_state_t *state, const vcu_inputs_t *in, vcu_outputs_t *out);
/* One 10 ms step on the calibration page given: the reference, or a working copy in RAM of the same layout */
void vcu_step_with(vcu_state_t *state, const gt_cal_t *cal, const vcu_inputs_t *in, vcu_outputs_t *out);
/* whether wheel (0 FL, 1 FR, 2 RL, 3 RR) has a motor (calib.has_motor) */
bool vcu_has_motor(int32_t wheel);

#endif
