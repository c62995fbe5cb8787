"""Convert an lcm-logger log of the SIL's LCM link to CSV and PNG plots.

  tools/lcm_log_csv.py LOG [--out FILE.csv | --out-dir DIR] [--mf4 FILE.mf4 [--calib FILE.toml]]
                       [--plot SIGNAL[,SIGNAL...] ...]

Reads the event log (recorded with `lcm-logger --lcm-url=URL LOG` while `sil --link lcm
--lcm-url URL` runs), decodes every brakelink_can_bundle_t on BRAKE_PLANT_TX (plant -> ECU) and
BRAKE_ECU_TX (ECU -> plant) without the LCM library (tools/canlink/lcmlog.py; the type and its
fingerprint come from lcm/brake_link.lcm), and decodes each CAN frame with dbc/brake.dbc.
Every frame becomes one row: time_s (log time since the first event), tick, session, channel,
id, message, dlc, e2e, data_hex and the signal values (physical units). e2e is the firmware
receiver's verdict: ok, dlc, crc, repeated or sequence for a DBC message (ok or dlc for the
unprotected diagnostics; over the 8-byte payload of a 16-byte secured frame, whose SecOC trailer
is in data_hex but not verified), unknown for an ID outside the DBC; each (session, channel) is checked
as its own sequence. A bundle that repeats the previous tick of its channel (the plant re-sends
after 200 ms, the ECU answers a repeat again) is dropped unless --keep-repeats; the end marker
(tick -1) and other channels (LCM_SELF_TEST ...) are skipped.
--out FILE.csv writes one CSV with the union of all signal columns (empty where a message has
no such signal); --out-dir DIR writes DIR/<MESSAGE>.csv per message (and unknown.csv).
Plots (PNG, against sim time = tick x --tick-ms): by default demand (DRIVER_DEMAND
master_cyl_pressure_kPa, VCU_STATUS force_demand_N), motor torque requests and hydraulic
pressure requests; each --plot gives one figure of the listed signals instead (NAME or
MESSAGE.NAME), one panel per unit. They go beside the CSV (FILE_<plot>.png) or into DIR
(<plot>.png), or into --plot-dir; --no-plot skips them.
--mf4 FILE.mf4 writes ASAM MDF 4 through asammdf: one channel group per DBC message with
MESSAGE.tick, MESSAGE.session and MESSAGE.<signal> channels (the DBC's units) over the CSV's
time_s, for every frame whose signals decode; --calib names the calibration source of the run in
the header (vehicle name and source hash).
A bad or truncated log: one line naming the file, the event and its byte offset, exit status
2, and no output at all (everything is written to temporary files and put in place at the end:
a file renamed, a device, FIFO or symlink target written in place; --out - is stdout, without
plots unless --plot-dir; SIGINT, SIGTERM and SIGHUP remove the temporaries).
"""

from __future__ import annotations

import csv
import math
import os
import re
import sys

from brakeutil.files import OutputSet, cleanup_on_signal, is_stdout

from . import e2e
from .cli import OneLineParser
from .dbc import DEFAULT_DBC, Codec, FrameChecker, is_protected, lengths, payload_signals
from .errors import ToolError
from .lcmlog import BUNDLE_TYPE, CH_ECU, CH_PLANT, DEFAULT_LCM_TYPES, bundle_decoder, read_events

PROG = "lcm_log_csv"
FIXED = ("time_s", "tick", "session", "channel", "id", "message", "dlc", "e2e", "data_hex")
PER_MSG_FIXED = ("time_s", "tick", "session", "channel", "dlc", "e2e", "data_hex")
DEFAULT_PLOTS = (
    ("demand", ("DRIVER_DEMAND.master_cyl_pressure_kPa", "VCU_STATUS.force_demand_N")),
    ("motor_torque_requests", ("VCU_MOTOR_REQ.motor_torque_front_mNm", "VCU_MOTOR_REQ.motor_torque_rear_mNm")),
    ("hyd_pressure_requests", ("VCU_HYD_REQ.hyd_pressure_front_kPa", "VCU_HYD_REQ.hyd_pressure_rear_kPa")),
)
EXAMPLES = """
examples:
  lcm-logger --lcm-url='udpm://239.255.76.67:7667?ttl=0' run.lcmlog &
  build/host/sil --link lcm --lcm-url 'udpm://239.255.76.67:7667?ttl=0' --brake-z 0.2 --ramp-s 0
  kill -INT %1
  tools/lcm_log_csv.py run.lcmlog --out run.csv          # run.csv, run_demand.png, ...
  tools/lcm_log_csv.py run.lcmlog --out-dir run/ --plot VCU_DIAG_FORCES.force_regen_front_N,force_hyd_front_N
"""


