"""Live decoded monitor of a CAN bus carrying dbc/brake.dbc.

  tools/can_monitor.py [-i socketcan -c vcan0 | -i lcm -c LCM_URL | --candump FILE]
                       [--key-file K [--fv-start F]]
                       [--lines] [--duration S] [--count N] [--summary-json FILE] [--log FILE.asc|.blf]

Every frame is decoded with cantools. A DBC message's DLC is checked; a protected one's CRC-8
and alive counter are checked like the firmware receiver does (firmware/e2e.c: wrong DLC, bad
CRC, repeated counter, jump above 4), and each verdict is counted per message. The link's sync
frames 0x7F0 / 0x7F1 are shown as LINK_SYNC_PLANT / LINK_SYNC_ECU (tick and session) unless
--hide-sync; other IDs outside the DBC are counted as unknown.
Output: a table redrawn every --refresh-s on a terminal (printed once at the end otherwise), or
one line per frame with --lines. It ends after --count frames, --duration seconds (bus time for
a candump file), at the end of a candump file, or on Ctrl-C; --summary-json then gets per
message the frame count, the error counts and the last valid decoded values (written atomically).
-i lcm reads the SIL's `--link lcm` bus on any host, without vcan (canlink.pycan_lcm; -c is
the URL given to sil --lcm-url). --log FILE writes every frame with python-can's writer for the
suffix (.asc, .blf, .csv, .log), put in place at the end like --summary-json (a device, FIFO or
symlink target in place, - for the summary is stdout).
A bad option or input file: one line on stderr, exit status 2.

With --key-file K every frame of a DBC message is first authenticated, as the keyed ECU does
(docs/SECURITY.md): one SecOC receiver per message, synchronised to --fv-start F (default 0, the
SIL's base), gives the verdict `auth` = ok, mac (a forgery: another key or a guessed MAC),
freshness (a replay of a genuine frame, or freshness exhausted) or unsecured (not a 16-byte
secured frame, e.g. a classic 8-byte one), counted per message. Only a frame that is ok goes on to
the E2E checks and the signal decode, over its 8-byte payload; a rejected one is dropped before
them, as the firmware drops it (its E2E verdict is `-`), so forgeries and replays move neither the
freshness nor the alive counter state. CAN FD frames (`ID##<flags><data>`) of a candump -L log
are read like classic ones.

The DBC describes the secured frames (16 bytes: payload, secoc_freshness, secoc_mac). Without
--key-file a 16-byte frame of a secured message is E2E-checked over its payload and decoded, its
trailer shown but not verified; an 8-byte frame (a run without a key file) is decoded as before.
The freshness synchronisation messages SECOC_SYNC_* are decoded like the others; with --key-file
each answer (SECOC_SYNC_RESP_NODES, SECOC_SYNC_RESP_VCU) is also verified against the latest
request of the other side seen on the bus (SECOC_SYNC_REQ_VCU, SECOC_SYNC_REQ_NODES), verdict
`auth` = ok, mac, no-request, stale, format or unknown (canlink.auth); an answer that is ok moves
that message's receiver to the answered freshness value, as the ECU's does, so the monitor
follows senders from their answers (started mid-run, or after a sender restarted with a higher
freshness) instead of failing every frame; a rejected answer changes nothing.
"""

from __future__ import annotations

import json
import math
import os
import signal
import string
import sys
import threading
import time
from pathlib import Path

from brakeutil import secoc
from brakeutil.files import OutputSet, cleanup_on_signal, write_atomic
from . import auth, e2e
from .bus import add_bus_args, open_bus, default_channel
from .cli import OneLineParser
from .dbc import DEFAULT_DBC, SYNC_IDS, Codec, FrameChecker, decode_sync, is_protected
from .errors import ToolError

