/* SPDX-License-Identifier: MIT */
/*
 * XCP on CAN framing of the VCU (hal.h hal_xcp_*): one XCP packet per
 * classic CAN frame, the packet's bytes the frame's data, its length the
 * DLC (no padding); commands come on CAN_ID_XCP_CMD, responses and DTOs go
 * on CAN_ID_XCP_RES (can_ids.h). Pure; hal_stm32f4.c routes the frames.
 */
#ifndef XCP_CAN_H
#define XCP_CAN_H

#include <stdbool.h>
#include <stdint.h>

#include "hal.h"

#define XCP_CAN_PACKET_MAX HAL_CAN_DLC_MAX

/* Whether f is an XCP command frame. */
bool xcp_can_is_cmd(const hal_can_frame_t *f);

/* The packet pkt (len bytes, 1 .. XCP_CAN_PACKET_MAX) as a response frame
 * into *f. HAL_OK, HAL_ERR_NULL or HAL_ERR_RANGE. */
int xcp_can_pack(const uint8_t *pkt, uint32_t len, hal_can_frame_t *f);

/* The packet of command frame f into pkt (cap bytes), its length into *len.
 * HAL_OK, HAL_ERR_NULL, HAL_ERR_CHANNEL (not a command frame) or
 * HAL_ERR_RANGE (empty, or longer than cap). */
int xcp_can_unpack(const hal_can_frame_t *f, uint8_t *pkt, uint32_t cap, uint32_t *len);

#endif /* XCP_CAN_H */
