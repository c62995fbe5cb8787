"""The report of a sweep (tools/sweep.py): the invariants checked on every row, and plots.

Invariants (each row that ran; the tolerances' reasons are in the text below
and in the generated markdown):

1. Distribution: the applied axle forces respect the rear limit in force.
   Where the summary's rear_limit is curve-i, curve_i_violation_actual_s must be
   0; everywhere r13h_violation_actual_s must be 0 (UN ECE R13-H annex 5's
   minimum-braking line below z 0.15, front-before-rear lock order above). The
   SIL's judge already allows one 1 kPa pressure-request step on the larger axle
   gain (the controller cannot place the split finer than VCU_HYD_REQ's whole
   kPa) and leaves ABS-controlled ticks out (there the tyre, not the split,
   limits each wheel); so the time tolerance is 0 s: not one tick above.
2. Energy balance: energy_balance_error_pct <= 0.01 %. The plant books every
   term (battery, inverter, motor, gear, friction, tyre slip, aero, rolling,
   grade, rotating parts) from the same sub-steps that move the car, so the
   residual is bookkeeping, not physics; 0.01 % of the kinetic energy is the
   resolution the recovery figures are quoted at (two decimals of a percent),
   so a row within it cannot misstate its recovery at the printed precision.
3. Stop distance: no stop shorter than the adhesion allows. The tyre model's
   peak force is mu F_z (Magic Formula, D = mu F_z) and the loads add to
   m g cos(theta), so the deceleration is at most
   a_max = g (mu cos(theta) + sin(theta)) + (1/2 rho C_d A v_b^2 + C_rr m g cos(theta)) / m
   (road load taken at the brake-start speed v_b, its largest), and the
   distance from brake start to the stop speed v_s (0.05 m/s) at least
   (v_b^2 - v_s^2) / (2 a_max). Tolerance: one controller tick of travel at v_b
   (the run's position is sampled once per tick). mu is the highest of the
   run's mu, mu_left, mu_right; m the plant's mass (mass_test_kg x mass_scale).
"""

from __future__ import annotations

import math
import tomllib
from datetime import datetime, timezone
from pathlib import Path

from brakeutil import paths
from brakeutil.files import write_atomic

ENERGY_TOL_PCT = 0.01
V_STOP_MPS = 0.05     # host_sim/driver.h DRIVER_STOP_MPS: a constant-z run ends below it
G_FALLBACK = 9.8


def _value(doc: dict, dotted: str, default=None):
    d = doc
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            return default
        d = d[part]
    return d["value"] if isinstance(d, dict) and "value" in d else d


def vehicle_figures(vehicle: str) -> dict | None:
    """The plant figures the stop-distance bound needs, from the vehicle's calibration source."""
    p = Path(vehicle)
    if not p.is_file():
        p = paths.ROOT / "tables" / f"{vehicle}.toml"
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError):
        return None
    f = {
        "mass_kg": _value(doc, "vehicle.mass_test_kg"),
        "cd": _value(doc, "vehicle.drag_coeff"),
        "area_m2": _value(doc, "vehicle.frontal_area_m2"),
        "crr": _value(doc, "vehicle.rolling_coeff"),
        "rho": _value(doc, "environment.air_density_kgpm3"),
        "g": _value(doc, "environment.gravity_mps2", G_FALLBACK),
        "tick_s": (_value(doc, "controller.tick_us") or 5000) * 1e-6,
        "gain_N_per_kPa": _value(doc, "hydraulic.gain_front_N_per_kPa"),
    }
    return f if all(v is not None for v in f.values()) else None


