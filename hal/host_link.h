/* SPDX-License-Identifier: MIT */
/*
 * Wire protocol of the host links between the plant (host_sim/lcm,
 * host_sim/vcan) and the ECU process build/host/brake_ecu (its transports
 * hal/linux/hal_lcm.c and hal/linux/hal_socketcan.c): channel names, the
 * tick numbers that end a run or announce the ECU, and the SocketCAN sync
 * frames. Both ends include this header; nothing here reaches the
 * application, which only sees the CAN frames of dbc/brake.dbc.
 */
#ifndef HOST_LINK_H
#define HOST_LINK_H

/* LCM: one message (lcm/brake_link.lcm bundle) per direction and tick. */
#define HOST_LINK_LCM_CH_PLANT "BRAKE_PLANT_TX"  /* plant -> ECU frames */
#define HOST_LINK_LCM_CH_ECU "BRAKE_ECU_TX"      /* ECU -> plant frames */

/* Plant -> ECU tick -1 ends the run; ECU -> plant HOST_LINK_LCM_TICK_READY
 * (no frames) says "subscribed, waiting for tick 0" in real time. */
#define HOST_LINK_LCM_TICK_END (-1)
#define HOST_LINK_LCM_TICK_READY (-2)

/* SocketCAN lockstep: after its frames for tick k the plant sends
 * HOST_LINK_CAN_ID_PLANT_SYNC, the ECU answers its frames and then
 * HOST_LINK_CAN_ID_ECU_SYNC. Both: DLC 8, bytes 0-3 tick (little endian,
 * HOST_LINK_CAN_TICK_END ends the run, HOST_LINK_CAN_TICK_READY is the ECU's
 * "bound" announcement), bytes 4-7 the run session. The IDs are outside
 * dbc/brake.dbc and never reach the application. One run per interface. */
#define HOST_LINK_CAN_ID_PLANT_SYNC 0x7F0u
#define HOST_LINK_CAN_ID_ECU_SYNC 0x7F1u
#define HOST_LINK_CAN_TICK_END 0xFFFFFFFFu
#define HOST_LINK_CAN_TICK_READY 0xFFFFFFFEu
#define HOST_LINK_CAN_IFNAME_LEN 16u  /* IFNAMSIZ */

#endif /* HOST_LINK_H */
