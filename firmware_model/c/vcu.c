/* The VCU's 10 ms task; see firmware_model/vcu.py for the design, statement for statement.
 * C99, int32_t throughout; divisions truncate toward zero; no right shift of a negative value. */
#include "vcu.h"

#include "gamma_tables.h"
#include "vcu_config.h"

/* Headroom: the largest value each multiplication below can take, from the DBC's input ranges (vcu_config.h)
 * and the calibration (gamma_tables.h; for the page's fields their upper limits, beyond which no download is
 * taken), fits int32_t. The preprocessor computes in intmax_t, so a range or a calibration that grows stops the
 * build here instead of overflowing at run time. A torque is at most
 * VCU_LIMIT_MAX (every setpoint is clamped to a limit; a demand to four of them). */
#define VCU_LIMIT_MAX                                                                                                  \
    ((GT_MOTORING_LIMIT_UPPER > GT_GENERATING_LIMIT_UPPER) ? GT_MOTORING_LIMIT_UPPER : GT_GENERATING_LIMIT_UPPER)
#if (VCU_DRV_TORQUE_MAX * GT_DRIVE_TO_SHAFT_Q14) > INT32_MAX
#error "headroom: Drv_TorqueDemand's maximum x GT_DRIVE_TO_SHAFT_Q14 overflows int32 (traction)"
#endif
#if ((-VCU_DRV_TORQUE_MIN) * GT_BRAKE_TO_SHAFT_Q14) > INT32_MAX
#error "headroom: Drv_TorqueDemand's minimum x GT_BRAKE_TO_SHAFT_Q14 overflows int32 (braking)"
#endif
#if ((-VCU_DRV_TORQUE_MIN) * GT_BRAKE_SHARE_SLOPE_Q28) > INT32_MAX
#error "headroom: Drv_TorqueDemand's minimum x GT_BRAKE_SHARE_SLOPE_Q28 overflows int32 (brake share)"
#endif
#if (((-VCU_DRV_TORQUE_MIN) * GT_BRAKE_TO_SHAFT_Q14 / VCU_Q14_ONE) * VCU_Q14_ONE) > INT32_MAX
#error "headroom: the braking demand x its Q14 front share overflows int32"
#endif
#if (VCU_LIM_DISCHARGE_POWER_MAX * GT_POWER_LSB_W * GT_MOTORING_POWER_K) > INT32_MAX
#error "headroom: BmsLim_DischargePower's maximum in W x GT_MOTORING_POWER_K overflows int32 (power cap)"
#endif
#if (((VCU_LIM_CHARGE_POWER_MAX * GT_POWER_LSB_W) + GT_AUX_POWER_W) * GT_GENERATING_POWER_K) > INT32_MAX
#error "headroom: BmsLim_ChargePower's maximum in W x GT_GENERATING_POWER_K overflows int32 (power cap)"
#endif
#if ((4 * VCU_LIMIT_MAX * VCU_LIMIT_MAX) > INT32_MAX) || ((4 * VCU_LIMIT_MAX * 200) > INT32_MAX)
#error "headroom: a torque limit x a power cap or a share of 200 overflows int32 (split scaling)"
#endif
#if ((VCU_LIMIT_MAX * GT_DERATE_Q14_UPPER) > INT32_MAX) || ((VCU_LIMIT_MAX * GT_SPEED_STEP) > INT32_MAX) || \
    ((VCU_LIMIT_MAX * GT_VDC_STEP) > INT32_MAX)
#error "headroom: a torque limit x the Q14 derate or a cell fraction overflows int32 (limits)"
#endif
#if (VCU_LIMIT_MAX + GT_RATE_PER_TICK_UPPER) > INT32_MAX
#error "headroom: a torque limit + the rate limit overflows int32 (ramp)"
#endif
#if (GT_OCV_V_RAW_UPPER * VCU_BMS_SOC_MAX) > INT32_MAX
#error "headroom: the OCV table's largest voltage x Bms_Soc's maximum overflows int32 (OCV interpolation)"
#endif
#if (((-VCU_BMS_CURRENT_MIN) * GT_IR_DROP_Q16) > INT32_MAX) || ((VCU_BMS_CURRENT_MAX * GT_IR_DROP_Q16) > INT32_MAX)
#error "headroom: Bms_PackCurrent's range x GT_IR_DROP_Q16 overflows int32 (V_dc plausibility)"
#endif

