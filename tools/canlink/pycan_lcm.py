"""python-can interface "lcm": the CAN frames of the SIL's LCM link as a python-can bus.

`sil --link lcm` carries every CAN frame of dbc/brake.dbc between the plant and build/host/brake_ecu
in LCM messages (lcm/brake_link.lcm: one brakelink_can_bundle_t per direction and tick, on
BRAKE_PLANT_TX and BRAKE_ECU_TX). This bus joins that LCM multicast group itself (LCM's UDP
protocol, no LCM library), decodes each bundle and hands its frames out one by one as
can.Message (channel = the LCM channel), so python-can's tools and tools/can_monitor.py read the
SIL's bus on any host, without SocketCAN or vcan:

  build/host/sil --link lcm --lcm-url 'udpm://239.255.76.67:7667?ttl=0' --cycle tables/cycles/udds.csv
  tools/can_monitor.py -i lcm -c 'udpm://239.255.76.67:7667?ttl=0'
  python -m can.logger -i lcm -c 'udpm://239.255.76.67:7667?ttl=0' -f run.blf

The interface is registered under python-can's entry-point group "can.interface" by the
distribution in tools/canlink/pyproject.toml (`make setup` installs it into the venv).

Frames as a bus analyser would see them: a bundle that repeats its channel's last tick (the
plant re-sends after 200 ms, the ECU answers a repeat again) is dropped, as is the end marker
(tick -1); frames of other LCM channels are ignored. timestamp is the receive time (time.time()),
or with tick_time=True the link's own clock, tick x tick_us. send() publishes the frame as a
one-frame bundle on tx_channel (default BRAKE_PYCAN_TX: other python-can buses on the URL receive
it; the lockstep ECU takes only the plant's own bundles of its session).

UDP protocol (LCM's udpm, small messages): one datagram per message, big endian uint32 magic
0x4C433032 ("LC02"), uint32 sequence number, the channel name NUL-terminated, the encoded
message. Fragmented messages ("LC03", over 64 kB) never carry a bundle of this link and are
counted in `fragments_ignored`.
"""

from __future__ import annotations

import collections
import os
import select
import socket
import struct
import time
from urllib.parse import parse_qs, urlparse

import can

from .lcmlog import BUNDLE_TYPE, CH_ECU, CH_PLANT, DEFAULT_LCM_TYPES, bundle_decoder, fingerprint, parse_lcm

DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"     # LCM's default group and port, kept on this host
TX_CHANNEL = "BRAKE_PYCAN_TX"
MAGIC_SHORT = 0x4C433032
MAGIC_FRAGMENT = 0x4C433033
SHORT_HEADER = struct.Struct(">II")
TICK_END = -1                      # hal/linux: the run's end marker
TICK_US_DEFAULT = 5000             # the calibrations' tick (brake_calib_t.tick_us)
FRAME_DATA_MAX = 16                # brakelink.can_frame_t data[16]
RCVBUF_BYTES = 4 << 20
OWN_ECHOES_KEPT = 64


def parse_url(url: str) -> tuple[str, int, int]:
    """(group, port, ttl) of an LCM udpm URL; ValueError for another provider or a bad URL."""
    u = urlparse(url)
    if u.scheme != "udpm" or not u.hostname or u.port is None:
        raise ValueError(f"{url!r}: not an LCM udpm URL (udpm://GROUP:PORT?ttl=N)")
    ttl = int(parse_qs(u.query).get("ttl", ["0"])[0])
    if not 0 <= ttl <= 255:
        raise ValueError(f"{url!r}: ttl must be 0..255")
    return u.hostname, u.port, ttl


class BundleCodec:
    """brakelink.can_bundle_t from lcm/brake_link.lcm: decode with canlink.lcmlog, encode here."""

    def __init__(self, lcm_types: str = DEFAULT_LCM_TYPES):
        self.decoder = bundle_decoder(lcm_types)
        self.fp = struct.pack(">Q", fingerprint(parse_lcm(lcm_types), BUNDLE_TYPE))

    def decode(self, data: bytes) -> dict:
        return self.decoder.decode(BUNDLE_TYPE, data)

    def encode(self, session: int, tick: int, frames: list[tuple[int, bytes]]) -> bytes:
        out = [self.fp, struct.pack(">qqi", session, tick, len(frames))]
        for fid, data in frames:
            if len(data) > FRAME_DATA_MAX:
                raise ValueError(f"frame 0x{fid:X}: {len(data)} bytes, at most {FRAME_DATA_MAX}")
            out.append(struct.pack(">ib", fid, len(data)) + bytes(data).ljust(FRAME_DATA_MAX, b"\0"))
        return b"".join(out)


