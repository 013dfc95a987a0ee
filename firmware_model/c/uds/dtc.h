/* The ECU's DTC memory: monitors' results -> ISO 14229-1:2020 Annex D status bits, counters and snapshots, in a
 * non-volatile image. The C twin of firmware_model/dtc.py (held bit-exact by tests); the rules are there. */
#ifndef DTC_H
#define DTC_H

#include <stdbool.h>
#include <stdint.h>

#include "diag_tables.h"

#define DTC_SNAPSHOT_WORDS (9U) /* cycle time, four wheel speeds, SOC, V_dc, demand, mode */
#define DTC_ALL_GROUPS (0xFFFFFFU)

typedef struct {
    int32_t snapshot[DTC_SNAPSHOT_WORDS];
    uint8_t status;     /* ISO 14229-1 DTC status bits (DIAG_STATUS_*) */
    uint8_t occurrence; /* not failed -> failed changes since the last clear, saturating */
    uint8_t aging;      /* operation cycles without a failure while confirmed */
    uint8_t stored;     /* 1: snapshot holds the first detection since the last clear */
} dtc_record_t;

/* The non-volatile image: what survives a reset and, on the target, a power cycle (the platform stores it). */
typedef struct {
    uint32_t magic; /* DIAG_NV_MAGIC: this layout and this number of DTCs */
    dtc_record_t record[DIAG_DTCS];
    uint32_t crc; /* CRC-32 of the bytes before it, sealed by dtc_image */
} dtc_nv_t;

typedef struct {
    dtc_nv_t nv;
    int32_t fdc[DIAG_DTCS]; /* fault detection counters, -128..127 (RAM only) */
    uint32_t cycle_steps;   /* 10 ms steps since the operation cycle began */
    uint8_t dirty;          /* the image changed since the platform stored it (ecu_nv_image) */
} dtc_memory_t;

void dtc_init(dtc_memory_t *m); /* an empty memory (every status DIAG_STATUS_CLEARED), a cycle begun */
/* The memory an NV image holds and a new operation cycle begun; false (the memory left as it was) for an image
 * of another size, layout (magic) or a wrong CRC. */
bool dtc_restore(dtc_memory_t *m, const uint8_t *image, uint32_t size);
void dtc_start_cycle(dtc_memory_t *m);
/* One step's monitor results: bit flag of fault_flags per DTC; conditions the snapshot's words after the cycle
 * time. With setting_on false (ControlDTCSetting off) only the cycle's time goes on. */
void dtc_step(dtc_memory_t *m, int32_t fault_flags, const int32_t *conditions, bool setting_on);
bool dtc_clear(dtc_memory_t *m, uint32_t group); /* one DTC, or DTC_ALL_GROUPS; false: no such DTC */
int32_t dtc_find(uint32_t number);                 /* the index of a 3-byte DTC, -1 if none */
/* The image (its CRC sealed) and its size */
const uint8_t *dtc_image(dtc_memory_t *m, uint32_t *size);

#endif /* DTC_H */
