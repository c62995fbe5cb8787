/* SPDX-License-Identifier: MIT */
/*
 * Plant-side gateway of the SocketCAN link: starts build/host/brake_ecu
 * --link vcan as a child process and exchanges each tick's CAN frames (link.h
 * frames, dbc/brake.dbc) with it on a SocketCAN interface. Lockstep: send the
 * plant's frames for tick k and the plant sync frame, collect the ECU's frames
 * up to its sync frame of tick k (sync frames: hal/host_link.h). Real
 * time (link_rt.h): the same frames at each tick's deadline; the ECU's frames
 * up to a sync tagged >= k before the next deadline answer tick k. Gives up
 * after LINK_VCAN_GIVE_UP_MS without an answer or when the child exits.
 */
#ifndef LINK_VCAN_H
#define LINK_VCAN_H

#include <stddef.h>
#include <stdint.h>

#include "link.h"
#include "link_rt.h"

#define LINK_VCAN_POLL_MS 200
#define LINK_VCAN_GIVE_UP_MS 10000
#define LINK_VCAN_DEFAULT_IF "vcan0"

typedef struct link_vcan link_vcan_t;

/* Open ifname (NULL: LINK_VCAN_DEFAULT_IF) and start ecu_path with
 * extra_args (NULL-terminated; --link vcan, --can-if, --session and --timing
 * are added). timing is LINK_TIMING_* (link_rt.h); tick_us the control period
 * for real time. Returns a link or NULL with a one-line reason in err. */
link_vcan_t *link_vcan_open(const char *ifname, const char *ecu_path, const char *const *extra_args, int timing,
                            uint32_t tick_us, char *err, size_t err_len);

/* One tick (sil_ctrl_fn; user is the link_vcan_t). */
int link_vcan_step(void *user, uint64_t tick, const brake_inputs_t *in, brake_outputs_t *out, char *err,
                   size_t err_len);

/* The plant side's frame state (fault to inject, the ECU's error counters). */
link_plant_t *link_vcan_plant(link_vcan_t *l);

/* Real time, after the last tick: wait up to LINK_RT_FINISH_MS for the
 * replies of ticks still open. LINK_RT_OK, or LINK_RT_ERR_PARAM in lockstep. */
int link_vcan_rt_finish(link_vcan_t *l);

/* Real-time figures so far (link_rt_stats); LINK_RT_ERR_PARAM in lockstep. */
int link_vcan_rt_stats(const link_vcan_t *l, link_rt_stats_t *s);

/* End the run: tell the ECU, wait for it (kill after 2 s), free l. Returns
 * the ECU's exit status, or -1 if it had to be killed. */
int link_vcan_close(link_vcan_t *l);

#endif /* LINK_VCAN_H */