class LcmBus(can.BusABC):
    """python-can bus over the SIL's LCM link. channel: the LCM URL (default DEFAULT_URL, the one
    to give sil --lcm-url). session: only bundles of this run (default: every run). tick_time:
    timestamps from the tick instead of the receive time. lcm_channels: the LCM channels read
    (default both directions). tx_channel: where send() publishes."""

    def __init__(self, channel: str | None = None, session: int | None = None, tick_time: bool = False,
                 tick_us: int = TICK_US_DEFAULT, lcm_channels=(CH_PLANT, CH_ECU, TX_CHANNEL),
                 tx_channel: str = TX_CHANNEL, receive_own_messages: bool = False, lcm_types: str | None = None,
                 **kwargs):
        url = channel or DEFAULT_URL
        try:
            self.group, self.port, self.ttl = parse_url(url)
        except ValueError as exc:
            raise can.CanInterfaceNotImplementedError(str(exc)) from None
        self.channel_info = f"LCM {url}"
        self.url = url
        self.session = None if session in (None, "") else int(session)
        self.tick_time = str(tick_time).lower() in ("1", "true", "yes") if not isinstance(tick_time, bool) else tick_time
        self.tick_s = int(tick_us) * 1e-6
        self.lcm_channels = set(lcm_channels.split(",") if isinstance(lcm_channels, str) else lcm_channels)
        self.tx_channel = tx_channel
        self.receive_own = receive_own_messages
        self.codec = BundleCodec(lcm_types or DEFAULT_LCM_TYPES)
        self.stats = collections.Counter()
        self._pending: collections.deque = collections.deque()
        self._last_tick: dict[str, tuple[int, int]] = {}
        self._own = collections.deque(maxlen=OWN_ECHOES_KEPT)
        self._seq = 0
        self._tx_tick = 0
        self._sock = self._open_socket()
        super().__init__(channel=url, **kwargs)

    def _open_socket(self) -> socket.socket:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        try:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            if hasattr(socket, "SO_REUSEPORT"):
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
            try:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
            except OSError:
                pass
            s.bind(("", self.port))             # as LCM: every member of the group binds the port
            mreq = struct.pack("4s4s", socket.inet_aton(self.group), socket.inet_aton("0.0.0.0"))
            s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
            s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, self.ttl)
            s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        except OSError as exc:
            s.close()
            raise can.CanInitializationError(f"LCM {self.url}: cannot join the group ({exc.strerror or exc})") from None
        return s

    # ---------------------------------------------------------------- receive

    def _datagram(self, pkt: bytes, now: float) -> None:
        if len(pkt) < SHORT_HEADER.size:
            self.stats["short_datagrams"] += 1
            return
        magic, _seq = SHORT_HEADER.unpack_from(pkt)
        if magic == MAGIC_FRAGMENT:
            self.stats["fragments_ignored"] += 1
            return
        if magic != MAGIC_SHORT:
            self.stats["not_lcm"] += 1
            return
        end = pkt.find(b"\0", SHORT_HEADER.size)
        if end < 0:
            self.stats["not_lcm"] += 1
            return
        lcm_channel = pkt[SHORT_HEADER.size:end].decode("ascii", "replace")
        data = pkt[end + 1:]
        if lcm_channel not in self.lcm_channels:
            self.stats["other_channels"] += 1
            return
        if not self.receive_own and (lcm_channel, data) in self._own:
            self._own.remove((lcm_channel, data))
            return
        try:
            b = self.codec.decode(data)
        except ValueError:
            self.stats["not_bundles"] += 1
            return
        session, tick = b["session"], b["tick"]
        if self.session is not None and session != self.session:
            self.stats["other_sessions"] += 1
            return
        if tick == TICK_END:
            self.stats["end_markers"] += 1
            return
        if self._last_tick.get(lcm_channel) == (session, tick):
            self.stats["repeats_dropped"] += 1
            return
        self._last_tick[lcm_channel] = (session, tick)
        self.stats["bundles"] += 1
        stamp = tick * self.tick_s if self.tick_time else now
        for fr in b["frames"]:
            dlc = max(0, min(fr["dlc"], FRAME_DATA_MAX))
            fid = fr["id"]
            self._pending.append(can.Message(
                timestamp=stamp, arbitration_id=fid, is_extended_id=fid > 0x7FF, dlc=dlc,
                data=bytes(fr["data"][:dlc]), is_fd=dlc > 8, channel=lcm_channel, is_rx=True))

    def _recv_internal(self, timeout):
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._pending:
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            ready, _, _ = select.select([self._sock], [], [], left)
            if not ready:
                return None, False
            while True:          # everything queued now, without blocking
                try:
                    pkt = self._sock.recv(65536, socket.MSG_DONTWAIT)
                except BlockingIOError:
                    break
                self._datagram(pkt, time.time())
            if deadline is not None and time.monotonic() >= deadline and not self._pending:
                return None, False
        return self._pending.popleft(), False

    # ---------------------------------------------------------------- send

    def send(self, msg: can.Message, timeout=None) -> None:
        data = self.codec.encode(self.session or 0, self._tx_tick, [(msg.arbitration_id, bytes(msg.data))])
        self._tx_tick += 1
        pkt = SHORT_HEADER.pack(MAGIC_SHORT, self._seq & 0xFFFFFFFF) + self.tx_channel.encode("ascii") + b"\0" + data
        self._seq += 1
        if not self.receive_own:
            self._own.append((self.tx_channel, data))
        try:
            self._sock.sendto(pkt, (self.group, self.port))
        except OSError as exc:
            raise can.CanOperationError(f"LCM {self.url}: send failed ({exc.strerror or exc})") from None

    def shutdown(self) -> None:
        super().shutdown()
        self._sock.close()

    @staticmethod
    def _detect_available_configs():
        return [{"interface": "lcm", "channel": os.environ.get("BRAKE_LCM_URL", DEFAULT_URL)}]
