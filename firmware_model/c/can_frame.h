/* The ECU's CAN frame, after Zephyr's struct can_frame (drivers/can.h): an identifier, a length, eight bytes.
 * 16 bytes with no padding left to the compiler: the PIL bridge moves it byte for byte. */
#ifndef CAN_FRAME_H
#define CAN_FRAME_H

#include <stdint.h>

#define CAN_FRAME_IDE (0x01U) /* flags: a 29-bit identifier */
#define CAN_MAX_DLEN (8U)

typedef struct {
    uint32_t id;   /* 11-bit (or 29-bit with CAN_FRAME_IDE) identifier */
    uint8_t dlc;   /* bytes of payload; a value above CAN_MAX_DLEN is a frame no message matches */
    uint8_t flags; /* CAN_FRAME_* */
    uint8_t reserved[2];
    uint8_t data[CAN_MAX_DLEN];
} can_frame_t;

#endif /* CAN_FRAME_H */
