/* ARM semihosting (bkpt 0xAB), the calls the PIL firmware makes: the host's files and its exit. */
#ifndef SEMIHOST_H
#define SEMIHOST_H

#include <stdint.h>

#define SEMIHOST_MODE_RB (1)  /* SYS_OPEN mode "rb" */
#define SEMIHOST_MODE_WB (5)  /* SYS_OPEN mode "wb" */

int32_t semihost_open(const char *path, uint32_t length, int32_t mode);
int32_t semihost_close(int32_t handle); /* 0, or -1 */
/* The bytes left unread / unwritten (0: all of them), as the semihosting calls return them. */
uint32_t semihost_read(int32_t handle, void *buffer, uint32_t length);
uint32_t semihost_write(int32_t handle, const void *buffer, uint32_t length);
/* A zero-terminated text to the debug console (QEMU's standard output). */
void semihost_write0(const char *text);
/* Ends the simulation; QEMU exits with this status. */
void semihost_exit(uint32_t status) __attribute__((noreturn));

#endif /* SEMIHOST_H */