PROG = "can_monitor"
LOG_SUFFIXES = (".asc", ".blf", ".csv", ".log")   # python-can writers (can.Logger picks by suffix)
ERROR_KINDS = (e2e.ERR_DLC, e2e.ERR_CRC, e2e.ERR_REPEATED, e2e.ERR_SEQUENCE)
CAN_ERR_FLAG = 0x20000000      # <linux/can.h>: error frame bit of a candump ID
EFF_MASK = 0x1FFFFFFF
EXAMPLES = """
examples:
  tools/can_monitor.py                                   # vcan0, live table, Ctrl-C ends
  tools/can_monitor.py --lines --count 100 --hide-sync   # 100 frames, one line each
  tools/can_monitor.py --candump dump.log --summary-json summary.json
  tools/can_monitor.py --key-file my.keys.toml --lines --hide-sync   # auth verdicts beside E2E
"""
NOT_CHECKED = "-"              # the E2E verdict of a frame dropped by authentication


class Entry:
    """What the monitor knows about one identifier."""

    def __init__(self, key: str, frame_id: int, name: str, kind: str, protected: bool, keyed: bool = False):
        self.key = key
        self.frame_id = frame_id
        self.name = name
        self.kind = kind              # "dbc", "sync" or "unknown"
        self.protected = protected
        self.count = 0
        self.errors = {k: 0 for k in ERROR_KINDS}
        self.auth = {k: 0 for k in auth.VERDICTS} if keyed else None   # --key-file's verdicts
        self.sync_auth: dict | None = None     # --key-file's verdicts of a synchronisation answer
        self.last: dict | None = None          # last valid frame's decoded values
        self.last_bad: dict | None = None      # last rejected frame: verdict and payload
        self.first_t: float | None = None
        self.last_t: float | None = None

    def rate_hz(self) -> float | None:
        if self.count < 2 or self.first_t is None or self.last_t is None or self.last_t <= self.first_t:
            return None
        return (self.count - 1) / (self.last_t - self.first_t)

    def summary(self) -> dict:
        out = {"id": self.frame_id, "kind": self.kind, "count": self.count}
        if self.kind == "dbc":
            out["protected"] = self.protected
            out["errors"] = dict(self.errors)
            out["errors"]["counter"] = self.errors[e2e.ERR_REPEATED] + self.errors[e2e.ERR_SEQUENCE]
            out["errors"]["total"] = sum(self.errors.values())
            out["last_bad"] = self.last_bad
            if self.auth is not None:
                out["auth"] = dict(self.auth)
            if self.sync_auth is not None:
                out["sync_auth"] = dict(self.sync_auth)
        out["last"] = self.last
        rate = self.rate_hz()
        out["rate_hz"] = round(rate, 3) if rate is not None else None
        return out


def _fmt_value(v) -> str:
    if isinstance(v, float):
        return str(int(v)) if v.is_integer() else f"{v:.6g}"
    return str(v)