def build_parser() -> OneLineParser:
    ap = OneLineParser(prog="lcm_log_csv.py", tool=PROG, description=__doc__.split("\n\n")[0],
                       epilog=__doc__.split("\n\n", 1)[1] + EXAMPLES)
    ap.add_argument("log", help="lcm-logger event log")
    out = ap.add_mutually_exclusive_group()
    out.add_argument("--out", metavar="FILE.csv", help="one CSV of every frame (- : stdout)")
    out.add_argument("--out-dir", metavar="DIR", help="one CSV per message in DIR")
    ap.add_argument("--mf4", metavar="FILE.mf4",
                    help="ASAM MDF 4 (asammdf): one channel group per DBC message, its signals with the DBC's "
                         "units, time_s as the CSV's (with or without --out / --out-dir)")
    ap.add_argument("--calib", metavar="FILE.toml",
                    help="with --mf4: the calibration source the run used, named in the MDF header (vehicle "
                         "name and source hash, the first 32 bits of the file's SHA-256, as brake_calib_t)")
    ap.add_argument("--plot", action="append", metavar="SIGNAL[,SIGNAL...]",
                    help="one figure of these signals (repeatable; default: demand, torque and pressure requests)")
    ap.add_argument("--plot-dir", metavar="DIR", help="folder of the plots (default: beside the CSV / --out-dir)")
    ap.add_argument("--no-plot", action="store_true", help="write no plots")
    ap.add_argument("--channel", action="append", metavar="CH",
                    help=f"LCM channel to convert (repeatable; default {CH_PLANT} and {CH_ECU})")
    ap.add_argument("--keep-repeats", action="store_true", help="keep bundles that repeat their channel's last tick")
    ap.add_argument("--tick-ms", type=float, default=5.0, metavar="MS",
                    help="control tick for the plots' time axis (5, the DBC cycle time)")
    ap.add_argument("--dbc", default=DEFAULT_DBC, metavar="FILE", help="CAN database (default dbc/brake.dbc)")
    ap.add_argument("--lcm-types", default=DEFAULT_LCM_TYPES, metavar="FILE",
                    help="LCM types (default lcm/brake_link.lcm)")
    return ap


class Outputs(OutputSet):
    """The converter's files, put in place together at the end (brakeutil.files: a file
    atomically, a device, FIFO or "-" in place)."""

    def open_csv(self, final: str):
        return csv.writer(self.open_text(final, newline=""))


def resolve_signal(codec: Codec, spec: str, where: str):
    """(message, signal) of NAME or MESSAGE.NAME; ToolError for an unknown or ambiguous name."""
    spec = spec.strip()
    if "." in spec:
        mname, sname = spec.split(".", 1)
        msg = codec.message(mname, where)
        for s in msg.signals:
            if s.name == sname:
                return msg, s
        raise ToolError(f"{where} {spec}: {mname} has no signal {sname}")
    hits = [(m, s) for m in codec.db.messages for s in m.signals if s.name == spec]
    if not hits:
        raise ToolError(f"{where} {spec}: no such signal in {codec.path}")
    if len(hits) > 1:
        raise ToolError(f"{where} {spec}: ambiguous, give one of "
                        f"{', '.join(f'{m.name}.{s.name}' for m, s in hits)}")
    return hits[0]


def plot_specs(args, codec: Codec) -> list[tuple[str, list]]:
    if args.no_plot:
        return []
    if not args.plot:
        return [(name, [resolve_signal(codec, s, "--plot") for s in sigs]) for name, sigs in DEFAULT_PLOTS]
    out = []
    for spec in args.plot:
        sigs = [resolve_signal(codec, s, "--plot") for s in spec.split(",") if s.strip()]
        if not sigs:
            raise ToolError(f"--plot {spec!r}: no signal named")
        names = [s.name for _, s in sigs]
        if len(set(names)) < len(names):
            names = [f"{m.name}.{s.name}" for m, s in sigs]
        name = "+".join(names)
        out.append((re.sub(r"[^A-Za-z0-9_.+-]", "_", name), sigs))
    return out