def check_rows(df):
    """Adds the invariant columns (inv_distribution, inv_energy, inv_stop: True/False, NaN where
    not applicable) and stop_bound_m, stop_ideal_m to a copy of the results frame."""
    import numpy as np

    df = df.copy()
    ok = df["error"].isna()
    figs = {v: vehicle_figures(v) for v in df.loc[ok, "vehicle"].dropna().unique()}
    # 1. distribution
    dist = (df["r13h_violation_actual_s"] == 0.0) & (
        (df["rear_limit"] != "curve-i") | (df["curve_i_violation_actual_s"] == 0.0))
    df["inv_distribution"] = dist.where(ok)
    # 2. energy balance
    df["inv_energy"] = (df["energy_balance_error_pct"] <= ENERGY_TOL_PCT).where(ok)
    # 3. stop distance
    bound = np.full(len(df), np.nan)
    ideal = np.full(len(df), np.nan)
    tol = np.full(len(df), np.nan)
    scale = df["in.mass_scale"] if "in.mass_scale" in df else None
    for i, (idx, r) in enumerate(df.iterrows()):
        if not ok[idx] or r.get("scenario") != "brake_z":
            continue
        f = figs.get(r["vehicle"])
        if f is None:
            continue
        mu = max(x for x in (r["mu"], r.get("mu_left", 0.0), r.get("mu_right", 0.0)) if x == x)
        m = f["mass_kg"] * (float(scale[idx]) if scale is not None and scale[idx] == scale[idx] else 1.0)
        th = math.atan(r["grade_pct"] / 100.0)
        vb = r["v_brake_start_mps"]
        road = bool(r["road_load"])
        a_max = f["g"] * (mu * math.cos(th) + math.sin(th))
        if road:
            a_max += (0.5 * f["rho"] * f["cd"] * f["area_m2"] * vb * vb + f["crr"] * m * f["g"] * math.cos(th)) / m
        ideal[i] = vb * vb / (2.0 * mu * f["g"])
        if a_max > 0.0 and r["stopped"]:
            bound[i] = (vb * vb - V_STOP_MPS ** 2) / (2.0 * a_max)
            tol[i] = vb * f["tick_s"]
    df["stop_bound_m"] = bound
    df["stop_ideal_m"] = ideal
    applicable = ~np.isnan(bound)
    inv = np.where(applicable, df["stop_distance_m"].to_numpy() >= bound - tol, np.nan)
    df["inv_stop"] = inv
    return df


def _binned(df, x, y, val, bins_x, bins_y, agg):
    import numpy as np

    gx = np.clip(np.digitize(df[x], bins_x) - 1, 0, len(bins_x) - 2)
    gy = np.clip(np.digitize(df[y], bins_y) - 1, 0, len(bins_y) - 2)
    grid = np.full((len(bins_y) - 1, len(bins_x) - 1), np.nan)
    tmp = df.assign(_gx=gx, _gy=gy).groupby(["_gy", "_gx"])[val].agg(agg)
    for (iy, ix), v in tmp.items():
        grid[iy, ix] = v
    return grid


def _edges(series, n):
    import numpy as np

    lo, hi = float(series.min()), float(series.max())
    if lo == hi:
        lo, hi = lo - 0.5, hi + 0.5
    return np.linspace(lo, hi, n + 1)