static int32_t min_i32(int32_t a, int32_t b)
{
    int32_t m = a;
    if (b < a) {
        m = b;
    }
    return m;
}

static int32_t max_i32(int32_t a, int32_t b)
{
    int32_t m = a;
    if (b > a) {
        m = b;
    }
    return m;
}

/* raw >> shift for raw >= 0, in unsigned arithmetic */
static int32_t shr(int32_t raw, int32_t shift)
{
    const uint32_t shifted = (uint32_t)raw >> (uint32_t)shift;
    return (int32_t)shifted;
}

/* ---- lookups (firmware_model/lookup.py) ---- */

static int32_t cell_index(int32_t raw, int32_t shift, int32_t cells)
{
    return min_i32(shr(raw, shift), cells - 1); /* raw >= 0 */
}

static int32_t vdc_offset(int32_t vdc_raw)
{
    return max_i32(vdc_raw - GT_VDC_ORIGIN_RAW, 0);
}

static int32_t gamma_lookup(const gt_cal_t *cal, int32_t strategy, int32_t speed_raw, int32_t vdc_raw,
                            int32_t demand_raw)
{
    int32_t i = cell_index(speed_raw, GT_SPEED_SHIFT, GT_SPEED_CELLS);
    int32_t k = cell_index(demand_raw, GT_DEMAND_SHIFT, GT_DEMAND_CELLS);
    int32_t gamma = 100; /* uniform: gamma = 0.5 */
    if (strategy == VCU_VDCLINK) {
        int32_t j = cell_index(vdc_offset(vdc_raw), GT_VDC_SHIFT, GT_VDC_CELLS);
        gamma = (int32_t)cal->gamma_vdclink[(((i * GT_VDC_CELLS) + j) * GT_DEMAND_CELLS) + k];
    } else if (strategy == VCU_VNORM) {
        gamma = (int32_t)cal->gamma_vnorm[(i * GT_DEMAND_CELLS) + k];
    } else {
        /* uniform */
    }
    return gamma;
}

/* lower node and fraction 0 .. step of a raw value >= 0; held at the last node */
static void node_index(int32_t raw, int32_t shift, int32_t step, int32_t cells, int32_t *index, int32_t *fraction)
{
    const int32_t n = shr(raw, shift);
    if (n >= cells) {
        *index = cells - 1;
        *fraction = step;
    } else {
        *index = n;
        *fraction = raw - (n * step);
    }
}

static int32_t bilinear(const uint16_t *table, int32_t speed_raw, int32_t vdc_raw)
{
    int32_t i;
    int32_t fs;
    int32_t j;
    int32_t fv;
    int32_t n00;
    int32_t n01;
    int32_t n10;
    int32_t n11;
    int32_t low;
    int32_t high;
    const int32_t stride = GT_VDC_CELLS + 1;
    node_index(speed_raw, GT_SPEED_SHIFT, GT_SPEED_STEP, GT_SPEED_CELLS, &i, &fs);
    node_index(vdc_offset(vdc_raw), GT_VDC_SHIFT, GT_VDC_STEP, GT_VDC_CELLS, &j, &fv);
    n00 = (int32_t)table[(i * stride) + j];
    n01 = (int32_t)table[(i * stride) + j + 1];
    n10 = (int32_t)table[((i + 1) * stride) + j];
    n11 = (int32_t)table[((i + 1) * stride) + j + 1];
    low = n00 + (((n10 - n00) * fs) / GT_SPEED_STEP);  /* along speed at V_dc node j */
    high = n01 + (((n11 - n01) * fs) / GT_SPEED_STEP); /* at node j + 1 */
    return low + (((high - low) * fv) / GT_VDC_STEP);
}

/* ---- allocation (firmware_model/allocation.py) ---- */

typedef struct {
    int32_t front;
    int32_t rear;
} split_t;

static int32_t power_torque(int32_t power_w, int32_t k, int32_t speed_raw)
{
    return (power_w * k) / speed_raw;
}

static void scale_split(split_t *s, int32_t total_max)
{
    const int32_t total = (GT_MOTORS * (s->front + s->rear)) / 2; /* an axle's torque x its motors */
    s->front = (s->front * total_max) / total;
    s->rear = (s->rear * total_max) / total;
}