def _cell(v) -> str:
    if isinstance(v, float):
        return str(int(v)) if v.is_integer() else repr(v)
    return str(v)


def _check_paths(args) -> None:
    if not (args.out or args.out_dir or args.mf4):
        raise ToolError("--out: give --out FILE.csv, --out-dir DIR or --mf4 FILE.mf4")
    if args.calib and not args.mf4:
        raise ToolError("--calib: needs --mf4")
    if args.mf4 and args.out and args.mf4 == args.out:
        raise ToolError("--mf4: same file as --out")
    if args.out and not is_stdout(args.out):
        folder = os.path.dirname(os.path.abspath(args.out))
        if not os.path.isdir(folder):
            raise ToolError(f"--out {args.out}: folder {folder} does not exist")
    if args.out_dir:
        parent = os.path.dirname(os.path.abspath(args.out_dir.rstrip("/")))
        if os.path.exists(args.out_dir) and not os.path.isdir(args.out_dir):
            raise ToolError(f"--out-dir {args.out_dir}: exists and is not a folder")
        if not os.path.isdir(parent):
            raise ToolError(f"--out-dir {args.out_dir}: folder {parent} does not exist")
    if args.plot_dir and not os.path.isdir(args.plot_dir):
        raise ToolError(f"--plot-dir {args.plot_dir}: not a folder")
    if not (math.isfinite(args.tick_ms) and args.tick_ms > 0):
        raise ToolError(f"--tick-ms: must be positive (got {args.tick_ms})")


