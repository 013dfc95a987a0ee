/* The ECU's non-volatile memory on the PIL target: an emulated flash, the file "dtc.nv" in QEMU's working
 * directory reached through semihosting (the bench links it to the file it keeps across QEMU's restarts). */
#ifndef NV_PORT_H
#define NV_PORT_H

#include <stdint.h>

/* The stored image into buffer (at most size bytes); returns its length, 0 when there is none, size + 1 when
 * it is longer than size. */
uint32_t nv_port_load(uint8_t *buffer, uint32_t size);
/* The whole image written over the stored one; 0 when written, else the bytes not written. */
uint32_t nv_port_store(const uint8_t *image, uint32_t size);

#endif /* NV_PORT_H */
