/* The ECU's CAN port on the PIL target: the bus is the host at the other end of two FIFOs, reached through
 * semihosting ("to_ecu" is read, "from_ecu" written, in QEMU's working directory). */
#ifndef CAN_PORT_H
#define CAN_PORT_H

#include <stdbool.h>
#include <stdint.h>

bool can_port_open(void);
/* Exactly `length` bytes from the bus; false when the host has gone (end of file). */
bool can_port_read(void *buffer, uint32_t length);
bool can_port_write(const void *buffer, uint32_t length);

#endif /* CAN_PORT_H */
