"""Send dbc/brake.dbc frames onto a CAN bus, correct or with a fault, for fault tests.

  tools/can_inject.py --msg NAME [--set SIGNAL=VALUE ...] [--fault KIND]
                      [--key-file K [--fv-start F] [--attack MODE [--attack-only]]]
                      [--period-ms P] [--count N] [--interface socketcan --channel vcan0]

A message is given by its DBC name and its signals by physical value (a VAL_ name such as
mode=normal works too); signals not set are 0 (or the range minimum if 0 is outside). A
protected message gets a correct CRC-8 and an alive counter counting up from --counter-start,
unless a fault is asked for:
  bad-crc           every frame's CRC byte inverted (a receiver counts one CRC error per frame)
  stale-counter     every frame with the counter --counter-start (the first is taken, every
                    later one is a repeated counter)
  wrong-dlc         every frame cut to --dlc bytes (default 7; one DLC error per frame)
  unknown-id-flood  per period, one 8-byte frame on each of --flood-ids (default 0x700-0x707,
                    the IDs of `sil --link-fault unknown-ids`), plus the good --msg frame if given
--count N frames (periods) are sent, --period-ms apart (default: the message's DBC cycle time);
--count 0 sends until Ctrl-C. --echo prints each frame sent as a `candump -L` line.

With --key-file K (tools/secoc_keys.py generate K writes one) every frame of a DBC message is
sent secured, as the SIL's links send them with `sil --key-file K` (docs/SECURITY.md): 16 bytes
(payload, freshness low 16 bits, 48-bit CMAC with the message's key) in a CAN FD frame with bit
rate switch; freshness counts from --fv-start F (default 0, the SIL's base: first frame F + 1).
A --fault wrong-dlc frame and the --flood-ids frames go unsecured, and so do the freshness
synchronisation messages SECOC_SYNC_* (CAN FD, not keyed: an answer's MAC is in its signals). Attacker modes (--attack,
need --key-file and --msg, no --fault), each frame of the attacker just before the genuine frame
of every period, so a receiver is seen to drop the one and stay synchronised for the other:
  nokey     a guessed MAC (48 random bits) with the freshness value the genuine frame carries
  wrongkey  secured with another key (the message's with every bit flipped), same freshness
  replay    the first genuine frame sent, recorded, sent again after every genuine frame
The attacker's payload is the genuine one (the --set values, same alive counter), so its E2E is
right and only authentication can tell it. --attack-only leaves the genuine frames out (replay
still sends its first one, to record it); the nokey/wrongkey freshness stays F + 1 then, the value
a receiver that dropped every forgery expects.
A bad option, an unknown message or signal, or a value outside the DBC range: one line on
stderr naming it, exit status 2, nothing sent.
"""

from __future__ import annotations

import math
import secrets
import sys
import time

from brakeutil import secoc

from . import auth, e2e
from .bus import add_bus_args, open_bus, default_channel
from .cli import OneLineParser
from .dbc import DEFAULT_DBC, SECOC_SYNC_IDS, SYNC_IDS, Codec, is_protected, payload_length
from .errors import ToolError

PROG = "can_inject"
FAULTS = ("none", "bad-crc", "stale-counter", "wrong-dlc", "unknown-id-flood")
ATTACKS = ("nokey", "wrongkey", "replay")
DEFAULT_FLOOD_IDS = tuple(range(0x700, 0x708))
DEFAULT_PERIOD_MS = 5.0
EXAMPLES = """
examples:
  tools/can_inject.py --msg BMS_LIMITS --set bms_charge_power_limit_W=30000 \\
                      --set bms_charge_current_limit_mA=150000 --count 200
  tools/can_inject.py --msg BMS_LIMITS --fault bad-crc --count 3 --period-ms 5
  tools/can_inject.py --fault unknown-id-flood --count 100 --period-ms 1
  tools/secoc_keys.py generate my.keys.toml
  tools/can_inject.py --msg DRIVER_DEMAND --set brake_pedal_permille=300 --key-file my.keys.toml --count 200
  tools/can_inject.py --msg DRIVER_DEMAND --key-file my.keys.toml --attack wrongkey --count 200
  tools/can_inject.py --msg BMS_LIMITS --key-file my.keys.toml --fv-start 1000 --attack replay --count 50
"""