class Monitor:
    """Counts and decodes frames; independent of where they come from."""

    def __init__(self, codec: Codec, hide_sync: bool = False, authenticator: auth.AuthChecker | None = None):
        self.codec = codec
        self.checker = FrameChecker(codec)
        self.auth = authenticator
        self.hide_sync = hide_sync
        self.entries: dict[str, Entry] = {}
        self.frames = 0
        self.error_frames = 0
        self.remote_frames = 0
        self.hidden_sync = 0
        self.t0: float | None = None

    def _entry(self, frame_id: int, extended: bool) -> Entry:
        key = f"0x{frame_id:08X}x" if extended else f"0x{frame_id:03X}"
        ent = self.entries.get(key)
        if ent is None:
            msg = None if extended else self.codec.by_id.get(frame_id)
            if msg is not None:
                ent = Entry(key, frame_id, msg.name, "dbc", is_protected(msg),
                            self.auth is not None and self.auth.keyed(frame_id))
                if self.auth is not None and frame_id in secoc.SYNC_REQ_OF_RESP:
                    ent.sync_auth = {k: 0 for k in auth.SYNC_VERDICTS}
            elif not extended and frame_id in SYNC_IDS:
                ent = Entry(key, frame_id, SYNC_IDS[frame_id], "sync", False)
            else:
                ent = Entry(key, frame_id, "unknown", "unknown", False)
            self.entries[key] = ent
        return ent

    def feed(self, t: float, frame_id: int, data: bytes, extended: bool = False, remote: bool = False,
             error: bool = False) -> tuple[Entry | None, str, str | None]:
        """Count one frame; returns its entry (None for error/remote/hidden frames), its E2E verdict
        and its authentication verdict (None when the frame is not authenticated)."""
        if self.t0 is None:
            self.t0 = t
        self.frames += 1
        if error:
            self.error_frames += 1
            return None, "error-frame", None
        if remote:
            self.remote_frames += 1
            return None, "remote", None
        if self.hide_sync and not extended and frame_id in SYNC_IDS:
            self.hidden_sync += 1
            return None, FrameChecker.SYNC, None
        ent = self._entry(frame_id, extended)
        ent.count += 1
        ent.first_t = t if ent.first_t is None else ent.first_t
        ent.last_t = t
        if ent.kind == "sync":
            ent.last = decode_sync(data)
            return ent, FrameChecker.SYNC, None
        if ent.kind == "unknown":
            ent.last = {"data": bytes(data).hex()}
            return ent, FrameChecker.UNKNOWN, None
        verdict_auth = None
        if self.auth is not None and frame_id in secoc.SYNC_RESP_OF_REQ:
            self.auth.sync_request(frame_id, data)
        elif ent.sync_auth is not None:
            verdict_auth, _, _ = self.auth.sync_answer(frame_id, data)
            ent.sync_auth[verdict_auth] += 1
            if verdict_auth != auth.OK:
                ent.last_bad = {"auth": verdict_auth, "data": bytes(data).hex()}
        elif ent.auth is not None:
            verdict_auth, payload = self.auth.check(frame_id, data)
            ent.auth[verdict_auth] += 1
            if verdict_auth != auth.OK:
                ent.last_bad = {"auth": verdict_auth, "data": bytes(data).hex()}
                return ent, NOT_CHECKED, verdict_auth
            data = payload
        verdict = self.checker.verdict(frame_id, data)
        if verdict == e2e.OK:
            ent.last = self.codec.decode(self.codec.by_id[frame_id], data)
        else:
            ent.errors[verdict] += 1
            ent.last_bad = {"verdict": verdict, "data": bytes(data).hex()}
            if verdict_auth is not None:
                ent.last_bad["auth"] = verdict_auth
        return ent, verdict, verdict_auth

    def line(self, t: float, ent: Entry, verdict: str, data: bytes, verdict_auth: str | None = None) -> str:
        """One frame's line: time, id, name, E2E verdict, with --key-file the auth verdict, values."""
        rel = t - (self.t0 or t)
        if ent.kind == "dbc" and verdict == e2e.OK:
            vals = " ".join(f"{k}={_fmt_value(v)}" for k, v in ent.last.items() if k != "crc8")
        elif ent.kind == "sync":
            vals = " ".join(f"{k}={v}" for k, v in ent.last.items())
        else:
            vals = f"data={bytes(data).hex()}"
        if self.auth is not None:
            return f"{rel:12.6f} {ent.key:>6} {ent.name:<18} {verdict:<8} {verdict_auth or '-':<9} {vals}"
        return f"{rel:12.6f} {ent.key:>6} {ent.name:<18} {verdict:<8} {vals}"

    def table(self, width: int = 160) -> str:
        keyed = self.auth is not None
        auth_head = f" {'mac':>5} {'fresh':>5} {'unsec':>5}" if keyed else ""
        head = (f"{'id':>6} {'message':<18} {'count':>8} {'Hz':>7} {'dlc':>5} {'crc':>5} {'rep':>5} {'seq':>5}"
                f"{auth_head}  last values")
        rows = [head, "-" * min(width, len(head) + 40)]
        for ent in sorted(self.entries.values(), key=lambda e: (e.kind != "dbc", e.frame_id)):
            rate = ent.rate_hz()
            errs = ("".join(f" {ent.errors[k]:>5}" for k in ERROR_KINDS) if ent.kind == "dbc"
                    else " " + f"{'-':>5} " * 3 + f"{'-':>5}")
            if keyed:
                errs += ("".join(f" {ent.auth[k]:>5}" for k in auth.VERDICTS if k != auth.OK) if ent.auth is not None
                         else f" {'-':>5}" * 3)
            last = ""
            if ent.last:
                last = " ".join(f"{k}={_fmt_value(v)}" for k, v in ent.last.items() if k != "crc8")
            row = (f"{ent.key:>6} {ent.name:<18} {ent.count:>8} {(f'{rate:.1f}' if rate else '-'):>7}{errs}  {last}")
            rows.append(row[:width])
        rows.append(f"frames {self.frames}, error frames {self.error_frames}, remote frames {self.remote_frames}"
                    + (f", sync frames hidden {self.hidden_sync}" if self.hide_sync else ""))
        return "\n".join(rows)

    def summary(self, source: str) -> dict:
        dbc = {e.name: e.summary() for e in self.entries.values() if e.kind == "dbc"}
        sync = {e.name: e.summary() for e in self.entries.values() if e.kind == "sync"}
        unknown = {e.key: e.count for e in self.entries.values() if e.kind == "unknown"}
        totals = {k: sum(m["errors"][k] for m in dbc.values()) for k in ERROR_KINDS}
        out = {"source": source, "dbc": self.codec.path, "frames": self.frames, "error_frames": self.error_frames,
               "remote_frames": self.remote_frames, "errors": totals}
        if self.auth is not None:
            out["auth"] = {k: sum(m["auth"][k] for m in dbc.values() if "auth" in m) for k in auth.VERDICTS}
            out["sync_auth"] = {k: sum(m["sync_auth"][k] for m in dbc.values() if "sync_auth" in m)
                                for k in auth.SYNC_VERDICTS}
        out.update({"messages": dict(sorted(dbc.items(), key=lambda kv: kv[1]["id"])),
                    "sync": sync, "sync_hidden": self.hidden_sync, "unknown_ids": dict(sorted(unknown.items())),
                    "unknown_frames": sum(unknown.values())})
        return out


