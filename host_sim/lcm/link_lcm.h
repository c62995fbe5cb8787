/* SPDX-License-Identifier: MIT */
/*
 * Plant side of the LCM link: starts build/host/brake_ecu as a child process
 * and exchanges each tick's CAN frames with it (link.h frames; channels in
 * hal/host_link.h). Lockstep: publish the plant's frames for tick k,
 * wait for the ECU's frames for tick k, re-send after LINK_LCM_RESEND_MS, give
 * up after LINK_LCM_GIVE_UP_MS or when the child exits. Real time
 * (link_rt.h): wait for the ECU's READY, then publish at each tick's deadline
 * and take the ECU's reply if it comes before the next one; give up after
 * LINK_LCM_GIVE_UP_MS of misses or when the child exits.
 */
#ifndef LINK_LCM_H
#define LINK_LCM_H

#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#include "link.h"
#include "link_rt.h"

#define LINK_LCM_RESEND_MS 200
#define LINK_LCM_GIVE_UP_MS 10000
#define LINK_LCM_URL_LEN 128

typedef struct link_lcm link_lcm_t;

/* Start ecu_path with extra_args (NULL-terminated; --lcm-url, --session and
 * --timing are added) and open LCM at url (NULL: multicast 239.255.76.67 on a
 * port from the process id, ttl=0). timing is LINK_TIMING_* (link_rt.h);
 * tick_us the control period for real time. Returns a link or NULL with a
 * one-line reason in err. */
link_lcm_t *link_lcm_open(const char *url, const char *ecu_path, const char *const *extra_args, int timing,
                          uint32_t tick_us, char *err, size_t err_len);

/* One tick (sil_ctrl_fn; user is the link_lcm_t). */
int link_lcm_step(void *user, uint64_t tick, const brake_inputs_t *in, brake_outputs_t *out, char *err,
                  size_t err_len);

/* The plant side's frame state (fault to inject, the ECU's error counters). */
link_plant_t *link_lcm_plant(link_lcm_t *l);

/* Real time, after the last tick: wait up to LINK_RT_FINISH_MS for the
 * replies of ticks still open. LINK_RT_OK, or LINK_RT_ERR_PARAM in lockstep. */
int link_lcm_rt_finish(link_lcm_t *l);

/* Real-time figures so far (link_rt_stats); LINK_RT_ERR_PARAM in lockstep. */
int link_lcm_rt_stats(const link_lcm_t *l, link_rt_stats_t *s);

/* End the run: tell the ECU, wait for it (kill after 2 s), free l. Returns
 * the ECU's exit status, or -1 if it had to be killed. */
int link_lcm_close(link_lcm_t *l);

#endif /* LINK_LCM_H */
