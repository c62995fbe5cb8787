"""Efficiency maps of the second paper (Yang et al. 2020) from the loss models.

  tools/effmaps.py [--out DIR] [--vehicle SRC.toml] [--rated SRC.toml] [--coarse]

Writes into DIR (build/maps by default):
  eff_isg.png, eff_rear.png      regen efficiency of each motor (eqs. 5-10), like Fig. 4
  eff_ma2020.png                 the first paper's motor, PMSM built from its rated data
  cvt_efficiency.png             CVT efficiency versus ratio at 2000 rpm, like Fig. 6
  cvt_isg_joint_r1p5.png         CVT + ISG joint efficiency at ratio 1.5, like Fig. 7
  cvt_optimal_ratio.png          best CVT ratio over speed x torque, like Fig. 8
  q_optimal.png                  optimal rear share q maximising eta_sys (eqs. 27-29), Fig. 11
  tq_boundary.png                rear-alone boundary T_q(v) and its eq. 30 fit, Fig. 12
  maps.json                      the numbers behind them (fit coefficients, grids)

The optimisations here use scipy (bounded scalar minimisation after a coarse
scan, and curve_fit for eq. 30); tools/brakecal/split.py solves the same
problem with the stdlib for anything the generator writes. Exit 2 with one
line `file: key: message` on bad input, nothing written.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path

from .errors import CalibError
from .motors import pair_of, pmsm_from_rated, pmsm_of
from .pmsm import RPM_PER_RADPS, Axle, Pmsm, axle_elec_W, axle_torque_max_Nm, operating_point
from .split import Pair, feasible_q
from .vehicle import load_vehicle, repo_root

KMH_PER_MPS = 3.6


# --------------------------------------------------------------------------
# scipy optimisers (coarse scan for the global basin, then bounded Brent)
# --------------------------------------------------------------------------

def _scan_then_bounded(f, lo: float, hi: float, coarse: int) -> tuple[float, float]:
    """argmax and max of f on [lo, hi]; f may be -inf where infeasible."""
    from scipy.optimize import minimize_scalar

    xs = [lo + (hi - lo) * k / (coarse - 1) for k in range(coarse)]
    vals = [f(x) for x in xs]
    k = max(range(coarse), key=lambda j: vals[j])
    if vals[k] == -math.inf:
        return xs[k], -math.inf
    a, b = xs[max(k - 1, 0)], xs[min(k + 1, coarse - 1)]
    if b - a <= 0.0:
        return xs[k], vals[k]

    def neg(x: float) -> float:
        v = f(x)
        return 1e12 if v == -math.inf else -v

    res = minimize_scalar(neg, bounds=(a, b), method="bounded", options={"xatol": 1e-5})
    if -res.fun > vals[k]:
        return float(res.x), float(-res.fun)
    return xs[k], vals[k]


def front_best_scipy(ax: Axle, wheel_torque_Nm: float, wheel_radps: float) -> tuple[float, float]:
    """(electrical W, CVT ratio) of the best ratio of the front path."""
    c = ax.cvt
    ratio, p = _scan_then_bounded(lambda i: axle_elec_W(ax, wheel_torque_Nm, wheel_radps, i),
                                  c.ratio_min, c.ratio_max, 22)
    return p, ratio


def optimal_q_scipy(pair: Pair, torque_Nm: float, wheel_radps: float) -> tuple[float, float] | None:
    """(q, electrical W) maximising eta_sys (eq. 28) subject to the envelopes (eq. 29)."""
    if torque_Nm <= 0.0:
        return (1.0, 0.0)
    span = feasible_q(pair, torque_Nm, wheel_radps, _ratios(pair))
    if span is None:
        return None

    def total(q: float) -> float:
        pr = axle_elec_W(pair.rear, q * torque_Nm, wheel_radps)
        if pr == -math.inf:
            return pr
        return pr + front_best_scipy(pair.front, (1.0 - q) * torque_Nm, wheel_radps)[0]

    q, p = _scan_then_bounded(total, span[0], span[1], 21)
    return q, p


def _ratios(pair: Pair) -> list[float]:
    c = pair.front.cvt
    return [c.ratio_min + (c.ratio_max - c.ratio_min) * k / 42 for k in range(43)]


def tq_boundary_Nm(pair: Pair, wheel_radps: float, q_min: float = 0.995, iters: int = 12) -> float:
    """Largest total wheel torque with rear-alone optimal (q >= q_min), by
    bisection between 0 and the rear envelope (rear-alone region is the one
    below the boundary, Fig. 12)."""
    t_r = axle_torque_max_Nm(pair.rear, wheel_radps)

    def rear_alone(t: float) -> bool:
        r = optimal_q_scipy(pair, t, wheel_radps)
        return r is not None and r[0] >= q_min

    if rear_alone(t_r):
        return t_r
    lo, hi = 0.0, t_r
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if rear_alone(mid):
            lo = mid
        else:
            hi = mid
    return lo


def fit_eq30(v_kmh: list[float], tq_Nm: list[float]) -> dict:
    """T_q(v) = a cos(b v) + c sin(b v) + d, the form of eq. 30, least squares."""
    import numpy as np
    from scipy.optimize import curve_fit

    def f(v, a, b, c, d):
        return a * np.cos(b * v) + c * np.sin(b * v) + d

    x = np.asarray(v_kmh, dtype=float)
    y = np.asarray(tq_Nm, dtype=float)
    p0 = (float(y.max() - y.min()) / 2.0 or 1.0, math.pi / max(float(x.max()), 1.0), 0.0, float(y.mean()))
    popt, _ = curve_fit(f, x, y, p0=p0, maxfev=20000)
    rms = float(np.sqrt(np.mean((f(x, *popt) - y) ** 2)))
    return {"a_Nm": float(popt[0]), "b_per_kmh": float(popt[1]), "c_Nm": float(popt[2]), "d_Nm": float(popt[3]),
            "rms_Nm": rms}


# --------------------------------------------------------------------------
# maps
# --------------------------------------------------------------------------

def motor_map(m: Pmsm, n_steps: int, t_steps: int) -> dict:
    ns = [m.speed_max_rpm * (k + 0.5) / n_steps for k in range(n_steps)]
    ts = [m.torque_peak_Nm * (k + 0.5) / t_steps for k in range(t_steps)]
    eff = [[(operating_point(m, t, n, regen=True).eff if t <= m.envelope_Nm(n) else None) for n in ns] for t in ts]
    return {"n_rpm": ns, "torque_Nm": ts, "eff": eff}


def compute(pair: Pair, rated: Pmsm | None, coarse: bool) -> dict:
    ns = 12 if coarse else 40
    out: dict = {"isg": motor_map(pair.front.motor, ns, ns), "rear": motor_map(pair.rear.motor, ns, ns)}
    if rated is not None:
        out["ma2020"] = motor_map(rated, ns, ns)
    cvt = pair.front.cvt
    ratios = [cvt.ratio_min + (cvt.ratio_max - cvt.ratio_min) * k / 84 for k in range(85)]
    out["cvt_eff"] = {"ratio": ratios, "torque_in_Nm": [10.0, 25.0, 50.0, 100.0, 200.0],
                      "eff": [[cvt.eff(i, t) for i in ratios] for t in (10.0, 25.0, 50.0, 100.0, 200.0)]}
    # Joint CVT + ISG over CVT input speed x input torque (the front axle
    # without its final drive): unit final drive, gear loss excluded.
    fx = Axle(pair.front.motor, 1.0, 1.0, cvt)
    n_in = [6000.0 * (k + 0.5) / ns for k in range(ns)]
    t_in = [250.0 * (k + 0.5) / ns for k in range(ns)]
    joint, best = [], []
    for t in t_in:
        jrow, brow = [], []
        for n in n_in:
            w = n / RPM_PER_RADPS
            p = axle_elec_W(fx, t, w, 1.5)
            jrow.append(p / (t * w) if p != -math.inf else None)
            pb, ib = front_best_scipy(fx, t, w)
            brow.append(ib if pb != -math.inf else None)
        joint.append(jrow)
        best.append(brow)
    out["cvt_isg_joint_r1p5"] = {"n_in_rpm": n_in, "torque_in_Nm": t_in, "eff": joint}
    out["cvt_optimal_ratio"] = {"n_in_rpm": n_in, "torque_in_Nm": t_in, "ratio": best}
    # q map over vehicle speed x total regen wheel torque.
    nv = 8 if coarse else 24
    v_kmh = [140.0 * (k + 0.5) / nv for k in range(nv)]
    t_max = max(axle_torque_max_Nm(pair.rear, 1.0) + axle_torque_max_Nm(pair.front, 1.0, cvt.ratio_max), 1.0)
    tw = [t_max * (k + 0.5) / nv for k in range(nv)]
    qmap = []
    for t in tw:
        row = []
        for v in v_kmh:
            r = optimal_q_scipy(pair, t, v / KMH_PER_MPS / pair.wheel_radius_m)
            row.append(r[0] if r is not None else None)
        qmap.append(row)
    out["q_optimal"] = {"v_kmh": v_kmh, "torque_wheel_Nm": tw, "q": qmap}
    vb = [10.0 + 130.0 * k / (nv - 1) for k in range(nv)]
    tq = [tq_boundary_Nm(pair, v / KMH_PER_MPS / pair.wheel_radius_m) for v in vb]
    out["tq_boundary"] = {"v_kmh": vb, "tq_wheel_Nm": tq, "fit_eq30": fit_eq30(vb, tq)}
    return out


def plot_all(data: dict, out: Path) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    written = []

    def save(fig, name: str) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        written.append(name)

    def contour(d: dict, xk: str, yk: str, zk: str, title: str, xl: str, yl: str, name: str, levels=None):
        z = np.array([[np.nan if v is None else v for v in row] for row in d[zk]], dtype=float)
        fig, ax = plt.subplots(figsize=(6.4, 4.6))
        cs = ax.contourf(d[xk], d[yk], z, levels=levels if levels is not None else 20, cmap="viridis")
        fig.colorbar(cs, ax=ax)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(title)
        save(fig, name)

    lv = [0.5, 0.6, 0.7, 0.75, 0.8, 0.84, 0.86, 0.88, 0.9, 0.92, 0.94, 0.96]
    contour(data["isg"], "n_rpm", "torque_Nm", "eff", "ISG regen efficiency (eqs. 5-10)", "motor speed (rpm)",
            "braking torque (N m)", "eff_isg.png", lv)
    contour(data["rear"], "n_rpm", "torque_Nm", "eff", "Rear PMSM regen efficiency (eqs. 5-10)", "motor speed (rpm)",
            "braking torque (N m)", "eff_rear.png", lv)
    if "ma2020" in data:
        contour(data["ma2020"], "n_rpm", "torque_Nm", "eff", "ma2020 motor (PMSM from rated data), regen",
                "motor speed (rpm)", "braking torque (N m)", "eff_ma2020.png", lv)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for t, row in zip(data["cvt_eff"]["torque_in_Nm"], data["cvt_eff"]["eff"]):
        ax.plot(data["cvt_eff"]["ratio"], row, label=f"{t:g} N m in")
    ax.set_xlabel("CVT ratio (motor / input speed)")
    ax.set_ylabel("efficiency")
    ax.set_title("CVT efficiency (any speed; model of tables/yang2020.toml [cvt])")
    ax.legend()
    ax.grid(True)
    save(fig, "cvt_efficiency.png")
    contour(data["cvt_isg_joint_r1p5"], "n_in_rpm", "torque_in_Nm", "eff", "CVT + ISG joint efficiency, ratio 1.5",
            "CVT input speed (rpm)", "CVT input torque (N m)", "cvt_isg_joint_r1p5.png", lv)
    contour(data["cvt_optimal_ratio"], "n_in_rpm", "torque_in_Nm", "ratio", "Optimal CVT ratio",
            "CVT input speed (rpm)", "CVT input torque (N m)", "cvt_optimal_ratio.png")
    contour(data["q_optimal"], "v_kmh", "torque_wheel_Nm", "q", "Optimal rear share q (eqs. 27-29)",
            "vehicle speed (km/h)", "total regen wheel torque (N m)", "q_optimal.png",
            [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.99, 1.0001])
    tb = data["tq_boundary"]
    f = tb["fit_eq30"]
    v = np.array(tb["v_kmh"])
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.plot(v, tb["tq_wheel_Nm"], "o", label="rear-alone boundary (optimiser)")
    vv = np.linspace(v.min(), v.max(), 200)
    ax.plot(vv, f["a_Nm"] * np.cos(f["b_per_kmh"] * vv) + f["c_Nm"] * np.sin(f["b_per_kmh"] * vv) + f["d_Nm"],
            label=f"eq. 30 form fit (rms {f['rms_Nm']:.1f} N m)")
    ax.set_xlabel("vehicle speed (km/h)")
    ax.set_ylabel("T_q, total regen wheel torque (N m)")
    ax.set_title("Rear-alone switching boundary T_q(v)")
    ax.legend()
    ax.grid(True)
    save(fig, "tq_boundary.png")
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    root = repo_root()
    ap.add_argument("--out", type=Path, default=root / "build" / "maps")
    ap.add_argument("--vehicle", default=str(root / "tables" / "yang2020.toml"),
                    help="source with [pmsm_front], [pmsm_rear] and [cvt]")
    ap.add_argument("--rated", default=str(root / "tables" / "ma2020.toml"),
                    help="source whose [motor] rated data give a third map ('' for none)")
    ap.add_argument("--coarse", action="store_true", help="small grids (tests)")
    args = ap.parse_args(argv)
    try:
        src, _, _ = load_vehicle(Path(args.vehicle), args.vehicle)
        for sec in ("pmsm_front", "pmsm_rear", "cvt"):
            if not src.has(sec):
                raise CalibError(args.vehicle, sec, "missing section (needed for the maps)")
        rated = None
        if args.rated:
            rsrc, _, _ = load_vehicle(Path(args.rated), args.rated)
            rated = pmsm_from_rated(rsrc)
    except CalibError as exc:
        print(exc.line(), file=sys.stderr)
        return 2
    pair = pair_of(src)
    data = compute(pair, rated, args.coarse)
    data["motors"] = {"isg": vars(pmsm_of(src, "front")), "rear": vars(pmsm_of(src, "rear")),
                      **({"ma2020_from_rated": vars(rated)} if rated is not None else {})}
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=args.out) as tmp:
        names = plot_all(data, Path(tmp))
        with open(Path(tmp) / "maps.json", "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=1, sort_keys=True)
        for n in [*names, "maps.json"]:
            os.replace(Path(tmp) / n, args.out / n)
    f = data["tq_boundary"]["fit_eq30"]
    print(f"{args.out}: {len(names)} PNG + maps.json; T_q(v) = {f['a_Nm']:.2f} cos({f['b_per_kmh']:.4g} v) "
          f"+ {f['c_Nm']:.2f} sin({f['b_per_kmh']:.4g} v) + {f['d_Nm']:.2f} N m (v km/h, rms {f['rms_Nm']:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
