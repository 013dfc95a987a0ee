/* The PIL target's non-volatile memory over semihosting; see nv_port.h. */
#include "nv_port.h"

#include "semihost.h"

static const char nv_name[] = "dtc.nv";

uint32_t nv_port_load(uint8_t *buffer, uint32_t size)
{
    uint32_t length = 0U;
    const int32_t handle = semihost_open(nv_name, (uint32_t)(sizeof(nv_name) - 1U), SEMIHOST_MODE_RB);
    if (handle >= 0) {
        uint8_t extra = 0U;
        length = size - semihost_read(handle, buffer, size);
        if ((length == size) && (semihost_read(handle, &extra, 1U) == 0U)) {
            length = size + 1U; /* longer than any image of this build */
        }
        (void)semihost_close(handle);
    }
    return length;
}

uint32_t nv_port_store(const uint8_t *image, uint32_t size)
{
    uint32_t left = size;
    const int32_t handle = semihost_open(nv_name, (uint32_t)(sizeof(nv_name) - 1U), SEMIHOST_MODE_WB);
    if (handle >= 0) {
        left = semihost_write(handle, image, size);
        (void)semihost_close(handle);
    }
    return left;
}