static split_t traction(int32_t demand_raw, int32_t gamma, int32_t motoring, int32_t discharge_raw, int32_t speed_raw)
{
    split_t s;
    int32_t demand = (demand_raw * GT_DRIVE_TO_SHAFT_Q14) / VCU_Q14_ONE;
    if (demand > (GT_MOTORS * motoring)) {
        demand = GT_MOTORS * motoring;
    }
    s.rear = (demand * (200 - gamma)) / (100 * GT_MOTORS);
    if (s.rear > motoring) {
        s.rear = motoring;
    }
    s.front = (demand / GT_MOTORS_PER_AXLE) - s.rear;
    const int32_t available_w = (discharge_raw * GT_POWER_LSB_W) - GT_AUX_POWER_W;
    if (available_w <= 0) { /* the BMS gives nothing beyond the auxiliary load: no traction, at any speed */
        s.front = 0;
        s.rear = 0;
    } else if (speed_raw >= VCU_MIN_POWER_SPEED_RAW) {
        const int32_t cap = power_torque(available_w, GT_MOTORING_POWER_K, speed_raw);
        if (((GT_MOTORS * (s.front + s.rear)) / 2) > cap) {
            scale_split(&s, cap);
        }
    } else {
        /* below VCU_MIN_POWER_SPEED_RAW the power cap is not computed (torque x speed ~ 0) */
    }
    return s;
}

static int32_t brake_share_q14(int32_t demand_raw)
{
    const int32_t share = GT_BRAKE_SHARE_STATIC_Q14 + shr(-demand_raw * GT_BRAKE_SHARE_SLOPE_Q28, 14); /* -demand > 0 */
    return min_i32(share, VCU_Q14_ONE);
}

static split_t braking(int32_t demand_raw, int32_t generating, int32_t charge_raw, int32_t speed_raw)
{
    split_t s;
    const int32_t demand = (demand_raw * GT_BRAKE_TO_SHAFT_Q14) / VCU_Q14_ONE;
    s.front = (demand * brake_share_q14(demand_raw)) / ((GT_MOTORS * VCU_Q14_ONE) / 2);
    s.rear = (demand / GT_MOTORS_PER_AXLE) - s.front;
    if (s.front < -generating) {
        s.front = -generating;
    }
    if (s.rear < -generating) {
        s.rear = -generating;
    }
    if (speed_raw >= VCU_MIN_POWER_SPEED_RAW) {
        const int32_t accepted_w = (charge_raw * GT_POWER_LSB_W) + GT_AUX_POWER_W;
        const int32_t cap = power_torque(accepted_w, GT_GENERATING_POWER_K, speed_raw);
        if (((-GT_MOTORS * (s.front + s.rear)) / 2) > cap) {
            scale_split(&s, -cap);
        }
    }
    return s;
}

/* ---- the step (firmware_model/vcu.py) ---- */

bool vcu_strategy_known(int32_t strategy)
{
    return (strategy == VCU_UNIFORM) || (strategy == VCU_VNORM) || (strategy == VCU_VDCLINK);
}

bool vcu_init(vcu_state_t *state, int32_t strategy)
{
    const vcu_inputs_t zero = {0};
    const bool known = vcu_strategy_known(strategy);
    int32_t m;
    int32_t w;
    state->strategy = known ? strategy : VCU_UNIFORM;
    state->store = zero;
    for (m = 0; m < VCU_RX_MESSAGES; m++) {
        state->age[m] = gt_cal_reference.timeout_ticks[m] + 1;
    }
    state->mode = VCU_SAFE;
    state->recovery = 0;
    for (w = 0; w < VCU_WHEELS; w++) {
        state->setpoint[w] = 0;
    }
    return known;
}

static int32_t in_range(int32_t v, int32_t lo, int32_t hi)
{
    return ((v >= lo) && (v <= hi)) ? 1 : 0;
}