def parse_candump_line(path: str, lineno: int, line: str):
    """(t, id, data, extended, remote, error) of one `candump -L` line, or None for a blank line."""
    parts = line.split()
    if not parts:
        return None
    bad = ToolError(f"{path}:{lineno}: not a candump -L line '(TIME) IF ID#DATA' ({line.strip()[:60]!r})")
    if len(parts) != 3 or not (parts[0].startswith("(") and parts[0].endswith(")")) or "#" not in parts[2]:
        raise bad
    try:
        t = float(parts[0][1:-1])
        id_s, data_s = parts[2].split("#", 1)
        raw_id = int(id_s, 16)
    except ValueError:
        raise bad from None
    if not math.isfinite(t):
        raise bad
    extended = len(id_s) == 8
    error = extended and bool(raw_id & CAN_ERR_FLAG)
    remote = data_s.upper().startswith("R")
    if data_s.startswith("#"):            # CAN FD: ID##<flags nibble><data>
        if len(data_s) < 2 or data_s[1] not in string.hexdigits:
            raise ToolError(f"{path}:{lineno}: CAN FD frame without its flags digit ({parts[2][:60]!r})")
        data_s = data_s[2:]
    data = b""
    if not remote:
        try:
            data = bytes.fromhex(data_s)
        except ValueError:
            raise ToolError(f"{path}:{lineno}: bad payload {data_s!r} (hex bytes expected)") from None
    return t, raw_id & EFF_MASK if extended else raw_id, data, extended, remote, error


def _write_json(path: str, obj: dict) -> None:
    write_atomic(Path(path), json.dumps(obj, indent=2, sort_keys=False) + "\n")


