/* The XCP slave's standard, calibration and paging commands (ASAM MCD-1 XCP 1.x part 2, "command packets").
 * Clause numbers below are the standard's sections of the command. */
#include "xcp.h"

#include <stddef.h>

#include "crc32.h"
#include "seed_key.h"

#define PID_RES (0xFFU)
#define PID_ERR (0xFEU)

#define CMD_CONNECT (0xFFU)
#define CMD_DISCONNECT (0xFEU)
#define CMD_GET_STATUS (0xFDU)
#define CMD_SYNCH (0xFCU)
#define CMD_GET_COMM_MODE_INFO (0xFBU)
#define CMD_GET_ID (0xFAU)
#define CMD_GET_SEED (0xF8U)
#define CMD_UNLOCK (0xF7U)
#define CMD_SET_MTA (0xF6U)
#define CMD_UPLOAD (0xF5U)
#define CMD_SHORT_UPLOAD (0xF4U)
#define CMD_BUILD_CHECKSUM (0xF3U)
#define CMD_DOWNLOAD (0xF0U)
#define CMD_SET_CAL_PAGE (0xEBU)
#define CMD_GET_CAL_PAGE (0xEAU)
#define CMD_COPY_CAL_PAGE (0xE4U)

#define CHECKSUM_CRC_32 (0x09U) /* XCP_CRC_32: CRC-32 of IEEE 802.3 (zlib's) */
#define PAYLOAD_MAX (XCP_MAX_CTO - 1U)
#define SEED_BYTES (4U)

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8U) | ((uint32_t)p[2] << 16U) | ((uint32_t)p[3] << 24U);
}

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFU);
    p[1] = (uint8_t)((v >> 8U) & 0xFFU);
    p[2] = (uint8_t)((v >> 16U) & 0xFFU);
    p[3] = (uint8_t)((v >> 24U) & 0xFFU);
}

void xcp_answer(can_frame_t *res, uint8_t dlc)
{
    uint8_t i;
    for (i = 0U; i < CAN_MAX_DLEN; i++) {
        res->data[i] = 0U;
    }
    res->data[0] = PID_RES;
    res->dlc = dlc;
    res->flags = 0U;
}

/* [address, address + size) wholly inside [base, base + length): no sum that could wrap */
bool xcp_inside(uint32_t address, uint32_t size, uint32_t base, uint32_t length)
{
    return (size != 0U) && (size <= length) && (address >= base) && ((address - base) <= (length - size));
}

const uint8_t *xcp_bytes(const xcp_t *x, const xcp_map_t *m, uint32_t address, uint32_t size)
{
    const uint8_t *found = NULL;
    uint32_t i;
    if (xcp_inside(address, size, m->cal_address, m->cal_size)) {
        const uint8_t *page = (x->xcp_page == XCP_PAGE_WORKING) ? m->working : m->reference;
        found = &page[address - m->cal_address];
    }
    for (i = 0U; (i < m->n_regions) && (found == NULL); i++) {
        if (xcp_inside(address, size, m->regions[i].address, m->regions[i].size)) {
            found = &m->regions[i].bytes[address - m->regions[i].address];
        }
    }
    return found;
}

void xcp_init(xcp_t *x, uint32_t seed_start)
{
    uint8_t *bytes = (uint8_t *)x;
    size_t i;
    for (i = 0U; i < sizeof(*x); i++) {
        bytes[i] = 0U;
    }
    x->protection = XCP_RES_CALPAG | XCP_RES_DAQ;
    x->seed_state = (seed_start == 0U) ? 0x2545F491U : seed_start;
    x->ecu_page = XCP_PAGE_REFERENCE;
    x->xcp_page = XCP_PAGE_REFERENCE;
}

uint8_t xcp_ecu_page(const xcp_t *x)
{
    return x->ecu_page;
}

static void disconnect(xcp_t *x)
{
    xcp_daq_stop(x);
    x->connected = 0U;
    x->seed_resource = 0U;
}

static uint8_t connect(xcp_t *x, can_frame_t *res)
{
    x->connected = 1U;
    x->protection = XCP_RES_CALPAG | XCP_RES_DAQ;
    x->seed_resource = 0U;
    xcp_answer(res, 8U);
    res->data[1] = XCP_RES_CALPAG | XCP_RES_DAQ;
    res->data[2] = 0x80U; /* COMM_MODE_BASIC: Intel, byte granularity, no block mode, GET_COMM_MODE_INFO there */
    res->data[3] = (uint8_t)XCP_MAX_CTO;
    res->data[4] = (uint8_t)XCP_MAX_DTO;
    res->data[5] = 0U;
    res->data[6] = 0x01U; /* protocol layer version */
    res->data[7] = 0x01U; /* transport layer version */
    return 0U;
}