static int32_t message_valid(const vcu_inputs_t *in, int32_t m)
{
    int32_t ok;
    if (m == VCU_RX_DRIVER) {
        ok = in_range(in->drv_torque, VCU_DRV_TORQUE_MIN, VCU_DRV_TORQUE_MAX)
             & in_range(in->drv_brake, VCU_DRV_BRAKE_MIN, VCU_DRV_BRAKE_MAX)
             & in_range(in->drv_mode, VCU_DRV_MODE_MIN, VCU_DRV_MODE_MAX)
             & in_range(in->drv_ready, VCU_DRV_READY_MIN, VCU_DRV_READY_MAX);
    } else if (m == VCU_RX_BMS) {
        ok = in_range(in->bms_voltage, VCU_BMS_VOLTAGE_MIN, VCU_BMS_VOLTAGE_MAX)
             & in_range(in->bms_current, VCU_BMS_CURRENT_MIN, VCU_BMS_CURRENT_MAX)
             & in_range(in->bms_soc, VCU_BMS_SOC_MIN, VCU_BMS_SOC_MAX)
             & in_range(in->bms_faults, VCU_BMS_FAULTS_MIN, VCU_BMS_FAULTS_MAX);
    } else if (m == VCU_RX_LIMITS) {
        ok = in_range(in->lim_discharge_power, VCU_LIM_DISCHARGE_POWER_MIN, VCU_LIM_DISCHARGE_POWER_MAX)
             & in_range(in->lim_charge_power, VCU_LIM_CHARGE_POWER_MIN, VCU_LIM_CHARGE_POWER_MAX)
             & in_range(in->lim_discharge_current, VCU_LIM_DISCHARGE_CURRENT_MIN, VCU_LIM_DISCHARGE_CURRENT_MAX)
             & in_range(in->lim_charge_current, VCU_LIM_CHARGE_CURRENT_MIN, VCU_LIM_CHARGE_CURRENT_MAX);
    } else {
        const int32_t w = m - VCU_RX_INV0;
        ok = in_range(in->inv_state[w], VCU_INV_STATE_MIN, VCU_INV_STATE_MAX)
             & in_range(in->inv_derate[w], VCU_INV_DERATE_MIN, VCU_INV_DERATE_MAX)
             & in_range(in->inv_speed[w], VCU_INV_SPEED_MIN, VCU_INV_SPEED_MAX)
             & in_range(in->inv_torque[w], VCU_INV_TORQUE_MIN, VCU_INV_TORQUE_MAX)
             & in_range(in->inv_current[w], VCU_INV_CURRENT_MIN, VCU_INV_CURRENT_MAX);
    }
    return ok;
}

static void copy_message(vcu_inputs_t *store, const vcu_inputs_t *in, int32_t m)
{
    if (m == VCU_RX_DRIVER) {
        store->drv_torque = in->drv_torque;
        store->drv_brake = in->drv_brake;
        store->drv_mode = in->drv_mode;
        store->drv_ready = in->drv_ready;
    } else if (m == VCU_RX_BMS) {
        store->bms_voltage = in->bms_voltage;
        store->bms_current = in->bms_current;
        store->bms_soc = in->bms_soc;
        store->bms_faults = in->bms_faults;
    } else if (m == VCU_RX_LIMITS) {
        store->lim_discharge_power = in->lim_discharge_power;
        store->lim_charge_power = in->lim_charge_power;
        store->lim_discharge_current = in->lim_discharge_current;
        store->lim_charge_current = in->lim_charge_current;
    } else {
        const int32_t w = m - VCU_RX_INV0;
        store->inv_state[w] = in->inv_state[w];
        store->inv_derate[w] = in->inv_derate[w];
        store->inv_speed[w] = in->inv_speed[w];
        store->inv_torque[w] = in->inv_torque[w];
        store->inv_current[w] = in->inv_current[w];
    }
}

/* the wheels with a motor: all four with two per axle, FL and RL with one (calib.has_motor) */
static const int32_t has_motor[VCU_WHEELS] = GT_HAS_MOTOR_INIT;

bool vcu_has_motor(int32_t wheel)
{
    return (wheel >= 0) && (wheel < VCU_WHEELS) && (has_motor[wheel] != 0);
}

static int32_t is_absent(int32_t m)
{
    return ((m >= VCU_RX_INV0) && (has_motor[m - VCU_RX_INV0] == 0)) ? 1 : 0;
}

