"""Safety concept tables: docs/SAFETY.md's hazards, failure modes and
diagnostics, rendered from docs/safety/failure_modes.toml and the firmware
itself (brakeutil.firmware: firmware/diag.h ids, firmware/diag.c rows, the
E2E timeout, the calibrations' tick, the SIL's fault kinds), so the
document cannot say what the firmware does not do.

  tools/safety_doc.py [--check] [--doc docs/SAFETY.md] [--source docs/safety/failure_modes.toml]

The time to the safe state of a row is computed, never typed: one tick for
the reading to reach the controller (a frame period), the E2E timeout when
the loss of a message is what is detected, the physics a fault needs before
it can be seen (extra_ms, reasoned in the source), the monitor's own
debounce (a firmware/monitor.h constant) and the diagnostic's debounce
(diag_table) in ticks, and one tick for the reaction the same tick's
outputs carry to reach the actuators.

Without --check, replaces each `<!-- safety:NAME:begin -->` ...
`<!-- safety:NAME:end -->` block of the document. With --check, writes
nothing and exits 1 when the source breaks a rule (problems()) or the
document differs from what it would write. Exit 2 (one line on stderr) for
a missing or malformed source, firmware file or document.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

from brakeutil import firmware, paths
from brakeutil.files import write_atomic

ROOT = paths.ROOT
DOC = ROOT / "docs" / "SAFETY.md"
SOURCE = ROOT / "docs" / "safety" / "failure_modes.toml"
BLOCKS = ("hazards", "modes", "diag", "summary")
MODES = ("stuck", "drift", "offset", "gain", "noise", "loss", "late", "repeated", "corrupt", "wrong")
STATUSES = ("implemented", "planned", "gap", "external")
E2E_KINDS = ("timeout", "crc", "dlc", "counter", "repeat", "unknown-id")
DECEL_LIMIT_MS = 100.0   # the safety requirement: at most 100 ms for anything that changes the deceleration
STATUS_TEXT = {"implemented": "implemented", "planned": "**planned**", "gap": "**gap**", "external": "external"}
E2E_TEXT = {"timeout": "E2E timeout", "crc": "E2E CRC", "dlc": "E2E length", "counter": "E2E alive counter",
            "repeat": "E2E alive counter (repeat)", "unknown-id": "identifier filter"}


class SafetyDocError(Exception):
    pass


def block_markers(name: str) -> tuple[str, str]:
    return f"<!-- safety:{name}:begin -->", f"<!-- safety:{name}:end -->"


def load_source(path: Path) -> dict:
    try:
        with open(path, "rb") as f:
            src = tomllib.load(f)
    except OSError as exc:
        raise SafetyDocError(f"{path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SafetyDocError(f"{path}: {exc}") from None
    if not isinstance(src.get("hazard"), list) or not isinstance(src.get("mode"), list):
        raise SafetyDocError(f"{path}: needs [[hazard]] and [[mode]] tables")
    for h in src["hazard"]:
        for key in ("id", "name", "goal", "safe_state", "ftti_ms", "why"):
            if key not in h:
                raise SafetyDocError(f"{path}: hazard {h.get('id', '?')}: no {key}")
    for i, m in enumerate(src["mode"]):
        for key in ("item", "mode", "what", "hazards", "decel", "status", "mechanism", "reaction"):
            if key not in m:
                raise SafetyDocError(f"{path}: mode {i + 1} ({m.get('item', '?')}): no {key}")
    return src


# shows_in: a fault that can be latent (no effect while the actuator's limit
# hides it) is timed from the tick it first shows in this trace column: the
# delivered value departs from a healthy actuator's response to the requests.
SHOWS_IN = ("motor_torque_front", "motor_torque_rear")


class Facts:
    """What the rows are checked against and timed with, read from the tree at root."""

    def __init__(self, root: Path = ROOT):
        try:
            self.table = firmware.diag_table(root)
            self.tick_ms = firmware.tick_us(root) / 1000.0
            self.e2e_timeout_ms = firmware.e2e_timeout_us(root) / 1000.0
            self.monitor = firmware.defines(root, "firmware/monitor.h")
            self.sil_kinds = firmware.sil_fault_kinds(root)
            self.link_kinds = firmware.link_fault_kinds(root)
        except firmware.FirmwareError as exc:
            raise SafetyDocError(str(exc)) from None
        self.diag = {d["name"]: d for d in self.table}


def timing(m: dict, facts: Facts) -> tuple[float, str] | None:
    """(time to the safe state in ms, how it adds up) of an implemented or gap
    row that names a diagnostic or an E2E check; None otherwise or when a
    name it uses is unknown (problems() reports that)."""
    tick = facts.tick_ms
    e2e = m.get("e2e")
    d = facts.diag.get(m.get("diag", ""))
    if d is None and e2e is None:
        return None
    parts = [(tick, "1 tick to the controller")]
    if e2e == "timeout":
        parts.append((facts.e2e_timeout_ms, "E2E timeout"))
    if m.get("extra_ms"):
        parts.append((float(m["extra_ms"]), "to be seen"))
    if m.get("pre_ticks"):
        if m["pre_ticks"] not in facts.monitor:
            return None
        parts.append((facts.monitor[m["pre_ticks"]] * tick, f"`{m['pre_ticks']}`"))
    if d is not None:
        parts.append((d["debounce"] * tick, f"debounce {d['debounce']}"))
    parts.append((tick, "1 tick to the actuators"))
    total = sum(p[0] for p in parts)
    how = " + ".join(f"{v:g} ({why})" for v, why in parts)
    if m.get("shows_in"):
        how = f"from the tick the fault first shows in `{m['shows_in']}`: " + how
    return total, how


def problems(src: dict, facts: Facts) -> list[str]:
    """Every rule the source breaks against the firmware, one line each."""
    out = []
    hazards = {h["id"]: h for h in src["hazard"]}
    used = set()
    for i, m in enumerate(src["mode"]):
        where = f"mode {i + 1} ({m['item']}: {m['what']})"
        st = m["status"]
        if st not in STATUSES:
            out.append(f"{where}: status '{st}' is not one of {', '.join(STATUSES)}")
        if m["mode"] not in MODES:
            out.append(f"{where}: mode '{m['mode']}' is not one of {', '.join(MODES)}")
        for h in m["hazards"]:
            if h not in hazards:
                out.append(f"{where}: hazard {h} does not exist")
        if "e2e" in m and m["e2e"] not in E2E_KINDS:
            out.append(f"{where}: e2e '{m['e2e']}' is not one of {', '.join(E2E_KINDS)}")
        if "diag" in m:
            if m["diag"] not in facts.diag:
                out.append(f"{where}: {m['diag']} is not a DIAG_ID_* of firmware/diag.h")
            used.add(m["diag"])
        if "planned_diag" in m:
            if st != "planned":
                out.append(f"{where}: planned_diag on a row that is {st}")
            if m["planned_diag"] in facts.diag:
                out.append(f"{where}: {m['planned_diag']} exists in firmware/diag.h now: make the row implemented "
                           f"with diag = \"{m['planned_diag']}\"")
            elif not m["planned_diag"].startswith("DIAG_ID_"):
                out.append(f"{where}: planned_diag '{m['planned_diag']}' is not a DIAG_ID_* name")
        if "fault" in m and m["fault"].split("=")[0] not in facts.sil_kinds:
            out.append(f"{where}: --fault kind '{m['fault']}' does not exist in host_sim/sil.c")
        if "planned_fault" in m and m["planned_fault"].split("=")[0] in facts.sil_kinds:
            out.append(f"{where}: --fault kind '{m['planned_fault']}' exists now: write it as fault")
        if "link_fault" in m and m["link_fault"] not in facts.link_kinds:
            out.append(f"{where}: --link-fault kind '{m['link_fault']}' does not exist in host_sim/link.c")
        if "pre_ticks" in m and m["pre_ticks"] not in facts.monitor:
            out.append(f"{where}: pre_ticks {m['pre_ticks']} is not a #define of firmware/monitor.h")
        if "shows_in" in m and m["shows_in"] not in SHOWS_IN:
            out.append(f"{where}: shows_in '{m['shows_in']}' is not one of {', '.join(SHOWS_IN)}")
        if "extra_ms" in m and not m.get("extra_why"):
            out.append(f"{where}: extra_ms without extra_why")
        if st == "implemented" and "diag" not in m and "e2e" not in m:
            out.append(f"{where}: implemented, but names neither a diagnostic nor an E2E check")
        if st in ("planned", "gap") and not m.get("today"):
            out.append(f"{where}: {st}, but says nothing of today's behaviour (today)")
        if st == "planned" and "diag" in m:
            out.append(f"{where}: planned rows name their id as planned_diag, not diag")
        t = timing(m, facts) if st in ("implemented", "gap") else None
        limit = min([hazards[h]["ftti_ms"] for h in m["hazards"] if h in hazards], default=None)
        if m["decel"]:
            limit = DECEL_LIMIT_MS if limit is None else min(limit, DECEL_LIMIT_MS)
        if st == "implemented" and t is not None and limit is not None and t[0] > limit:
            out.append(f"{where}: {t[0]:g} ms to the safe state, above its limit of {limit:g} ms "
                       f"({'changes the deceleration' if m['decel'] else 'FTTI'})")
        if st == "gap" and t is not None and (limit is None or t[0] <= limit):
            out.append(f"{where}: a gap that reaches its safe state in {t[0]:g} ms (limit {limit}): "
                       f"make it implemented")
    for name in facts.diag:
        if name not in used:
            out.append(f"firmware/diag.h: {name} is in no failure-mode row (diag = \"{name}\")")
    return out


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ").strip()


def render_hazards(src: dict) -> str:
    lines = ["| id | hazard | safety goal | safe state | FTTI | why this interval |", "|---|---|---|---|---|---|"]
    for h in src["hazard"]:
        lines.append(f"| {h['id']} | {_cell(h['name'])} | {_cell(h['goal'])} | {_cell(h['safe_state'])} | "
                     f"{h['ftti_ms']:g} ms | {_cell(h['why'])} |")
    return "\n".join(lines) + "\n"


def _detected(m: dict, facts: Facts) -> str:
    bits = []
    if m["status"] == "planned":
        bits.append(f"planned: `{m['planned_diag']}`" if m.get("planned_diag") else "planned (id to be assigned)")
    if m.get("diag"):
        bits.append(f"`{m['diag']}`")
    if m.get("e2e"):
        bits.append(E2E_TEXT[m["e2e"]])
    bits.append(m["mechanism"])
    return _cell("; ".join(bits))


def _reaction(m: dict, facts: Facts) -> str:
    bits = []
    d = facts.diag.get(m.get("diag", ""))
    if d is not None:
        keep = "latched until ignition off" if d["latched"] else f"heals after {d['heal']} ticks"
        bits.append(f"{d['reaction']} ({d['severity']}, {keep})")
    bits.append(m["reaction"])
    text = ": ".join(bits).rstrip(".")
    if m.get("today"):
        text += f". **Today:** {m['today']}"
    if m.get("note"):
        text = text.rstrip(".") + f". *{m['note']}*"
    return _cell(text)


def _time(m: dict, facts: Facts) -> str:
    t = timing(m, facts) if m["status"] in ("implemented", "gap") else None
    if t is None:
        return "-"
    return _cell(f"**{t[0]:g} ms** = {t[1]}" + (f"; {m['extra_why']}" if m.get("extra_why") else ""))


def _inject(m: dict) -> str:
    bits = []
    if m.get("fault"):
        bits.append(f"`--fault {m['fault']}`")
    if m.get("planned_fault"):
        bits.append(f"`--fault {m['planned_fault']}` (planned)")
    if m.get("link_fault"):
        bits.append(f"`--link-fault {m['link_fault']}`")
    return ", ".join(bits) or "-"


def render_modes(src: dict, facts: Facts) -> str:
    lines = [f"Times in ms; one tick is {facts.tick_ms:g} ms, the E2E timeout {facts.e2e_timeout_ms:g} ms. "
             f"Rows marked (changes the deceleration) must reach their safe state within "
             f"{DECEL_LIMIT_MS:g} ms, every implemented row within its hazards' FTTI.", "",
             "| item | failure mode | hazards | detected by | reaction | time to safe state | injected by | status |",
             "|---|---|---|---|---|---|---|---|"]
    for m in src["mode"]:
        hz = ", ".join(m["hazards"]) or "none"
        what = f"{m['mode']}: {m['what']}" + (" (changes the deceleration)" if m["decel"] else "")
        lines.append(f"| {_cell(m['item'])} | {_cell(what)} | {hz} | {_detected(m, facts)} | {_reaction(m, facts)} | "
                     f"{_time(m, facts)} | {_inject(m)} | {STATUS_TEXT.get(m['status'], m['status'])} |")
    return "\n".join(lines) + "\n"


def render_diag(src: dict, facts: Facts) -> str:
    rows_of: dict[str, int] = {}
    for m in src["mode"]:
        if m.get("diag"):
            rows_of[m["diag"]] = rows_of.get(m["diag"], 0) + 1
    lines = [f"| id | diagnostic | what | severity | reaction | latched | debounce / heal ({facts.tick_ms:g} ms ticks) "
             f"| failure modes |", "|---|---|---|---|---|---|---|---|"]
    for d in facts.table:
        heal = "-" if d["latched"] else str(d["heal"])
        lines.append(f"| {d['id']} | `{d['name']}` | {_cell(d['what'])} | {d['severity']} | {d['reaction']} | "
                     f"{'yes' if d['latched'] else 'no'} | {d['debounce']} / {heal} | {rows_of.get(d['name'], 0)} |")
    return "\n".join(lines) + "\n"


def render_summary(src: dict, facts: Facts) -> str:
    count = {s: sum(1 for m in src["mode"] if m["status"] == s) for s in STATUSES}
    planned_ids = sorted({m["planned_diag"] for m in src["mode"] if m.get("planned_diag")})
    lines = [f"{len(src['mode'])} failure modes: {count['implemented']} implemented, {count['planned']} planned, "
             f"{count['gap']} gaps, {count['external']} covered outside the item. "
             f"{len(facts.table)} diagnostics in `firmware/diag.h`"
             + (f"; planned: {', '.join(f'`{p}`' for p in planned_ids)}." if planned_ids else ".")]
    return "\n".join(lines) + "\n"


def render(src: dict, facts: Facts) -> dict[str, str]:
    return {"hazards": render_hazards(src), "modes": render_modes(src, facts), "diag": render_diag(src, facts),
            "summary": render_summary(src, facts)}


def apply(doc_text: str, blocks: dict[str, str]) -> str:
    """doc_text with every block replaced; SafetyDocError if a marker is missing."""
    for name, text in blocks.items():
        begin, end = block_markers(name)
        if doc_text.count(begin) != 1 or doc_text.count(end) != 1:
            raise SafetyDocError(f"document: needs exactly one {begin} and one {end}")
        head, rest = doc_text.split(begin, 1)
        _, tail = rest.split(end, 1)
        doc_text = f"{head}{begin}\n{text}{end}{tail}"
    return doc_text


def generate(doc: Path, source: Path, root: Path = ROOT) -> tuple[str, str, list[str]]:
    """(the document as it is, as it would be written, the source's problems)."""
    src = load_source(source)
    facts = Facts(root)
    try:
        old = Path(doc).read_text(encoding="utf-8")
    except OSError as exc:
        raise SafetyDocError(f"{doc}: {exc.strerror or exc}") from None
    return old, apply(old, render(src, facts)), problems(src, facts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--doc", type=Path, default=DOC)
    ap.add_argument("--source", type=Path, default=SOURCE)
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if stale or a rule is broken")
    args = ap.parse_args(argv)
    try:
        old, new, bad = generate(args.doc, args.source)
    except SafetyDocError as exc:
        print(f"safety-doc: {exc}", file=sys.stderr)
        return 2
    for line in bad:
        print(f"safety-doc: {line}", file=sys.stderr)
    if args.check:
        if old != new:
            print(f"safety-doc: {args.doc} is stale (run make safety-doc)", file=sys.stderr)
            return 1
        return 1 if bad else 0
    if old != new:
        write_atomic(args.doc, new)
    print(f"{args.doc}: {'rewritten' if old != new else 'up to date'}, {len(bad)} problems")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