static uint8_t get_id(xcp_t *x, const xcp_map_t *m, const can_frame_t *cmd, can_frame_t *res)
{
    uint32_t length = 0U;
    uint32_t which = 3U;
    if (cmd->data[1] == 0U) {
        which = 0U; /* ASCII text */
    } else if (cmd->data[1] == 1U) {
        which = 1U; /* the A2L's name, without path and extension */
    } else if (cmd->data[1] == 5U) {
        which = 2U; /* the EPK: the calibration's identity */
    } else {
        which = 3U; /* not available: length 0 */
    }
    if (which < 3U) {
        length = m->id_length[which];
        x->mta = m->id_address[which];
    }
    xcp_answer(res, 8U);
    res->data[1] = 0U; /* mode 0: the master uploads the identification from the MTA */
    put32(&res->data[4], length);
    return 0U;
}

static uint8_t upload(xcp_t *x, const xcp_map_t *m, uint32_t address, uint32_t n, can_frame_t *res)
{
    uint8_t err = 0U;
    const uint8_t *src = xcp_bytes(x, m, address, n);
    uint32_t i;
    if ((n == 0U) || (n > PAYLOAD_MAX)) {
        err = XCP_ERR_OUT_OF_RANGE;
    } else if (src == NULL) {
        err = XCP_ERR_ACCESS_DENIED;
    } else {
        xcp_answer(res, (uint8_t)(n + 1U));
        for (i = 0U; i < n; i++) {
            res->data[1U + i] = src[i];
        }
        x->mta = address + n;
    }
    return err;
}

static uint8_t build_checksum(xcp_t *x, const xcp_map_t *m, const can_frame_t *cmd, can_frame_t *res)
{
    uint32_t n = get32(&cmd->data[4]);
    const uint8_t *src = xcp_bytes(x, m, x->mta, n);
    uint8_t err = 0U;
    if (n == 0U) {
        err = XCP_ERR_OUT_OF_RANGE;
    } else if (src == NULL) {
        err = XCP_ERR_ACCESS_DENIED;
    } else {
        xcp_answer(res, 8U);
        res->data[1] = CHECKSUM_CRC_32;
        put32(&res->data[4], crc32_ieee(src, n));
        x->mta += n;
    }
    return err;
}

static uint8_t get_seed(xcp_t *x, const can_frame_t *cmd, can_frame_t *res)
{
    uint8_t resource = cmd->data[2];
    uint8_t err = 0U;
    if ((cmd->data[1] != 0U) || ((resource != XCP_RES_CALPAG) && (resource != XCP_RES_DAQ))) {
        err = XCP_ERR_OUT_OF_RANGE; /* the seed fits one frame; one resource at a time */
    } else if ((x->protection & resource) == 0U) {
        xcp_answer(res, 2U); /* already unlocked: seed length 0 */
    } else {
        x->seed = seed_key_next(&x->seed_state);
        x->seed_resource = resource;
        xcp_answer(res, (uint8_t)(2U + SEED_BYTES));
        res->data[1] = (uint8_t)SEED_BYTES;
        put32(&res->data[2], x->seed);
    }
    return err;
}

static uint8_t unlock(xcp_t *x, const xcp_map_t *m, const can_frame_t *cmd, can_frame_t *res)
{
    uint8_t err = 0U;
    if (x->seed_resource == 0U) {
        err = XCP_ERR_SEQUENCE;
    } else if ((cmd->data[1] != SEED_BYTES) || ((uint32_t)cmd->dlc < (2U + SEED_BYTES))) {
        err = XCP_ERR_CMD_SYNTAX;
    } else {
        uint32_t secret = (x->seed_resource == XCP_RES_CALPAG) ? m->secret[0] : m->secret[1];
        if (get32(&cmd->data[2]) == seed_key_key(x->seed, secret)) {
            x->protection &= (uint8_t)~x->seed_resource;
            x->seed_resource = 0U;
            xcp_answer(res, 2U);
            res->data[1] = x->protection;
        } else {
            err = XCP_ERR_ACCESS_LOCKED;
            disconnect(x); /* part 2, UNLOCK: a wrong key ends the session */
        }
    }
    return err;
}

