/* SPDX-License-Identifier: MIT */
#include "xcp_can.h"

#include <stddef.h>

#include "can_ids.h"

bool xcp_can_is_cmd(const hal_can_frame_t *f)
{
    return f != NULL && !f->extended && f->id == CAN_ID_XCP_CMD;
}

int xcp_can_pack(const uint8_t *pkt, uint32_t len, hal_can_frame_t *f)
{
    if (pkt == NULL || f == NULL) {
        return HAL_ERR_NULL;
    }
    if (len == 0u || len > XCP_CAN_PACKET_MAX) {
        return HAL_ERR_RANGE;
    }
    *f = (hal_can_frame_t){0};
    f->id = CAN_ID_XCP_RES;
    f->dlc = (uint8_t)len;
    for (uint32_t i = 0u; i < len; i++) {
        f->data[i] = pkt[i];
    }
    return HAL_OK;
}

int xcp_can_unpack(const hal_can_frame_t *f, uint8_t *pkt, uint32_t cap, uint32_t *len)
{
    if (f == NULL || pkt == NULL || len == NULL) {
        return HAL_ERR_NULL;
    }
    if (!xcp_can_is_cmd(f)) {
        return HAL_ERR_CHANNEL;
    }
    if (f->dlc == 0u || f->dlc > XCP_CAN_PACKET_MAX || f->dlc > cap) {
        return HAL_ERR_RANGE;
    }
    for (uint32_t i = 0u; i < f->dlc; i++) {
        pkt[i] = f->data[i];
    }
    *len = f->dlc;
    return HAL_OK;
}
