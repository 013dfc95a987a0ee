/* ARM semihosting for the Cortex-M4 PIL firmware; see semihost.h. */
#include "semihost.h"

#define SYS_OPEN (0x01)
#define SYS_CLOSE (0x02)
#define SYS_WRITE0 (0x04)
#define SYS_WRITE (0x05)
#define SYS_READ (0x06)
#define SYS_EXIT_EXTENDED (0x20)
#define ADP_STOPPED_APPLICATION_EXIT (0x20026U)

static int32_t call(int32_t operation, const void *argument)
{
    register int32_t r0 __asm__("r0") = operation;
    register const void *r1 __asm__("r1") = argument;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

int32_t semihost_open(const char *path, uint32_t length, int32_t mode)
{
    const uint32_t block[3] = {(uint32_t)path, (uint32_t)mode, length};
    return call(SYS_OPEN, block);
}

int32_t semihost_close(int32_t handle)
{
    const uint32_t block[1] = {(uint32_t)handle};
    return call(SYS_CLOSE, block);
}

uint32_t semihost_read(int32_t handle, void *buffer, uint32_t length)
{
    const uint32_t block[3] = {(uint32_t)handle, (uint32_t)buffer, length};
    return (uint32_t)call(SYS_READ, block);
}

uint32_t semihost_write(int32_t handle, const void *buffer, uint32_t length)
{
    const uint32_t block[3] = {(uint32_t)handle, (uint32_t)buffer, length};
    return (uint32_t)call(SYS_WRITE, block);
}

void semihost_write0(const char *text)
{
    (void)call(SYS_WRITE0, text);
}

void semihost_exit(uint32_t status)
{
    const uint32_t block[2] = {ADP_STOPPED_APPLICATION_EXIT, status};
    (void)call(SYS_EXIT_EXTENDED, block);
    for (;;) {
    }
}