static int32_t accept(vcu_state_t *state, const gt_cal_t *cal, const vcu_inputs_t *in)
{
    int32_t flags = 0;
    int32_t m;
    for (m = 0; m < VCU_RX_MESSAGES; m++) {
        int32_t fresh = ((uint32_t)in->rx_fresh >> (uint32_t)m) & 1U;
        if (is_absent(m) != 0) {
            fresh = 0; /* no such inverter: its frames are not filed */
        }
        if (fresh != 0) {
            if (message_valid(in, m) != 0) {
                copy_message(&state->store, in, m);
            } else {
                fresh = 0;
                flags = VCU_FLT_RANGE;
            }
        }
        if (fresh != 0) {
            state->age[m] = 0;
        } else if (state->age[m] <= cal->timeout_ticks[m]) {
            state->age[m] += 1;
        } else {
            /* stale: the age stays put */
        }
    }
    return flags;
}

/* an absent wheel (one motor per axle: FR, RR) reads the faster of FL and RL */
static int32_t axle_speed(const int32_t *speeds, int32_t wheel)
{
    return (has_motor[wheel] != 0) ? speeds[wheel] : max_i32(speeds[0], speeds[2]);
}

/* the median of the four wheel speeds; with one motor per axle the median of (FL, M, RL, M), M the faster of FL
 * and RL: M itself, so that a wheel sensor reading low cannot lift the limits and the other deviates by the whole
 * difference */
static int32_t median_speed(const int32_t *speeds)
{
    int32_t a = speeds[0];
    int32_t b = axle_speed(speeds, 1);
    int32_t c = speeds[2];
    int32_t d = axle_speed(speeds, 3);
    int32_t t;
    if (a > b) {
        t = a;
        a = b;
        b = t;
    }
    if (c > d) {
        t = c;
        c = d;
        d = t;
    }
    return (max_i32(a, c) + min_i32(b, d)) / 2; /* the larger minimum and the smaller maximum */
}

/* The pack's open-circuit voltage (0.01 V) at a SOC (0.01 %), linear between nodes, flat outside. */
static int32_t ocv_raw(const gt_cal_t *cal, int32_t soc)
{
    int32_t result;
    if (soc <= (int32_t)cal->ocv_soc_raw[0]) {
        result = (int32_t)cal->ocv_v_raw[0];
    } else if (soc >= (int32_t)cal->ocv_soc_raw[GT_OCV_NODES - 1]) {
        result = (int32_t)cal->ocv_v_raw[GT_OCV_NODES - 1];
    } else {
        int32_t i = 0;
        while (soc > (int32_t)cal->ocv_soc_raw[i + 1]) {
            i++;
        }
        {
            const int32_t s0 = (int32_t)cal->ocv_soc_raw[i];
            const int32_t v0 = (int32_t)cal->ocv_v_raw[i];
            const int32_t dv = (int32_t)cal->ocv_v_raw[i + 1] - v0;
            result = v0 + ((dv * (soc - s0)) / ((int32_t)cal->ocv_soc_raw[i + 1] - s0));
        }
    }
    return result;
}

/* V_dc within the page's vdc_plausibility_raw of OCV(SOC) - R I, all three from BMS_STATUS (Eq. 25-26). */
static int32_t vdc_plausible(const gt_cal_t *cal, int32_t vdc, int32_t current, int32_t soc)
{
    const int32_t deviation = vdc - (ocv_raw(cal, soc) - ((current * GT_IR_DROP_Q16) / 65536));
    return ((deviation >= -cal->vdc_plausibility_raw) && (deviation <= cal->vdc_plausibility_raw)) ? 1 : 0;
}

/* V_dc as the link stands now: BMS_STATUS's reading lowered by R times the rise of the current since it was
 * taken (Eq. 25): the four inverters' DC currents (Inv_DcCurrent counts) and the auxiliary load at the pack's
 * floor against BMS_STATUS's current (counts of ten of those). A frame late in sequence is as old as its
 * reading. Never raised; the rise is held to Bms_PackCurrent's range (the headroom above). */
static int32_t vdc_now(const vcu_inputs_t *s)
{
    const int32_t now_ca = s->inv_current[0] + s->inv_current[1] + s->inv_current[2] + s->inv_current[3];
    int32_t rise_da = ((now_ca + GT_AUX_CURRENT_RAW) - (s->bms_current * 10)) / 10;
    int32_t result = s->bms_voltage;
    if (rise_da > 0) {
        rise_da = min_i32(rise_da, VCU_BMS_CURRENT_MAX);
        result = s->bms_voltage - ((rise_da * GT_IR_DROP_Q16) / 65536);
    }
    return result;
}

