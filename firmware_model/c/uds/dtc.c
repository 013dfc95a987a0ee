/* The DTC memory; see dtc.h and firmware_model/dtc.py. Integer only; no heap. */
#include "dtc.h"

#include <stddef.h>
#include <string.h>

#include "crc32.h"

#define FAILED_BITS (DIAG_STATUS_TF | DIAG_STATUS_TFTOC | DIAG_STATUS_PDTC | DIAG_STATUS_CDTC | DIAG_STATUS_TFSLC)
#define NOT_COMPLETED_BITS (DIAG_STATUS_TNCSLC | DIAG_STATUS_TNCTOC)
#define CRC_BYTES ((uint32_t)offsetof(dtc_nv_t, crc))

static void clear_record(dtc_record_t *r)
{
    (void)memset(r, 0, sizeof(*r));
    r->status = (uint8_t)DIAG_STATUS_CLEARED;
}

void dtc_init(dtc_memory_t *m)
{
    uint32_t i;
    (void)memset(m, 0, sizeof(*m));
    m->nv.magic = DIAG_NV_MAGIC;
    for (i = 0U; i < DIAG_DTCS; i++) {
        clear_record(&m->nv.record[i]);
    }
    dtc_start_cycle(m);
}

bool dtc_restore(dtc_memory_t *m, const uint8_t *image, uint32_t size)
{
    bool valid = false;
    if (size == (uint32_t)sizeof(dtc_nv_t)) {
        dtc_nv_t nv;
        uint8_t *bytes = (uint8_t *)&nv; /* the image's bytes, as the platform stored them */
        (void)memcpy(bytes, image, sizeof(nv));
        valid = (nv.magic == DIAG_NV_MAGIC) && (nv.crc == crc32_ieee(image, CRC_BYTES));
        if (valid) {
            m->nv = nv;
            dtc_start_cycle(m);
        }
    }
    return valid;
}

void dtc_start_cycle(dtc_memory_t *m)
{
    uint32_t i;
    for (i = 0U; i < DIAG_DTCS; i++) {
        dtc_record_t *r = &m->nv.record[i];
        uint32_t s = r->status;
        if ((s & (DIAG_STATUS_TNCTOC | DIAG_STATUS_TFTOC)) == 0U) { /* completed, not failed: pending ends */
            s &= ~DIAG_STATUS_PDTC;
            if ((s & DIAG_STATUS_CDTC) != 0U) {
                r->aging++;
                if (r->aging >= DIAG_AGING_CYCLES) {
                    s &= ~DIAG_STATUS_CDTC;
                    r->aging = 0U;
                }
            }
        }
        r->status = (uint8_t)((s & ~DIAG_STATUS_TFTOC) | DIAG_STATUS_TNCTOC);
        m->fdc[i] = 0;
    }
    m->cycle_steps = 0U;
    m->dirty = 1U;
}

/* the counter debounce: from at least 0 up by `up` on a failure, from at most 0 down by `down` on a pass (jump
 * up, jump down); within -128..127 */
static int32_t debounce(int32_t fdc, bool failing, const diag_dtc_t *d)
{
    int32_t f;
    if (failing) {
        f = ((fdc > 0) ? fdc : 0) + d->up;
        f = (f > DIAG_FDC_FAILED) ? DIAG_FDC_FAILED : f;
    } else {
        f = ((fdc < 0) ? fdc : 0) - d->down;
        f = (f < DIAG_FDC_PASSED) ? DIAG_FDC_PASSED : f;
    }
    return f;
}

static void judge(dtc_memory_t *m, uint32_t i, int32_t fdc, const int32_t *conditions)
{
    dtc_record_t *r = &m->nv.record[i];
    const uint32_t before = ((uint32_t)r->status << 24U) | ((uint32_t)r->occurrence << 16U) |
                            ((uint32_t)r->aging << 8U) | (uint32_t)r->stored;
    uint32_t s = r->status;
    if (fdc == DIAG_FDC_FAILED) {
        if ((s & DIAG_STATUS_TF) == 0U) {
            r->occurrence = (r->occurrence < 255U) ? (uint8_t)(r->occurrence + 1U) : r->occurrence;
            if (r->stored == 0U) {
                uint32_t w;
                r->snapshot[0] = (int32_t)m->cycle_steps;
                for (w = 1U; w < DTC_SNAPSHOT_WORDS; w++) {
                    r->snapshot[w] = conditions[w - 1U];
                }
                r->stored = 1U;
            }
        }
        s = (s | FAILED_BITS) & ~NOT_COMPLETED_BITS;
        r->aging = 0U;
    } else if (fdc == DIAG_FDC_PASSED) {
        s &= ~(DIAG_STATUS_TF | NOT_COMPLETED_BITS);
    } else {
        /* not yet a result */
    }
    r->status = (uint8_t)s;
    if ((((uint32_t)r->status << 24U) | ((uint32_t)r->occurrence << 16U) | ((uint32_t)r->aging << 8U) |
         (uint32_t)r->stored) != before) {
        m->dirty = 1U;
    }
}

void dtc_step(dtc_memory_t *m, int32_t fault_flags, const int32_t *conditions, bool setting_on)
{
    uint32_t i;
    for (i = 0U; setting_on && (i < DIAG_DTCS); i++) {
        const diag_dtc_t *d = &diag_dtcs[i];
        const bool failing = ((uint32_t)fault_flags & d->flag) != 0U;
        m->fdc[i] = debounce(m->fdc[i], failing, d);
        judge(m, i, m->fdc[i], conditions);
    }
    m->cycle_steps++;
}

int32_t dtc_find(uint32_t number)
{
    int32_t found = -1;
    uint32_t i;
    for (i = 0U; (found < 0) && (i < DIAG_DTCS); i++) {
        if (diag_dtcs[i].number == number) {
            found = (int32_t)i;
        }
    }
    return found;
}

bool dtc_clear(dtc_memory_t *m, uint32_t group)
{
    bool any = false;
    uint32_t i;
    for (i = 0U; i < DIAG_DTCS; i++) {
        if ((group == DTC_ALL_GROUPS) || (diag_dtcs[i].number == group)) {
            clear_record(&m->nv.record[i]);
            m->fdc[i] = 0;
            any = true;
        }
    }
    if (any) {
        m->dirty = 1U;
    }
    return any;
}

const uint8_t *dtc_image(dtc_memory_t *m, uint32_t *size)
{
    const uint8_t *bytes = (const uint8_t *)&m->nv;
    m->nv.crc = crc32_ieee(bytes, CRC_BYTES);
    *size = (uint32_t)sizeof(dtc_nv_t);
    return bytes;
}