def convert(args, outputs: Outputs) -> dict:
    _check_paths(args)
    codec = Codec.open(args.dbc)
    decoder = bundle_decoder(args.lcm_types)
    plots = plot_specs(args, codec)
    channels = args.channel or [CH_PLANT, CH_ECU]
    all_signals: list[str] = []
    for m in codec.db.messages:
        for s in payload_signals(m):          # the SecOC trailer is in data_hex
            if s.name not in all_signals:
                all_signals.append(s.name)
    if args.out_dir:
        os.makedirs(args.out_dir, exist_ok=True)
    writers: dict[str, object] = {}
    # --mf4: per DBC message, time_s, tick, session and its payload signals, rows in log order
    mf4_groups: dict[str, tuple[list, dict[str, list]]] = {}
    mf4_units: dict[str, str] = {}

    def mf4_row(msg, time_s: float, tick: int, session: int, values: dict) -> None:
        group = mf4_groups.get(msg.name)
        if group is None:
            names = [f"{msg.name}.tick", f"{msg.name}.session"] + [f"{msg.name}.{s.name}" for s in payload_signals(msg)]
            group = mf4_groups[msg.name] = ([], {n: [] for n in names})
            for sig in payload_signals(msg):
                mf4_units[f"{msg.name}.{sig.name}"] = sig.unit or ""
            mf4_units[f"{msg.name}.tick"] = mf4_units[f"{msg.name}.session"] = ""
        times, cols = group
        times.append(time_s)
        cols[f"{msg.name}.tick"].append(tick)
        cols[f"{msg.name}.session"].append(session)
        for sig in payload_signals(msg):
            cols[f"{msg.name}.{sig.name}"].append(float(values[sig.name]) if sig.name in values else math.nan)

    def writer(msg):
        """The CSV writer of msg's rows (None: an ID outside the DBC), header written on first use."""
        key = "" if args.out else (msg.name if msg is not None else "unknown")
        w = writers.get(key)
        if w is None:
            if args.out:
                w = outputs.open_csv(args.out)
                w.writerow(list(FIXED) + all_signals)
            else:
                w = outputs.open_csv(os.path.join(args.out_dir, f"{key}.csv"))
                cols = [s.name for s in payload_signals(msg)] if msg is not None else ["id"]
                w.writerow(list(PER_MSG_FIXED) + cols)
            writers[key] = w
        return w

    plotted = {(m.frame_id, s.name) for _, sigs in plots for m, s in sigs}
    series: dict[tuple[int, str], dict[int, tuple[list, list]]] = {k: {} for k in plotted}
    checkers: dict[tuple[int, str], FrameChecker] = {}
    last_tick: dict[str, tuple[int, int]] = {}
    sessions: list[int] = []
    stats = {"events": 0, "bundles": 0, "repeats_dropped": 0, "repeats_kept": 0, "end_markers": 0,
             "other_channel_events": 0, "ticks_missing": 0, "frames": 0, "e2e": {}}
    t0 = None
    tick_s = args.tick_ms / 1000.0
    for index, ev in enumerate(read_events(args.log)):
        stats["events"] += 1
        if t0 is None:
            t0 = ev.timestamp_us
        if ev.channel not in channels:
            stats["other_channel_events"] += 1
            continue
        try:
            b = decoder.decode(BUNDLE_TYPE, ev.data)
        except ValueError as exc:
            raise ToolError(f"{args.log}: event {index} at byte {ev.offset}: channel {ev.channel}: "
                            f"not a {BUNDLE_TYPE} ({exc})") from None
        session, tick = b["session"], b["tick"]
        if tick == -1:
            stats["end_markers"] += 1
            continue
        if last_tick.get(ev.channel) == (session, tick):
            if not args.keep_repeats:
                stats["repeats_dropped"] += 1
                continue
            stats["repeats_kept"] += 1
        prev = last_tick.get(ev.channel)
        if prev is not None and prev[0] == session and tick > prev[1] + 1:
            stats["ticks_missing"] += tick - prev[1] - 1      # lost by the logger, or not sent
        last_tick[ev.channel] = (session, tick)
        stats["bundles"] += 1
        if session not in sessions:
            sessions.append(session)
        chk = checkers.get((session, ev.channel))
        if chk is None:
            chk = checkers[(session, ev.channel)] = FrameChecker(codec)
        time_s = (ev.timestamp_us - t0) / 1e6
        for fr in b["frames"]:
            stats["frames"] += 1
            fid, dlc = fr["id"], fr["dlc"]
            payload = fr["data"][:max(0, min(len(fr["data"]), dlc))]   # 0..8, or 16: a secured frame
            msg = codec.by_id.get(fid)
            verdict = chk.verdict(fid, payload) if 0 <= dlc <= len(fr["data"]) else e2e.ERR_DLC
            if verdict == FrameChecker.SYNC:
                verdict = FrameChecker.UNKNOWN        # sync frames never travel over LCM
            stats["e2e"][verdict] = stats["e2e"].get(verdict, 0) + 1
            values = {}
            if msg is not None and len(payload) in lengths(msg):
                values = codec.decode(msg, payload)
            head = [f"{time_s:.6f}", tick, session, ev.channel]
            tail = [dlc, verdict, payload.hex()]
            if args.mf4 and values:
                mf4_row(msg, float(head[0]), tick, session, values)
            if not (args.out or args.out_dir):
                pass
            elif args.out:
                row = head + [f"0x{fid:03X}", msg.name if msg is not None else "unknown"] + tail
                row += [_cell(values[n]) if n in values else "" for n in all_signals]
                writer(msg).writerow(row)
            else:
                row = head + tail
                if msg is not None:
                    row += [_cell(values[s.name]) if s.name in values else "" for s in payload_signals(msg)]
                else:
                    row.append(f"0x{fid:03X}")
                writer(msg).writerow(row)
            if values and (verdict == e2e.OK or not is_protected(msg)) and verdict != e2e.ERR_DLC:
                for sname, v in values.items():
                    key = (fid, sname)
                    if key in series:
                        xs, ys = series[key].setdefault(session, ([], []))
                        xs.append(tick * tick_s)
                        ys.append(float(v))
    if stats["bundles"] == 0:
        raise ToolError(f"{args.log}: no {BUNDLE_TYPE} bundle on {', '.join(channels)} "
                        f"({stats['events']} events)")
    stats["sessions"] = len(sessions)
    stats["plots"] = write_plots(args, plots, series, sessions, outputs)
    if args.mf4:
        write_mf4(args, mf4_groups, mf4_units, len(sessions), outputs)
    return stats