static int32_t is_stale(const vcu_state_t *state, const gt_cal_t *cal, int32_t m)
{
    return (state->age[m] > cal->timeout_ticks[m]) ? 1 : 0;
}

static int32_t faults(const vcu_state_t *state, const gt_cal_t *cal, int32_t speed, int32_t *wanted)
{
    const vcu_inputs_t *s = &state->store;
    int32_t flags = 0;
    int32_t bad_inverters = 0;
    int32_t stale_flag = VCU_FLT_INV_STALE0; /* FL; doubled for FR, RL, RR */
    int32_t w;
    flags |= (is_stale(state, cal, VCU_RX_DRIVER) != 0) ? VCU_FLT_DRIVER_STALE : 0;
    flags |= (is_stale(state, cal, VCU_RX_BMS) != 0) ? VCU_FLT_BMS_STALE : 0;
    flags |= (is_stale(state, cal, VCU_RX_LIMITS) != 0) ? VCU_FLT_LIMITS_STALE : 0;
    for (w = 0; w < VCU_WHEELS; w++) {
        const int32_t deviation = s->inv_speed[w] - speed;
        if (has_motor[w] == 0) {
            /* no such inverter: never stale, never bad */
        } else if (is_stale(state, cal, VCU_RX_INV0 + w) != 0) {
            flags |= stale_flag;
            bad_inverters += 1;
        } else {
            if (s->inv_state[w] == VCU_INV_STATE_FAULT) {
                flags |= VCU_FLT_INVERTER;
                bad_inverters += 1;
            }
            if ((deviation > cal->speed_tolerance_raw) || (deviation < -cal->speed_tolerance_raw)) {
                flags |= VCU_FLT_SPEED_PLAUSIBILITY;
            }
        }
        stale_flag *= 2;
    }
    if ((is_stale(state, cal, VCU_RX_BMS) == 0) && (s->bms_faults != 0)) {
        flags |= VCU_FLT_BATTERY;
    }
    if ((is_stale(state, cal, VCU_RX_BMS) == 0) && (vdc_plausible(cal, s->bms_voltage, s->bms_current, s->bms_soc) == 0)) {
        flags |= VCU_FLT_VDC_PLAUSIBILITY;
    }
    if ((is_stale(state, cal, VCU_RX_DRIVER) != 0) || ((flags & VCU_FLT_BATTERY) != 0) || (bad_inverters >= 2)) {
        *wanted = VCU_SAFE;
    } else if ((is_stale(state, cal, VCU_RX_BMS) != 0) || (is_stale(state, cal, VCU_RX_LIMITS) != 0) || (bad_inverters == 1)
               || ((flags & (VCU_FLT_SPEED_PLAUSIBILITY | VCU_FLT_VDC_PLAUSIBILITY)) != 0)) {
        *wanted = VCU_DEGRADED;
    } else {
        *wanted = VCU_NORMAL;
    }
    return flags;
}

static void next_mode(vcu_state_t *state, const gt_cal_t *cal, int32_t wanted)
{
    if (wanted >= state->mode) {
        state->mode = wanted;
        state->recovery = 0;
    } else {
        state->recovery += 1;
        if (state->recovery >= cal->recovery_ticks) {
            state->mode = wanted;
            state->recovery = 0;
        }
    }
}

static int32_t driving(const vcu_inputs_t *s)
{
    return ((s->drv_ready == 1) && (s->drv_mode == VCU_DRV_MODE_DRIVE)) ? 1 : 0;
}

/* targets[4]; returns the override flag, writes the status gamma */
static int32_t targets_for(const vcu_state_t *state, const gt_cal_t *cal, int32_t speed, int32_t vdc,
                           int32_t motoring, int32_t generating, int32_t *targets, int32_t *gamma_out)
{
    const vcu_inputs_t *s = &state->store;
    int32_t demand = (driving(s) != 0) ? s->drv_torque : 0;
    int32_t override = 0;
    int32_t w;
    split_t split = {0, 0};
    *gamma_out = 100;
    if ((demand > 0) && (s->drv_brake > cal->brake_override_raw)) {
        demand = 0;
        override = VCU_FLT_BRAKE_OVERRIDE;
    }
    if ((state->mode == VCU_SAFE) || (demand == 0) || ((demand < 0) && (speed <= 0))) {
        /* zero targets */
    } else if (demand > 0) {
        const int32_t strategy = (state->mode == VCU_DEGRADED) ? VCU_UNIFORM : state->strategy;
        const int32_t gamma = gamma_lookup(cal, strategy, speed, vdc, demand);
        int32_t total;
        split = traction(demand, gamma, motoring, s->lim_discharge_power, speed);
        total = split.front + split.rear;
        /* the applied front share; truncation can put the front a count above the rear: held at 0.5 */
        *gamma_out = (total > 0) ? min_i32((200 * split.front) / total, 100) : 100;
    } else {
        split = braking(demand, generating, s->lim_charge_power, speed);
    }
    for (w = 0; w < VCU_WHEELS; w++) {
        targets[w] = (has_motor[w] == 0) ? 0 : ((w < 2) ? split.front : split.rear);
    }
    return override;
}