def plots(df, figs_dir: Path, stem: str) -> list[tuple[str, str]]:
    """The three figures; [(file name, caption)]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = []
    figs_dir.mkdir(parents=True, exist_ok=True)
    ok = df[df["error"].isna() & (df["scenario"] == "brake_z")]
    if ok.empty:
        return out
    zcol = "z"
    vcol = "v0_kmh"
    bz, bv = _edges(ok[zcol], 19), _edges(ok[vcol], 11)

    def heat(val, agg, title, cbar, name, cmap, caption, panels=None):
        panels = panels or [("", ok)]
        grids = [(label, _binned(part, zcol, vcol, val, bz, bv, agg)) for label, part in panels]
        vals = [g for _, g in grids]
        import numpy as np

        lo = min(float(np.nanmin(g)) for g in vals if np.isfinite(g).any())
        hi = max(float(np.nanmax(g)) for g in vals if np.isfinite(g).any())
        fig, axes = plt.subplots(1, len(grids), figsize=(7.5 if len(grids) == 1 else 12.5, 4.8), squeeze=False)
        for ax, (label, grid) in zip(axes[0], grids):
            im = ax.pcolormesh(bz, bv, grid, cmap=cmap, shading="flat", vmin=lo, vmax=hi)
            ax.set_xlabel("braking strength z")
            ax.set_ylabel("v0 [km/h]")
            ax.set_title(label or title, fontsize=10)
        if len(grids) > 1:
            fig.colorbar(im, ax=list(axes[0]), label=cbar)
            fig.suptitle(title, fontsize=10)
        else:
            fig.colorbar(im, ax=axes[0][0], label=cbar)
            fig.tight_layout()
        path = figs_dir / f"{stem}_{name}.png"
        _save(fig, path)
        plt.close(fig)
        out.append((path.name, caption))

    heat("recovery_pct", "mean", "Recovered energy over 1/2 m v^2 at brake start (mean per cell)",
         "recovery [%]", "recovery", "viridis",
         "Recovery (recovered energy at the battery terminals over the kinetic energy at brake start), "
         "mean over the other inputs in each z x v0 cell.")
    ok = ok.assign(curve_i_margin_N=-ok["curve_i_excess_actual_max_N"])
    panels = None
    split = ""
    if "in.mass_scale" in ok and ok["in.mass_scale"].nunique() > 1:
        panels = [("plant at or above the calibration's mass (mass_scale >= 1)", ok[ok["in.mass_scale"] >= 1.0]),
                  ("plant lighter than the calibration's mass (mass_scale < 1)", ok[ok["in.mass_scale"] < 1.0])]
        split = " Left the rows with the plant at or above the calibration's mass, right the lighter ones."
    heat("curve_i_margin_N", "min", "Curve-I margin of the applied rear force (worst per cell; < 0: above curve I)",
         "margin [N]", "curve_i_margin", "coolwarm_r",
         "Curve-I margin: minus the largest applied rear force above curve I in the stop "
         "(curve_i_excess_actual_max_N; 0 when never above), the worst row of each cell." + split + " Where the rear "
         "limit in force is r13h (the efficiency strategy), the rear may be above curve I below z 0.15 "
         "within R13-H by design: the distribution invariant judges those rows against R13-H.", panels)
    fig, ax = plt.subplots(figsize=(6.5, 5.2))
    stopped = ok[ok["stopped"] == True]  # noqa: E712
    sc = ax.scatter(stopped["stop_ideal_m"], stopped["stop_distance_m"], c=stopped[zcol], s=4, cmap="plasma",
                    alpha=0.7)
    fig.colorbar(sc, ax=ax, label="z")
    lim = [0.5, max(float(stopped["stop_distance_m"].max()), float(stopped["stop_ideal_m"].max()), 1.0) * 1.1]
    ax.plot(lim, lim, "k-", lw=1, label="d = v^2 / (2 mu g)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(lim)
    ax.set_ylim(lim)
    ax.set_xlabel("v_b^2 / (2 mu g) [m]")
    ax.set_ylabel("stop distance [m]")
    ax.set_title("Stop distance against the adhesion distance", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    path = figs_dir / f"{stem}_stop_distance.png"
    _save(fig, path)
    plt.close(fig)
    out.append((path.name, "Stop distance from brake start against v_b^2 / (2 mu g) (v_b the speed at brake "
                            "start; flat road, no road load), coloured by z. Below the line only grade and road "
                            "load can put a row; the invariant uses the bound with both."))
    return out


def breakdown(df, col: str, name: str, bins: int = 5) -> list[str]:
    """Where an invariant fails: its failure rate per equal-width bin of every varied numeric input."""
    import pandas as pd

    checked = df[df[col].notna()]
    if checked.empty or not (checked[col] == 0).any():
        return []
    ins = [c for c in checked.columns if c.startswith("in.") and pd.api.types.is_numeric_dtype(checked[c])
           and checked[c].nunique() > 1]
    if not ins:
        return []
    lines = ["", f"### Where the {name} invariant fails (share of the checked rows failing, per bin of each input)",
             "", "| input | " + " | ".join(f"bin {i + 1}" for i in range(bins)) + " |",
             "|---|" + "---|" * bins]
    for c in ins:
        cut = pd.cut(checked[c], bins)
        rate = (checked[col] == 0).groupby(cut, observed=False).mean()
        cells = [f"{iv.left:.3g}..{iv.right:.3g}: {100 * v:.0f} %" for iv, v in rate.items()]
        lines.append(f"| {c[3:]} | " + " | ".join(cells) + " |")
    return lines


def _save(fig, path: Path) -> None:
    """A figure written whole or not at all (temporary beside it, then a rename)."""
    import os
    import tempfile

    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110, format="png")
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _fmt(x, spec=".4g"):
    return "-" if x is None or x != x else format(x, spec)


def write_report(results: Path, doc: Path, figs_dir: Path, spec_path: Path | None = None,
                 elapsed_s: float | None = None, workers: int | None = None, scheduler: str | None = None,
                 title: str | None = None, cpu_s: float | None = None, load: float | None = None) -> bool:
    """Write the markdown report and its figures; True when every row ran and every invariant holds."""
    import os

    import pandas as pd

    df = check_rows(pd.read_parquet(results))
    doc = Path(doc)
    doc.parent.mkdir(parents=True, exist_ok=True)
    stem = doc.stem.lower()
    figs = plots(df, Path(figs_dir), stem)
    ran = df["error"].isna()
    n, n_ok = len(df), int(ran.sum())
    head = title or f"Sweep report: {Path(spec_path).name if spec_path else results.name}"
    lines = [f"# {head}", "",
             "<!-- Generated by tools/sweep.py (brakesim.sweep_report); do not edit by hand. -->", ""]
    lines.append(f"- scenarios: {n}; ran: {n_ok}; refused or failed: {n - n_ok}")
    if spec_path:
        lines.append(f"- spec: `{spec_path}`")
    versions = sorted(df.loc[ran, "software_version"].dropna().unique()) if "software_version" in df else []
    crcs = sorted(df.loc[ran, "calib_crc32"].dropna().astype("int64").unique()) if "calib_crc32" in df else []
    lines.append(f"- software: {', '.join(f'`{v}`' for v in versions) or '-'}; calibration CRC-32: "
                 f"{', '.join(f'0x{c:08x}' for c in crcs) or '-'}")
    if elapsed_s is not None:
        where = scheduler or f"LocalCluster, {workers or os.cpu_count()} workers x 1 thread"
        cpu = f", {cpu_s:.1f} s of worker CPU" if cpu_s else ""
        ld = f", load average {load:.2f} at the start (the machine is shared)" if load is not None else ""
        lines.append(f"- computed in {elapsed_s:.1f} s wall{cpu} ({where}, {os.cpu_count()} cores{ld}; "
                     f"{datetime.now(timezone.utc).strftime('%Y-%m-%d')})")
    if "in.mass_scale" in df:
        lines.append("- mass: the plant's only (`--mass-scale`), the controller keeps the nominal calibration")
    lines += ["", "## Invariants (every row that ran)", "",
              "| invariant | tolerance and its reason | rows checked | rows failing | worst |",
              "|---|---|---|---|---|"]
    holds = n_ok == n

    def row(name, col, tol, worst):
        nonlocal holds
        checked = df[col].notna() & ran
        failing = checked & (df[col] == 0)
        holds = holds and not failing.any()
        lines.append(f"| {name} | {tol} | {int(checked.sum())} | {int(failing.sum())} | {worst} |")
        return df.loc[failing, "scenario_id"].tolist()

    r = df[ran]
    fail_dist = row("applied distribution within the rear limit in force (curve I, or R13-H for r13h)",
                    "inv_distribution",
                    "0 s above (the SIL's judge already allows one 1 kPa request step on the larger axle gain; "
                    "ABS ticks excluded: the tyre limits each wheel there)",
                    f"curve-I {_fmt(r['curve_i_violation_actual_s'][r['rear_limit'] == 'curve-i'].max())} s, "
                    f"R13-H {_fmt(r['r13h_violation_actual_s'].max())} s")
    fail_energy = row("energy balance", "inv_energy",
                      f"<= {ENERGY_TOL_PCT} % of E_k (the two-decimal resolution the recovery is quoted at)",
                      f"{_fmt(r['energy_balance_error_pct'].max())} %")
    slack = (df["stop_distance_m"] - df["stop_bound_m"])[ran]
    fail_stop = row("stop distance >= the adhesion bound (with grade and road load)", "inv_stop",
                    "one tick of travel at the brake-start speed (position sampled per tick)",
                    f"closest {_fmt(slack.min(), '.3f')} m above the bound")
    not_stopped = int((ran & (df["scenario"] == "brake_z") & (df["stopped"] == False)).sum())  # noqa: E712
    lines += ["", f"Stops that did not reach standstill within the run's time (stop bound not applicable): "
              f"{not_stopped}."]
    for name, ids in (("distribution", fail_dist), ("energy", fail_energy), ("stop distance", fail_stop)):
        if ids:
            lines.append(f"- {name} fails at scenario_id {', '.join(map(str, ids[:20]))}"
                         f"{' ...' if len(ids) > 20 else ''}")
    for name, col in (("distribution", "inv_distribution"), ("energy balance", "inv_energy"),
                      ("stop distance", "inv_stop")):
        lines += breakdown(df[ran], col, name)
    neg = r[r["recovery_pct"] < 0]
    if len(neg):
        lines += ["", f"Rows recovering less than nothing (the battery gave more than it took while braking): "
                  f"{len(neg)}; of them {int((neg['abs_active_s'] > 0).sum())} with ABS active, "
                  f"{int((neg['emergency_s'] > 0).sum())} with time in the emergency mode (regen off), lowest "
                  f"{neg['recovery_pct'].min():.2f} % of E_k."]
    above = r[r["recovery_vs_bound_pct"] > 100.0] if "recovery_vs_bound_pct" in r else r.iloc[:0]
    if len(above):
        grade = (f"; grade {above['in.grade_pct'].min():.2f} to {above['in.grade_pct'].max():.2f} %"
                 if "in.grade_pct" in above else "")
        lines += ["", f"Rows recovering more than the recovery bound (recovery_vs_bound_pct > 100, the bound of "
                  f"host_sim/bound.c is meant to be an upper bound): {len(above)}, up to "
                  f"{above['recovery_vs_bound_pct'].max():.2f} %{grade}. Not an invariant of this report; "
                  f"left to the bound's owners."]
    if "in.grade_pct" in df and df["in.grade_pct"].nunique() > 1:
        lines += ["", "recovery_pct is over the kinetic energy at brake start only: on a descent the grade's "
                  "potential energy feeds the battery too (above 100 % where the demand is light), on a climb "
                  "the grade does part of the braking."]
    if n_ok < n:
        errs = df.loc[~ran, "error"].value_counts().head(5)
        lines += ["", "## Refused or failed scenarios", ""]
        lines += [f"- {cnt} x `{msg}`" for msg, cnt in errs.items()]
    lines += ["", "## Figures (by scenario's z and v0 at brake start)", ""]
    lines += [f"![{name}]({os.path.relpath(Path(figs_dir) / name, doc.parent)})\n\n{cap}\n" for name, cap in figs]
    lines += ["## Figures of the study", "",
              "| figure | min | median | max |", "|---|---|---|---|"]
    for col in ("recovery_pct", "recovery_vs_bound_pct", "stop_distance_m", "decel_mean_mps2", "abs_active_s",
                "soc_end", "energy_balance_error_pct"):
        if col in r:
            lines.append(f"| {col} | {_fmt(r[col].min())} | {_fmt(r[col].median())} | {_fmt(r[col].max())} |")
    write_atomic(doc, "\n".join(lines) + "\n")
    return holds