def _calib_identity(path: str) -> dict[str, str]:
    """Vehicle name and source hash of a calibration source (the generator's rule: the first 32 bits
    of the file's SHA-256, brake_calib_t.source_hash)."""
    import hashlib
    import tomllib
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise ToolError(f"--calib {path}: cannot read ({exc.strerror})") from None
    try:
        name = tomllib.loads(raw.decode("utf-8"))["vehicle"]["name"]
        if isinstance(name, dict):          # the sources' {value = ..., why = ...} form
            name = name["value"]
    except (UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError, TypeError):
        raise ToolError(f"--calib {path}: vehicle.name: not a calibration source (TOML with [vehicle] name)") from None
    return {"vehicle": str(name), "calib_source_hash": hashlib.sha256(raw).hexdigest()[:8], "calib_source": path}


def write_mf4(args, groups, units, n_sessions: int, outputs: Outputs) -> None:
    from brakeutil.mf4 import write_groups
    props = {"tool": PROG, "lcm_log": args.log, "dbc": args.dbc, "sessions": str(n_sessions)}
    if args.calib:
        props.update(_calib_identity(args.calib))
    tmp = outputs.tmp_for(args.mf4, suffix=".mf4")
    write_groups(tmp, [(name, times, cols) for name, (times, cols) in groups.items()],
                 f"LCM link frames of {os.path.basename(args.log)}", props, units=units)


def write_plots(args, plots, series, sessions, outputs: Outputs) -> list[str]:
    if not plots:
        return []
    if not args.plot_dir and (not (args.out or args.out_dir) or (args.out and is_stdout(args.out))):
        if args.plot:
            raise ToolError("--plot: with no CSV file to put them beside, give --plot-dir")
        return []
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if args.plot_dir:
        folder, prefix = args.plot_dir, ""
    elif args.out_dir:
        folder, prefix = args.out_dir, ""
    else:
        folder = os.path.dirname(os.path.abspath(args.out))
        prefix = os.path.splitext(os.path.basename(args.out))[0] + "_"
    written = []
    for name, sigs in plots:
        if not any(series[(m.frame_id, s.name)] for m, s in sigs):
            print(f"{PROG}: note: no data for plot {name} ({', '.join(f'{m.name}.{s.name}' for m, s in sigs)}); "
                  f"not written", file=sys.stderr)
            continue
        units: list[str] = []
        for _, s in sigs:
            u = s.unit or "-"
            if u not in units:
                units.append(u)
        fig, axes = plt.subplots(len(units), 1, figsize=(9, 2.6 + 2.2 * len(units)), sharex=True, squeeze=False)
        for m, s in sigs:
            ax = axes[units.index(s.unit or "-")][0]
            for k, session in enumerate(sessions):
                data = series[(m.frame_id, s.name)].get(session)
                if not data:
                    continue
                label = f"{m.name}.{s.name}" + (f" (session {k + 1})" if len(sessions) > 1 else "")
                ax.plot(data[0], data[1], label=label, linewidth=1.0)
        for u, row in zip(units, axes):
            row[0].set_ylabel(u)
            row[0].grid(True, alpha=0.3)
            row[0].legend(loc="best", fontsize=8)
        axes[-1][0].set_xlabel(f"sim time = tick x {args.tick_ms:g} ms (s)")
        axes[0][0].set_title(f"{os.path.basename(args.log)}: {name}")
        fig.tight_layout()
        final = os.path.join(folder, f"{prefix}{name}.png")
        tmp = outputs.tmp_for(final)
        fig.savefig(tmp, dpi=100, format="png")
        plt.close(fig)
        written.append(final)
    return written


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    cleanup_on_signal()
    outputs = Outputs()
    try:
        stats = convert(args, outputs)
        written = outputs.commit()
    except ToolError as exc:
        outputs.abort()
        print(f"{PROG}: {exc}", file=sys.stderr)
        return exc.exit_code
    except BaseException:
        outputs.abort()
        raise
    e = stats["e2e"]
    verdicts = ", ".join(f"{k} {e[k]}" for k in sorted(e))
    print(f"{PROG}: {args.log}: {stats['events']} events, {stats['bundles']} bundles in {stats['sessions']} "
          f"session(s) ({stats['repeats_dropped']} repeats dropped, {stats['end_markers']} end markers, "
          f"{stats['other_channel_events']} other-channel events, {stats['ticks_missing']} ticks missing), "
          f"{stats['frames']} frames (e2e: {verdicts}); "
          f"wrote {len(written)} files", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
