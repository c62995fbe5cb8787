/* SPDX-License-Identifier: MIT */
#include "can_ring.h"

void can_ring_init(can_ring_t *r)
{
    r->head = 0u;
    r->tail = 0u;
    r->dropped = 0u;
}

int can_ring_push(can_ring_t *r, const hal_can_frame_t *f)
{
    const uint32_t head = r->head;
    if (head - r->tail >= CAN_RING_LEN) {
        r->dropped = r->dropped + 1u;
        return CAN_RING_ERR_FULL;
    }
    r->frame[head & (CAN_RING_LEN - 1u)] = *f;
    /* The frame must be in memory before the consumer can see the new head. */
    __asm__ volatile("" ::: "memory");
    r->head = head + 1u;
    return CAN_RING_OK;
}

int can_ring_pop(can_ring_t *r, hal_can_frame_t *f)
{
    const uint32_t tail = r->tail;
    if (r->head == tail) {
        return CAN_RING_ERR_EMPTY;
    }
    *f = r->frame[tail & (CAN_RING_LEN - 1u)];
    __asm__ volatile("" ::: "memory");
    r->tail = tail + 1u;
    return CAN_RING_OK;
}