def build_parser() -> OneLineParser:
    ap = OneLineParser(prog="can_monitor.py", tool=PROG, description=__doc__.split("\n\n")[0],
                       epilog=__doc__.split("\n\n", 1)[1] + EXAMPLES)
    add_bus_args(ap)
    ap.add_argument("--candump", metavar="FILE", help="read a `candump -L` log instead of a live bus")
    ap.add_argument("--dbc", default=DEFAULT_DBC, metavar="FILE", help="CAN database (default dbc/brake.dbc)")
    ap.add_argument("--lines", action="store_true", help="one line per frame instead of the table")
    ap.add_argument("--hide-sync", action="store_true", help="hide the link's sync frames 0x7F0 / 0x7F1")
    ap.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    ap.add_argument("--count", type=int, metavar="N", help="stop after N frames")
    ap.add_argument("--refresh-s", type=float, default=0.5, metavar="S", help="table refresh period (0.5)")
    ap.add_argument("--summary-json", metavar="FILE", help="write the summary at the end (atomic)")
    ap.add_argument("--log", metavar="FILE.asc|FILE.blf",
                    help="also log every frame with python-can's writer for the suffix (.asc Vector ASCII, .blf "
                         "Vector binary, .csv, .log candump), put in place at the end (atomic)")
    ap.add_argument("--key-file", metavar="K", help="authenticate every DBC frame with the keys of K (SecOC)")
    ap.add_argument("--fv-start", type=int, default=0, metavar="F",
                    help="freshness base with --key-file: the first frame accepted is above F (default 0)")
    return ap


def _check_args(args) -> None:
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise ToolError(f"--duration: must be a positive number of seconds (got {args.duration})")
    if args.count is not None and args.count <= 0:
        raise ToolError(f"--count: must be a positive number of frames (got {args.count})")
    if not (math.isfinite(args.refresh_s) and args.refresh_s > 0):
        raise ToolError(f"--refresh-s: must be positive (got {args.refresh_s})")
    if args.summary_json:
        folder = os.path.dirname(os.path.abspath(args.summary_json))
        if not os.path.isdir(folder):
            raise ToolError(f"--summary-json {args.summary_json}: folder {folder} does not exist")
    if args.log:
        suffix = os.path.splitext(args.log)[1].lower()
        if suffix not in LOG_SUFFIXES:
            raise ToolError(f"--log {args.log}: unknown log format {suffix or '(no suffix)'} "
                            f"(known: {', '.join(LOG_SUFFIXES)})")
        folder = os.path.dirname(os.path.abspath(args.log))
        if not os.path.isdir(folder):
            raise ToolError(f"--log {args.log}: folder {folder} does not exist")


class FrameLog:
    """--log: python-can's writer for the file's suffix, on a temporary put in place by close()."""

    def __init__(self, path: str):
        import can
        self.outputs = OutputSet()
        self.tmp = self.outputs.tmp_for(path, suffix=os.path.splitext(path)[1].lower())
        self.writer = can.Logger(self.tmp)

    def add(self, t: float, fid: int, data: bytes, ext: bool, rem: bool, err: bool, channel=None) -> None:
        import can
        self.writer.on_message_received(can.Message(
            timestamp=t, arbitration_id=fid, is_extended_id=ext, is_remote_frame=rem, is_error_frame=err,
            data=data, dlc=len(data), is_fd=len(data) > 8, channel=channel))

    def close(self, keep: bool) -> None:
        self.writer.stop()
        if keep:
            self.outputs.commit()
        else:
            self.outputs.abort()


def run(args, out=sys.stdout, on_ready=None, stop: threading.Event | None = None) -> int:
    """The monitor; on_ready() is called once the bus is open (tests start injecting then)."""
    _check_args(args)
    args.channel = default_channel(args.interface, args.channel)
    flog = None
    try:
        if args.log:
            flog = FrameLog(args.log)
        rc = _run(args, out, on_ready, stop, flog)
    except BaseException:
        if flog is not None:
            flog.close(keep=False)
        raise
    if flog is not None:
        flog.close(keep=True)
    return rc


