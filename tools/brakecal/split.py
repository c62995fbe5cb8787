"""Optimal split of a regenerative wheel braking torque between the front
(CVT + ISG) and rear (PMSM) axles: eqs. 27-29 of Yang et al. 2020.

For a total regen wheel torque T at wheel speed w, the rear share q puts
q T on the rear axle and (1 - q) T on the front one, whose CVT takes its
best ratio. eta_sys (eq. 27) is total electrical power / T w, so maximising
it over q maximises the electrical power for the same braking.

Stdlib only (pure floats, fixed grids, fixed iteration counts): the tables
the generator writes from it are bit-reproducible. tools/effmaps.py solves
the same problem with scipy and the tests compare both with brute force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .pmsm import Axle, axle_elec_W, axle_torque_max_Nm, front_best, ratio_grid

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class Pair:
    front: Axle
    rear: Axle
    wheel_radius_m: float


def total_elec_W(pair: Pair, q: float, torque_Nm: float, wheel_radps: float,
                 ratios: list[float]) -> float:
    """Electrical power of both axles for rear share q of torque_Nm (-inf if
    an envelope is exceeded)."""
    pr = axle_elec_W(pair.rear, q * torque_Nm, wheel_radps)
    if pr == -math.inf:
        return pr
    pf, _ = front_best(pair.front, (1.0 - q) * torque_Nm, wheel_radps, ratios)
    return pf + pr


def feasible_q(pair: Pair, torque_Nm: float, wheel_radps: float, ratios: list[float]
               ) -> tuple[float, float] | None:
    """[q_lo, q_hi] in which both axles stay inside their envelopes, or None."""
    t_r = axle_torque_max_Nm(pair.rear, wheel_radps)
    t_f = max(axle_torque_max_Nm(pair.front, wheel_radps, i) for i in ratios)
    if torque_Nm <= 0.0:
        return (0.0, 1.0)
    if t_r + t_f < torque_Nm:
        return None
    return (max(0.0, 1.0 - t_f / torque_Nm), min(1.0, t_r / torque_Nm))


def optimal_q(pair: Pair, torque_Nm: float, wheel_radps: float, ratios: list[float] | None = None,
              coarse: int = 41, iters: int = 40) -> tuple[float, float] | None:
    """(q, electrical W) maximising eta_sys, or None if the torque is beyond
    both envelopes: a coarse scan of the feasible interval, then a golden
    section search in the two cells around the best coarse point."""
    ratios = ratios if ratios is not None else ratio_grid(pair.front.cvt)
    if torque_Nm <= 0.0 or wheel_radps <= 0.0:
        return (1.0, 0.0)
    span = feasible_q(pair, torque_Nm, wheel_radps, ratios)
    if span is None:
        return None
    lo, hi = span
    qs = [lo + (hi - lo) * k / (coarse - 1) for k in range(coarse)]
    vals = [total_elec_W(pair, q, torque_Nm, wheel_radps, ratios) for q in qs]
    k = max(range(coarse), key=lambda j: (vals[j], qs[j]))
    a, b = qs[max(k - 1, 0)], qs[min(k + 1, coarse - 1)]
    best_q, best_p = qs[k], vals[k]
    c = b - GOLDEN * (b - a)
    d = a + GOLDEN * (b - a)
    fc = total_elec_W(pair, c, torque_Nm, wheel_radps, ratios)
    fd = total_elec_W(pair, d, torque_Nm, wheel_radps, ratios)
    for _ in range(iters):
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - GOLDEN * (b - a)
            fc = total_elec_W(pair, c, torque_Nm, wheel_radps, ratios)
        else:
            a, c, fc = c, d, fd
            d = a + GOLDEN * (b - a)
            fd = total_elec_W(pair, d, torque_Nm, wheel_radps, ratios)
    for q, p in ((c, fc), (d, fd)):
        if p > best_p:
            best_q, best_p = q, p
    return best_q, best_p


def rear_alone_boundary_Nm(pair: Pair, wheel_radps: float, q_min: float = 0.995,
                           steps: int = 200, ratios: list[float] | None = None) -> float:
    """T_q: the largest total wheel torque up to which the rear axle alone
    (optimal q >= q_min) is best, scanning torque upward on a fixed grid up to
    the rear envelope (the boundary of the paper's Fig. 12, eq. 30)."""
    ratios = ratios if ratios is not None else ratio_grid(pair.front.cvt)
    t_r = axle_torque_max_Nm(pair.rear, wheel_radps)
    last = 0.0
    for k in range(1, steps + 1):
        t = t_r * k / steps
        res = optimal_q(pair, t, wheel_radps, ratios)
        if res is None or res[0] < q_min:
            break
        last = t
    return last