def build_parser() -> OneLineParser:
    ap = OneLineParser(prog="can_inject.py", tool=PROG, description=__doc__.split("\n\n")[0],
                       epilog=__doc__.split("\n\n", 1)[1] + EXAMPLES)
    add_bus_args(ap)
    ap.add_argument("--dbc", default=DEFAULT_DBC, metavar="FILE", help="CAN database (default dbc/brake.dbc)")
    ap.add_argument("--msg", metavar="NAME", help="DBC message to send (e.g. BMS_LIMITS)")
    ap.add_argument("--set", action="append", default=[], metavar="SIGNAL=VALUE",
                    help="a signal's physical value (repeatable)")
    ap.add_argument("--fault", choices=FAULTS, default="none", help="fault mode (default none)")
    ap.add_argument("--period-ms", type=float, metavar="P",
                    help="time between frames (default: the message's cycle time, else 5)")
    ap.add_argument("--count", type=int, default=1, metavar="N", help="frames (periods) to send; 0 = until Ctrl-C")
    ap.add_argument("--counter-start", type=int, default=0, metavar="C", help="first alive counter 0..15 (0)")
    ap.add_argument("--dlc", type=int, default=7, metavar="N", help="payload length for --fault wrong-dlc (7)")
    ap.add_argument("--flood-ids", metavar="ID,...",
                    help="IDs for --fault unknown-id-flood, comma separated (default 0x700-0x707)")
    ap.add_argument("--key-file", metavar="K", help="send secured 16-byte CAN FD frames with the keys of K")
    ap.add_argument("--fv-start", type=int, default=0, metavar="F",
                    help="freshness base with --key-file: the first frame carries F + 1 (default 0)")
    ap.add_argument("--attack", choices=ATTACKS, help="attacker's frame before every genuine one (needs --key-file)")
    ap.add_argument("--attack-only", action="store_true", help="with --attack: leave the genuine frames out")
    ap.add_argument("--echo", action="store_true", help="print each frame sent as a candump -L line")
    return ap


