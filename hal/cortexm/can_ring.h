/* SPDX-License-Identifier: MIT */
/*
 * Single-producer single-consumer ring of received CAN frames: the CAN
 * receive interrupt pushes, the control loop pops. Lock-free on Cortex-M
 * because each index is written by one side only and 32-bit stores are
 * atomic; the head is published after the frame is stored.
 */
#ifndef CAN_RING_H
#define CAN_RING_H

#include <stdbool.h>
#include <stdint.h>

#include "hal.h"

#define CAN_RING_LEN 32u /* frames; a power of two so the indices wrap freely */
_Static_assert((CAN_RING_LEN & (CAN_RING_LEN - 1u)) == 0u, "CAN_RING_LEN must be a power of two");

#define CAN_RING_OK 0
#define CAN_RING_ERR_FULL (-1)
#define CAN_RING_ERR_EMPTY (-2)

typedef struct {
    hal_can_frame_t frame[CAN_RING_LEN];
    volatile uint32_t head;    /* written by the producer only */
    volatile uint32_t tail;    /* written by the consumer only */
    volatile uint32_t dropped; /* frames refused because the ring was full; only goes up */
} can_ring_t;

/* Empty the ring (before the receive interrupt is enabled). */
void can_ring_init(can_ring_t *r);

/* Producer: store *f; returns CAN_RING_OK or CAN_RING_ERR_FULL (counted in dropped). */
int can_ring_push(can_ring_t *r, const hal_can_frame_t *f);

/* Consumer: take the oldest frame into *f; returns CAN_RING_OK or CAN_RING_ERR_EMPTY. */
int can_ring_pop(can_ring_t *r, hal_can_frame_t *f);

#endif /* CAN_RING_H */
