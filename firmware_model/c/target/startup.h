/* What the reset code knows of the stack (startup.c). */
#ifndef STARTUP_H
#define STARTUP_H

#include <stdint.h>

/* Bytes of the stack written since reset: from its top down to the lowest word that lost its paint. */
uint32_t stack_used_bytes(void);
uint32_t stack_bytes(void);

#endif /* STARTUP_H */
