/* SPDX-License-Identifier: MIT */
/*
 * Input format of the fuzz target fuzz_can_rx.c, shared with the seed
 * generator fuzz_seeds_main.c. The input is a byte stream read front to
 * back (bytes past the end read as 0):
 *   byte 0: calibration (even: ma2020, odd: yang2020)
 *   then records, each starting with an op byte (op % FUZZ_OP_COUNT):
 *   FUZZ_OP_RAW    id-select u8, [id u16 | u32], dlc u8 (% 9), 8 data bytes,
 *                  gap u8 (x10 us before the frame): one arbitrary frame
 *   FUZZ_OP_SIGNAL rx index u8, counter u8 (bit 7: use the tracked next
 *                  counter), 17 x u32 signal values, 1 u8 of bools: set the
 *                  "plant" signals and send that message packed (valid CRC)
 *   FUZZ_OP_STEP   dt u16 (x10 us): one control tick
 *   FUZZ_OP_BURST  n u8 (% 8): n periods of 5 ms, each all eight received
 *                  messages packed from the plant signals, then a tick
 * Id-select: < 0x80 picks a known identifier (rx, tx, then 0x7FF); with
 * bit 6 of a value >= 0x80 a 29-bit id (u32) follows, else an 11-bit (u16).
 * At most 32 ticks run per input (bigger spans of time through STEP gaps) (fuzz_can_rx.c FUZZ_TICKS_MAX).
 */
#ifndef FUZZ_CAN_RX_FORMAT_H
#define FUZZ_CAN_RX_FORMAT_H

#define FUZZ_OP_RAW 0u
#define FUZZ_OP_SIGNAL 1u
#define FUZZ_OP_STEP 2u
#define FUZZ_OP_BURST 3u
#define FUZZ_OP_COUNT 4u

#define FUZZ_ID_SELECT_KNOWN_MAX 0x80u  /* below: known identifier */
#define FUZZ_ID_SELECT_EXTENDED 0x40u
#define FUZZ_COUNTER_TRACKED 0x80u
#define FUZZ_SIGNAL_WORDS 17u
#define FUZZ_STEP_UNIT_us 10u
#define FUZZ_BURST_MAX 8u

#endif /* FUZZ_CAN_RX_FORMAT_H */
