/* The ECU's CAN frame, after Zephyr's struct can_frame (drivers/can.h): an identifier, a length, flags and room
 * for a CAN FD payload. 72 bytes with no padding left to the compiler: the PIL bridge moves it byte for byte. */
#ifndef CAN_FRAME_H
#define CAN_FRAME_H

#include <stdint.h>

#define CAN_FRAME_IDE (0x01U) /* flags: a 29-bit identifier */
#define CAN_FRAME_FDF (0x04U) /* a CAN FD frame (Zephyr's bit 2) */
#define CAN_FRAME_BRS (0x08U) /* CAN FD: the data phase at the data bit rate (bit-rate switch) */
#define CAN_MAX_DLEN (8U)     /* a classical frame's payload */
#define CANFD_MAX_DLEN (64U)  /* a CAN FD frame's */

typedef struct {
    uint32_t id;   /* 11-bit (or 29-bit with CAN_FRAME_IDE) identifier */
    uint8_t dlc;   /* bytes of payload (not the DLC code): up to CAN_MAX_DLEN, or CANFD_MAX_DLEN with FDF */
    uint8_t flags; /* CAN_FRAME_* */
    uint8_t reserved[2];
    uint8_t data[CANFD_MAX_DLEN];
} can_frame_t;

#endif /* CAN_FRAME_H */