void vcu_step_with(vcu_state_t *state, const gt_cal_t *cal, const vcu_inputs_t *in, vcu_outputs_t *out)
{
    const int32_t range_flag = accept(state, cal, in);
    const vcu_inputs_t *s = &state->store;
    int32_t speed = median_speed(s->inv_speed);
    int32_t wanted;
    int32_t flags;
    int32_t vdc;
    int32_t motoring;
    int32_t generating;
    int32_t targets[VCU_WHEELS];
    int32_t gamma;
    int32_t override;
    int32_t rate;
    int32_t moving = 0;
    int32_t w;
    speed = (speed > 0) ? speed : 0;
    flags = faults(state, cal, speed, &wanted);
    next_mode(state, cal, wanted);
    /* V_dc only from this step's BMS_STATUS, only if plausible, and lowered by the current's rise since its
     * reading (one that came late in sequence): an older one may be above the sagging link (limits too high) */
    vdc = ((state->age[VCU_RX_BMS] == 0) && ((flags & VCU_FLT_VDC_PLAUSIBILITY) == 0)) ? vdc_now(s)
                                                                                        : cal->vdc_fallback_raw;
    motoring = (speed >= GT_MAX_SPEED_RAW) ? 0 : bilinear(cal->motoring_limit, speed, vdc);
    generating = bilinear(cal->generating_limit, speed, vdc);
    if (state->mode != VCU_NORMAL) {
        motoring = (motoring * cal->derate_q14) / VCU_Q14_ONE;
        generating = (generating * cal->derate_q14) / VCU_Q14_ONE;
    }
    override = targets_for(state, cal, speed, vdc, motoring, generating, targets, &gamma);
    rate = cal->rate_per_tick;
    if (state->mode == VCU_SAFE) {
        rate = cal->safe_ramp_per_tick;
    }
    for (w = 0; w < VCU_WHEELS; w++) {
        const int32_t previous = state->setpoint[w];
        int32_t value = min_i32(targets[w], previous + rate);
        value = max_i32(value, previous - rate);
        value = min_i32(value, motoring);
        value = max_i32(value, -generating);
        state->setpoint[w] = value;
        out->setpoint[w] = value;
        if (value != 0) {
            moving = 1;
        }
    }
    flags |= range_flag | override;
    flags |= ((in->rx_errors & VCU_RXERR_CRC) != 0) ? VCU_FLT_CRC : 0;
    flags |= ((in->rx_errors & VCU_RXERR_COUNTER) != 0) ? VCU_FLT_COUNTER : 0;
    flags |= ((in->rx_errors & VCU_RXERR_AUTH) != 0) ? VCU_FLT_AUTH : 0;
    out->enable = 0;
    if ((moving != 0) || ((driving(s) != 0) && (state->mode != VCU_SAFE))) {
        out->enable = 1;
    }
    if (state->mode == VCU_SAFE) {
        out->cmd_mode = VCU_CMD_SAFE_STOP;
    } else if (out->enable != 0) {
        out->cmd_mode = VCU_CMD_TORQUE;
    } else {
        out->cmd_mode = VCU_CMD_OFF;
    }
    out->vcu_mode = state->mode;
    out->strategy = state->strategy;
    out->gamma = gamma;
    out->fault_flags = flags;
    out->vdc_used = vdc;
}

void vcu_step(vcu_state_t *state, const vcu_inputs_t *in, vcu_outputs_t *out)
{
    vcu_step_with(state, &gt_cal_reference, in, out);
}