def parse_sets(items: list[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name or not value.strip():
            raise ToolError(f"--set {item}: expected SIGNAL=VALUE")
        if name in out:
            raise ToolError(f"--set {name}: given twice")
        out[name] = value
    return out


def parse_flood_ids(text: str | None, codec: Codec) -> tuple[int, ...]:
    if text is None:
        return DEFAULT_FLOOD_IDS
    ids = []
    for part in text.split(","):
        try:
            fid = int(part.strip(), 0)
        except ValueError:
            raise ToolError(f"--flood-ids: {part.strip()!r} is not an identifier (e.g. 0x700)") from None
        if not 0 <= fid <= 0x7FF:
            raise ToolError(f"--flood-ids: {part.strip()} is not an 11-bit identifier")
        if fid in codec.by_id or fid in SYNC_IDS:
            what = codec.by_id[fid].name if fid in codec.by_id else SYNC_IDS[fid]
            raise ToolError(f"--flood-ids: 0x{fid:03X} is {what}, not an unknown ID")
        ids.append(fid)
    return tuple(ids)


class Plan:
    """The frames of each period, computed before anything is sent."""

    def __init__(self, args, codec: Codec):
        self.codec = codec
        self.fault = args.fault
        self.msg = codec.message(args.msg) if args.msg else None
        if self.msg is None and self.fault != "unknown-id-flood":
            raise ToolError("--msg: required (except for --fault unknown-id-flood)")
        if self.msg is None and args.set:
            raise ToolError("--set: needs --msg")
        if self.fault in ("bad-crc", "stale-counter") and not is_protected(self.msg):
            raise ToolError(f"--fault {self.fault}: {self.msg.name} carries no CRC and alive counter")
        if not 0 <= args.counter_start <= 15:
            raise ToolError(f"--counter-start: must be 0..15 (got {args.counter_start})")
        if self.fault == "wrong-dlc" and not (0 <= args.dlc <= 8 and args.dlc != payload_length(self.msg)):
            raise ToolError(f"--dlc: must be 0..8 and not {self.msg.name}'s {payload_length(self.msg)} "
                            f"(got {args.dlc})")
        if args.count < 0:
            raise ToolError(f"--count: must be >= 0 (got {args.count})")
        self.values = parse_sets(args.set)
        self.counter_start = args.counter_start
        self.dlc = args.dlc
        self.flood_ids = parse_flood_ids(args.flood_ids, codec) if self.fault == "unknown-id-flood" else ()
        period = args.period_ms
        if period is None:
            period = float(self.msg.cycle_time) if self.msg is not None and self.msg.cycle_time else DEFAULT_PERIOD_MS
        if not (math.isfinite(period) and period >= 0):
            raise ToolError(f"--period-ms: must be >= 0 (got {period})")
        self.period_s = period / 1000.0
        self.notes: list[str] = []
        if self.msg is not None:
            self.notes = codec.encode(self.msg, self.values, 0).notes   # range errors before sending
        self.attack = args.attack
        self.attack_only = args.attack_only
        if self.attack is not None:
            if args.key_file is None:
                raise ToolError(f"--attack {self.attack}: needs --key-file (the genuine receivers' keys)")
            if self.msg is None:
                raise ToolError(f"--attack {self.attack}: needs --msg")
            if self.fault != "none":
                raise ToolError(f"--attack {self.attack}: not with --fault {self.fault}")
            if self.msg.frame_id in SECOC_SYNC_IDS:
                raise ToolError(f"--attack {self.attack}: {self.msg.name} is not a secured message")
        elif self.attack_only:
            raise ToolError("--attack-only: needs --attack")
        self.fv_start = auth.check_fv_start(args.fv_start, args.key_file, args.count)
        self.sender = None          # the genuine sender of --msg with --key-file
        self.key = None
        self.recorded = None        # --attack replay: the first genuine frame
        if args.key_file is not None:
            keys = auth.load_keys(args.key_file, codec.path)
            if self.msg is not None and self.msg.frame_id in keys:     # not the SECOC_SYNC_* messages
                self.key = keys[self.msg.frame_id]
                self.sender = secoc.Sender(self.key)
                self.sender.sync(self.fv_start)
        self.forged = 0

    def _forgery(self, frame_id: int, payload: bytes) -> bytes:
        """The attacker's frame of this period (--attack nokey / wrongkey / replay)."""
        fv = self.sender.last_fv + 1                 # what the next genuine frame carries
        if self.attack == "nokey":
            return payload + (fv & secoc.FV_TX_MASK).to_bytes(secoc.FV_TX_BITS // 8, "big") + \
                secrets.token_bytes(secoc.MAC_TX_BITS // 8)
        if self.attack == "wrongkey":
            return secoc.protect(auth.wrong_key(self.key), frame_id, payload, fv)
        return self.recorded

    def frames(self, k: int) -> list[tuple[int, bytes]]:
        """(id, data) of period k: the payload, or with --key-file the secured frame, and the attacker's."""
        out = []
        if self.msg is not None:
            counter = self.counter_start if self.fault == "stale-counter" else (self.counter_start + k) % 16
            data = self.codec.encode(self.msg, self.values, counter).data
            if self.fault == "bad-crc":
                data = bytes([data[e2e.BYTE_CRC] ^ 0xFF]) + data[1:]
            elif self.fault == "wrong-dlc":
                data = data[:self.dlc]
            fid = self.msg.frame_id
            if self.sender is None or len(data) != secoc.PAYLOAD_BYTES:
                out.append((fid, data))
            elif self.attack in ("nokey", "wrongkey"):
                out.append((fid, self._forgery(fid, data)))
                self.forged += 1
                if not self.attack_only:
                    out.append((fid, self._protect(fid, data)))
            elif self.attack == "replay":
                if self.recorded is None:
                    self.recorded = self._protect(fid, data)
                    out.append((fid, self.recorded))
                elif not self.attack_only:
                    out.append((fid, self._protect(fid, data)))
                out.append((fid, self._forgery(fid, data)))
                self.forged += 1
            else:
                out.append((fid, self._protect(fid, data)))
        for fid in self.flood_ids:
            out.append((fid, bytes([k & 0xFF, (k >> 8) & 0xFF, 0, 0, 0, 0, 0, 0])))
        return out

    def _protect(self, frame_id: int, payload: bytes) -> bytes:
        try:
            return self.sender.protect(frame_id, payload)
        except ValueError as exc:           # freshness exhausted (--count 0 from a high --fv-start)
            raise ToolError(f"--fv-start {self.fv_start}: {exc}", exit_code=1) from None


def run(args) -> int:
    import can
    codec = Codec.open(args.dbc)
    plan = Plan(args, codec)
    for note in plan.notes:
        print(f"{PROG}: note: {note}", file=sys.stderr)
    bus = open_bus(args.interface, args.channel)
    sent = 0
    periods = 0
    try:
        start = time.monotonic()
        k = 0
        while args.count == 0 or k < args.count:
            due = start + k * plan.period_s
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            for fid, data in plan.frames(k):
                fd = len(data) > secoc.PAYLOAD_BYTES or fid in SECOC_SYNC_IDS   # the sync messages are CAN FD
                msg = can.Message(arbitration_id=fid, data=data, is_extended_id=False, dlc=len(data), is_fd=fd,
                                  bitrate_switch=fd)
                try:
                    bus.send(msg, timeout=1.0)
                except can.CanError as exc:
                    raise ToolError(f"--interface {args.interface} --channel {args.channel}: send of frame "
                                    f"0x{fid:03X} in period {k} failed ({exc})", exit_code=1) from None
                sent += 1
                if args.echo:
                    print(auth.candump_line(time.time(), args.channel, fid, data, fd), flush=True)
            k += 1
            periods = k
    except KeyboardInterrupt:
        pass
    finally:
        bus.shutdown()
    what = plan.msg.name if plan.msg is not None else "flood"
    keyed = ""
    if plan.sender is not None:
        keyed = f", secured, last freshness {plan.sender.last_fv}"
        if plan.attack:
            keyed += f", attack {plan.attack}: {plan.forged} forged"
    print(f"{PROG}: sent {sent} frames in {periods} periods ({what}, fault {plan.fault}{keyed}) "
          f"on {args.interface}:{args.channel}", file=sys.stderr)
    return 0


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    args.channel = default_channel(args.interface, args.channel)
    try:
        return run(args)
    except ToolError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return exc.exit_code


if __name__ == "__main__":
    sys.exit(main())
