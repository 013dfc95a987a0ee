/* The PIL target's CAN port over semihosting; see can_port.h. */
#include "can_port.h"

#include "semihost.h"

static int32_t rx_handle = -1;
static int32_t tx_handle = -1;

bool can_port_open(void)
{
    static const char rx_name[] = "to_ecu";
    static const char tx_name[] = "from_ecu";
    rx_handle = semihost_open(rx_name, (uint32_t)(sizeof(rx_name) - 1U), SEMIHOST_MODE_RB);
    tx_handle = semihost_open(tx_name, (uint32_t)(sizeof(tx_name) - 1U), SEMIHOST_MODE_WB);
    return (rx_handle >= 0) && (tx_handle >= 0);
}

bool can_port_read(void *buffer, uint32_t length)
{
    uint8_t *p = (uint8_t *)buffer;
    uint32_t left = length;
    bool open = true;
    while ((left > 0U) && open) {
        const uint32_t unread = semihost_read(rx_handle, p, left);
        if (unread >= left) {
            open = false; /* nothing read: the writer closed its end */
        } else {
            p = &p[left - unread];
            left = unread;
        }
    }
    return open;
}

bool can_port_write(const void *buffer, uint32_t length)
{
    return semihost_write(tx_handle, buffer, length) == 0U;
}