def _run(args, out, on_ready, stop, flog) -> int:
    codec = Codec.open(args.dbc)
    fv_start = auth.check_fv_start(args.fv_start, args.key_file)
    authenticator = None
    if args.key_file is not None:
        authenticator = auth.AuthChecker(auth.load_keys(args.key_file, codec.path), fv_start)
    mon = Monitor(codec, hide_sync=args.hide_sync, authenticator=authenticator)
    stop = stop or threading.Event()
    live_table = not args.lines and out.isatty()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, lambda *_: stop.set())

    def show(t, ent, verdict, verdict_auth, data):
        if args.lines and ent is not None:
            print(mon.line(t, ent, verdict, data, verdict_auth), file=out, flush=True)

    source = args.candump or f"{args.interface}:{args.channel}"
    try:
        if args.candump:
            try:
                fh = open(args.candump, encoding="utf-8", errors="replace")
            except OSError as exc:
                raise ToolError(f"--candump {args.candump}: cannot open ({exc.strerror})") from None
            with fh:
                if on_ready:
                    on_ready()
                for lineno, line in enumerate(fh, 1):
                    fr = parse_candump_line(args.candump, lineno, line)
                    if fr is None:
                        continue
                    t, fid, data, ext, rem, err = fr
                    if args.duration is not None and mon.t0 is not None and t - mon.t0 >= args.duration:
                        break
                    ent, verdict, verdict_auth = mon.feed(t, fid, data, ext, rem, err)
                    show(t, ent, verdict, verdict_auth, data)
                    if flog is not None:
                        flog.add(t, fid, data, ext, rem, err)
                    if (args.count is not None and mon.frames >= args.count) or stop.is_set():
                        break
        else:
            bus = open_bus(args.interface, args.channel)
            try:
                print(f"{PROG}: listening on {source} (Ctrl-C ends)", file=sys.stderr, flush=True)
                if on_ready:
                    on_ready()
                start = time.monotonic()
                next_draw = start
                while not stop.is_set():
                    now = time.monotonic()
                    if args.duration is not None and now - start >= args.duration:
                        break
                    wait = 0.1 if args.duration is None else max(0.0, min(0.1, start + args.duration - now))
                    msg = bus.recv(timeout=wait)
                    if msg is not None:
                        ent, verdict, verdict_auth = mon.feed(msg.timestamp, msg.arbitration_id, bytes(msg.data),
                                                              msg.is_extended_id, msg.is_remote_frame,
                                                              msg.is_error_frame)
                        show(msg.timestamp, ent, verdict, verdict_auth, bytes(msg.data))
                        if flog is not None:
                            flog.add(msg.timestamp, msg.arbitration_id, bytes(msg.data), msg.is_extended_id,
                                     msg.is_remote_frame, msg.is_error_frame, msg.channel)
                        if args.count is not None and mon.frames >= args.count:
                            break
                    if live_table and time.monotonic() >= next_draw:
                        out.write("\x1b[H\x1b[2J" + mon.table() + "\n")
                        out.flush()
                        next_draw = time.monotonic() + args.refresh_s
            finally:
                bus.shutdown()
    except KeyboardInterrupt:
        pass            # Ctrl-C ends the run; the summary follows
    if not args.lines:
        if live_table:
            out.write("\x1b[H\x1b[2J")
        print(mon.table(), file=out, flush=True)
    summary = mon.summary(source)
    if args.summary_json:
        _write_json(args.summary_json, summary)
    e = summary["errors"]
    print(f"{PROG}: {summary['frames']} frames, {len(summary['messages'])} DBC messages, "
          f"errors dlc {e['dlc']} crc {e['crc']} repeated {e['repeated']} sequence {e['sequence']}, "
          f"unknown {summary['unknown_frames']}"
          + (", auth ok {ok} mac {mac} freshness {freshness} unsecured {unsecured}".format(**summary["auth"])
             if "auth" in summary else "")
          + (", sync answers ok {ok} mac {mac} no-request {no-request} stale {stale}".format(**summary["sync_auth"])
             if "sync_auth" in summary else ""), file=sys.stderr)
    return 0


def main(argv=None, out=sys.stdout, on_ready=None, stop=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if threading.current_thread() is threading.main_thread():
        cleanup_on_signal((signal.SIGHUP,))     # Ctrl-C and SIGTERM end the run normally: outputs committed
    try:
        return run(args, out=out, on_ready=on_ready, stop=stop)
    except ToolError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return exc.exit_code


if __name__ == "__main__":
    sys.exit(main())