/* the shortest frame each command needs; 0: not a command of this slave */
static uint8_t min_length(uint8_t pid)
{
    uint8_t n = 0U;
    switch (pid) {
    case CMD_DISCONNECT:
    case CMD_GET_STATUS:
    case CMD_SYNCH:
    case CMD_GET_COMM_MODE_INFO:
        n = 1U;
        break;
    case CMD_CONNECT:
    case CMD_GET_ID:
    case CMD_UPLOAD:
    case CMD_UNLOCK:
    case CMD_DOWNLOAD:
        n = 2U;
        break;
    case CMD_GET_SEED:
    case CMD_GET_CAL_PAGE:
        n = 3U;
        break;
    case CMD_SET_CAL_PAGE:
        n = 4U;
        break;
    case CMD_COPY_CAL_PAGE:
        n = 5U;
        break;
    case CMD_SET_MTA:
    case CMD_SHORT_UPLOAD:
    case CMD_BUILD_CHECKSUM:
        n = 8U;
        break;
    default:
        n = 0U;
        break;
    }
    return n;
}

static uint8_t dispatch(xcp_t *x, const xcp_map_t *m, const can_frame_t *cmd, can_frame_t *res)
{
    uint8_t err = 0U;
    uint8_t pid = cmd->data[0];
    uint8_t need = min_length(pid);
    if ((pid >= 0xD3U) && (pid <= 0xE2U)) { /* the DAQ commands (xcp_daq.c), behind the DAQ resource */
        err = ((x->protection & XCP_RES_DAQ) != 0U) ? XCP_ERR_ACCESS_LOCKED : xcp_daq_command(x, m, cmd, res);
    } else if (need == 0U) {
        err = XCP_ERR_CMD_UNKNOWN;
    } else if ((uint32_t)cmd->dlc < (uint32_t)need) {
        err = XCP_ERR_CMD_SYNTAX;
    } else if (pid == CMD_CONNECT) {
        err = connect(x, res);
    } else if (pid == CMD_DISCONNECT) {
        disconnect(x);
        xcp_answer(res, 1U);
    } else if (pid == CMD_GET_STATUS) {
        xcp_answer(res, 6U);
        res->data[1] = xcp_daq_running(x) ? 0x40U : 0U; /* DAQ_RUNNING */
        res->data[2] = x->protection;
    } else if (pid == CMD_SYNCH) {
        err = XCP_ERR_CMD_SYNCH;
    } else if (pid == CMD_GET_COMM_MODE_INFO) {
        xcp_answer(res, 8U);
        res->data[7] = 0x10U; /* the driver's version, 1.0 */
    } else if (pid == CMD_GET_ID) {
        err = get_id(x, m, cmd, res);
    } else if (pid == CMD_SET_MTA) {
        if (cmd->data[3] != 0U) {
            err = XCP_ERR_OUT_OF_RANGE; /* address extension 0 only */
        } else {
            x->mta = get32(&cmd->data[4]);
            xcp_answer(res, 1U);
        }
    } else if (pid == CMD_UPLOAD) {
        err = upload(x, m, x->mta, cmd->data[1], res);
    } else if (pid == CMD_SHORT_UPLOAD) {
        err = (cmd->data[3] != 0U) ? XCP_ERR_OUT_OF_RANGE : upload(x, m, get32(&cmd->data[4]), cmd->data[1], res);
    } else if (pid == CMD_BUILD_CHECKSUM) {
        err = build_checksum(x, m, cmd, res);
    } else if (pid == CMD_DOWNLOAD) {
        err = xcp_download(x, m, cmd, res);
    } else if (pid == CMD_GET_SEED) {
        err = get_seed(x, cmd, res);
    } else if (pid == CMD_UNLOCK) {
        err = unlock(x, m, cmd, res);
    } else {
        err = xcp_cal_page(x, m, cmd, res);
    }
    return err;
}

bool xcp_command(xcp_t *x, const xcp_map_t *map, const can_frame_t *cmd, can_frame_t *res)
{
    bool answered = false;
    if ((cmd->dlc != 0U) && (cmd->dlc <= CAN_MAX_DLEN) && ((x->connected != 0U) || (cmd->data[0] == CMD_CONNECT))) {
        uint8_t err = dispatch(x, map, cmd, res);
        if ((err != 0U) || (cmd->data[0] == CMD_SYNCH)) {
            xcp_answer(res, 2U);
            res->data[0] = PID_ERR;
            res->data[1] = err;
        }
        answered = true;
    }
    return answered;
}
