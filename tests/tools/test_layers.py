"""The layer rules of docs/ARCHITECTURE.md, checked on the sources' #include lines.

Every `#include "..."` of firmware/, firmware/app/, hal/, host_sim/, tables/generated/ and the C
tests is resolved the way the compiler finds it (the including file's folder first, then the
project's include folders) and must point where its layer may look: firmware/ at its own headers,
hal/hal.h and tables/generated/ only; firmware/app/ at firmware/ and hal/hal.h (and the generated
calibration its image links); hal/linux/ at hal/ only; host_sim/ never at hal/linux/. The
Makefile's per-layer -I paths are the compile-time half of the same rules; these checks also catch
what those paths let through (firmware may see hal/ but must include only hal/hal.h from it) and
name the file and line. test_checks_injected_violation_reported makes sure each check fails on a
violation put into a copy of the sources.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from dataclasses import dataclass

import pytest

from conftest import ROOT

# Folders that hold headers, in the order a name is looked up after the including file's folder.
# A name found in two of them is ambiguous (the -I order would decide): test_*_ambiguous_none.
INCLUDE_DIRS = ("firmware", "firmware/app", "hal", "hal/linux", "hal/cortexm", "host_sim", "host_sim/lcm",
                "host_sim/vcan", "host_sim/ecu", "tables/generated", "tests/fakes", "tests/fuzz")
SCANNED = ("firmware", "hal", "host_sim", "tables/generated", "tests")
# Headers made at build time, never in the tree.
LCM_GEN = re.compile(r"brakelink_\w+_t\.h")
EXTERNAL = {"unity.h": "<unity>"}

FW_SYSTEM = {"stdint.h", "stdbool.h", "stddef.h"}
# The pipeline's stages: below brake_ctrl.h, which composes them, and below the CAN side.
STAGES = ("demand", "vote", "monitor", "diag", "mode", "abs", "regen", "limit", "strategy", "distrib", "hyd",
          "applied", "guard", "bridge", "traction", "lamp", "calib_check", "fxp", "torque_mon", "hyd_mon", "pushthru", "decel_mon")
ABOVE_STAGES = {"firmware/brake_ctrl.h", "firmware/ecu.h", "firmware/can_msgs.h", "firmware/e2e.h",
                "firmware/app/app.h"}
# hal/cortexm/ reaches into firmware/ at exactly these two places: the bus identifiers of the
# receive filters are firmware's (can_ids.h), and the PIL record format stores the controller's
# structs (pil_format.h).
CORTEXM_FW = {("hal/cortexm/can_ids.h", "firmware/can_msgs.h"),
              ("hal/cortexm/pil_format.h", "firmware/brake_ctrl.h")}
HAL_PUBLIC = {"hal/hal.h", "hal/hal_host.h", "hal/host_link.h", "hal/can_raw.h"}
INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]*([<"])([^>"]+)[>"]', re.M)
HAL_CALL = re.compile(r"\bhal_[a-z0-9_]+\s*\(")


@dataclass(frozen=True)
class Include:
    src: str        # including file, relative to the root
    line: int
    system: bool    # <...>
    name: str       # as written
    target: str     # resolved path, "<lcm-gen>", "<unity>", "?ambiguous:a,b" or "?missing"

    def __str__(self) -> str:
        q = f"<{self.name}>" if self.system else f'"{self.name}"'
        return f"{self.src}:{self.line}: #include {q} -> {self.target}"


def strip_comments(text: str) -> str:
    """C comments out, line numbers kept."""
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def load_sources(root=ROOT) -> dict[str, str]:
    """{relative path: text} of every .c and .h below the scanned folders."""
    out = {}
    for top in SCANNED:
        for d, dirs, names in os.walk(os.path.join(root, top)):
            dirs[:] = sorted(x for x in dirs if x != "__pycache__")
            for n in sorted(names):
                if n.endswith((".c", ".h")):
                    p = os.path.join(d, n)
                    with open(p, encoding="utf-8") as f:
                        out[os.path.relpath(p, root).replace(os.sep, "/")] = f.read()
    return out


def resolve(src: str, name: str, files: dict[str, str]) -> str:
    here = os.path.normpath(os.path.join(os.path.dirname(src), name)).replace(os.sep, "/")
    if here in files:
        return here
    hits = [f"{d}/{name}" for d in INCLUDE_DIRS if f"{d}/{name}" in files]
    if len(hits) == 1:
        return hits[0]
    if hits:
        return "?ambiguous:" + ",".join(hits)
    if LCM_GEN.fullmatch(name):
        return "<lcm-gen>"
    return EXTERNAL.get(name, "?missing")


def includes(files: dict[str, str]) -> list[Include]:
    out = []
    for src, text in sorted(files.items()):
        code = strip_comments(text)
        for m in INCLUDE.finditer(code):
            line = code.count("\n", 0, m.start()) + 1
            system = m.group(1) == "<"
            name = m.group(2).strip()
            out.append(Include(src, line, system, name, name if system else resolve(src, name, files)))
    return out


def under(path: str, folder: str) -> bool:
    """path is directly in folder (not in a subfolder)."""
    return os.path.dirname(path) == folder


def below(path: str, folder: str) -> bool:
    return path.startswith(folder + "/")


def fw_calib(path: str) -> bool:
    """A generated file of the firmware side: calib_<vehicle>.c|h (not calib_fields, plant_*, vehicles)."""
    return re.fullmatch(r"tables/generated/calib_(?!fields\.)\w+\.[ch]", path) is not None


# ---------------------------------------------------------------- the rules, one function each
# Each takes the {path: text} map and returns the offending lines (empty: the rule holds).

def unresolved(files):
    return [str(i) for i in includes(files) if not i.system and i.target.startswith("?")]


def firmware_outside_layer(files):
    """firmware/*.c|h include only firmware/*.h, hal/hal.h and the generated calibration headers
    (tables/generated/calib_<vehicle>.h; the host-only generated files are out of reach)."""
    return [str(i) for i in includes(files) if under(i.src, "firmware") and not i.system
            and not (under(i.target, "firmware") or i.target == "hal/hal.h" or fw_calib(i.target))]


def firmware_system_headers(files):
    """firmware/ and firmware/app/: <stdint.h>, <stdbool.h>, <stddef.h> only (no libc, no OS)."""
    return [str(i) for i in includes(files) if below(i.src, "firmware") and i.system and i.name not in FW_SYSTEM]


def firmware_includes_app(files):
    return [str(i) for i in includes(files) if under(i.src, "firmware") and below(i.target, "firmware/app")]


def app_outside_layer(files):
    """firmware/app/ sees firmware/, itself, hal/hal.h and the generated calibration of its image."""
    return [str(i) for i in includes(files) if under(i.src, "firmware/app") and not i.system
            and not (under(i.target, "firmware") or under(i.target, "firmware/app") or i.target == "hal/hal.h"
                     or fw_calib(i.target))]


def firmware_calls_hal(files):
    """The controller never calls the HAL: no hal_*() call in firmware/*.c (the application loop in
    firmware/app/ is the one caller); hal_can_frame_t as a type is fine."""
    bad = []
    for src, text in sorted(files.items()):
        if under(src, "firmware") and src.endswith(".c"):
            for n, line in enumerate(strip_comments(text).splitlines(), 1):
                if HAL_CALL.search(line):
                    bad.append(f"{src}:{n}: {line.strip()}")
    return bad


def stages_include_upper(files):
    """A stage's header or source never includes brake_ctrl.h, the CAN side or the application."""
    bad = []
    for i in includes(files):
        stem = os.path.splitext(os.path.basename(i.src))[0]
        if under(i.src, "firmware") and stem in STAGES and i.target in ABOVE_STAGES:
            bad.append(str(i))
    return bad


def firmware_include_cycles(files):
    """The include graph of firmware/ (app included) has no cycle."""
    graph: dict[str, list[str]] = {}
    for i in includes(files):
        if below(i.src, "firmware") and below(i.target, "firmware"):
            graph.setdefault(i.src, []).append(i.target)
    bad, state = [], {}

    def visit(node, stack):
        state[node] = 1
        for nxt in graph.get(node, []):
            if state.get(nxt) == 1:
                bad.append(" -> ".join(stack[stack.index(nxt):] + [nxt]) if nxt in stack else f"{node} -> {nxt}")
            elif nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    return bad


def hal_h_includes(files):
    """hal/hal.h is the bottom: system headers only."""
    return [str(i) for i in includes(files) if i.src == "hal/hal.h" and not i.system]


def hal_linux_outside_layer(files):
    """hal/linux/ sees hal/, itself and the generated LCM types; never firmware/ or host_sim/."""
    return [str(i) for i in includes(files) if below(i.src, "hal/linux") and not i.system
            and not (under(i.target, "hal") or under(i.target, "hal/linux") or i.target == "<lcm-gen>")]


def hal_public_headers_outside_hal(files):
    """The public host-side headers in hal/ include hal/hal.h only."""
    return [str(i) for i in includes(files) if i.src in HAL_PUBLIC and not i.system and i.target != "hal/hal.h"]


def hal_cortexm_outside_layer(files):
    """hal/cortexm/ sees hal/, itself, and firmware/ only at the two places of CORTEXM_FW."""
    return [str(i) for i in includes(files) if below(i.src, "hal/cortexm") and not i.system
            and not (under(i.target, "hal") or under(i.target, "hal/cortexm")
                     or (i.src, i.target) in CORTEXM_FW)]


def hal_cortexm_system_headers(files):
    """The board code is freestanding: <stdint.h>, <stdbool.h>, <stddef.h> only."""
    return [str(i) for i in includes(files) if below(i.src, "hal/cortexm") and i.system and i.name not in FW_SYSTEM]


def host_sim_includes_hal_linux(files):
    return [str(i) for i in includes(files) if below(i.src, "host_sim") and below(i.target, "hal/linux")]


def host_sim_includes_app(files):
    """Only the host ECU process's start-up (host_sim/ecu/) runs the application loop."""
    return [str(i) for i in includes(files) if below(i.src, "host_sim") and not below(i.src, "host_sim/ecu")
            and below(i.target, "firmware/app")]


def host_sim_includes_cortexm(files):
    """Only the PIL recorder shares a file with the target side: the PIL record format."""
    return [str(i) for i in includes(files) if below(i.src, "host_sim") and below(i.target, "hal/cortexm")
            and not (i.src == "host_sim/pil_record_main.c" and i.target == "hal/cortexm/pil_format.h")]


def lower_layers_include_host_sim(files):
    """firmware/, hal/ and the firmware-side generated calibrations never include host_sim/."""
    return [str(i) for i in includes(files) if below(i.target, "host_sim")
            and (below(i.src, "firmware") or below(i.src, "hal")
                 or fw_calib(i.src))]


def generated_calib_outside_firmware(files):
    """tables/generated/calib_<vehicle>.c|h (linked into the VCU image) see firmware/ and themselves."""
    return [str(i) for i in includes(files) if fw_calib(i.src) and not i.system
            and not (under(i.target, "firmware") or fw_calib(i.target))]


# The XCP slave's test also covers the VCU's XCP on CAN framing (pure, no registers).
XCP_CAN_TEST = ("tests/firmware/test_xcp.c", {"hal/cortexm/xcp_can.h", "hal/cortexm/can_ids.h"})


def firmware_tests_outside_layer(files):
    """Unity tests of firmware/ see firmware/ (firmware/app/ for the application loop's test),
    tests/fakes/ and Unity: no host_sim/, no generated tables (XCP_CAN_TEST: one exception)."""
    return [str(i) for i in includes(files) if under(i.src, "tests/firmware") and not i.system
            and not (under(i.target, "firmware") or under(i.target, "firmware/app")
                     or under(i.target, "tests/fakes") or i.target == "<unity>"
                     or (i.src == XCP_CAN_TEST[0] and i.target in XCP_CAN_TEST[1]))]


def firmware_internal_outside_firmware(files):
    """brake_tick.h (the record of one tick) is firmware-internal: nothing outside firmware/ and its
    unit tests includes it by name."""
    return [str(i) for i in includes(files) if i.target == "firmware/brake_tick.h"
            and not (under(i.src, "firmware") or under(i.src, "tests/firmware"))]


RULES: dict[str, Callable[[dict[str, str]], list[str]]] = {
    "unresolved": unresolved,
    "firmware_outside_layer": firmware_outside_layer,
    "firmware_system_headers": firmware_system_headers,
    "firmware_includes_app": firmware_includes_app,
    "app_outside_layer": app_outside_layer,
    "firmware_calls_hal": firmware_calls_hal,
    "stages_include_upper": stages_include_upper,
    "firmware_include_cycles": firmware_include_cycles,
    "hal_h_includes": hal_h_includes,
    "hal_linux_outside_layer": hal_linux_outside_layer,
    "hal_public_headers_outside_hal": hal_public_headers_outside_hal,
    "hal_cortexm_outside_layer": hal_cortexm_outside_layer,
    "hal_cortexm_system_headers": hal_cortexm_system_headers,
    "host_sim_includes_hal_linux": host_sim_includes_hal_linux,
    "host_sim_includes_app": host_sim_includes_app,
    "host_sim_includes_cortexm": host_sim_includes_cortexm,
    "lower_layers_include_host_sim": lower_layers_include_host_sim,
    "generated_calib_outside_firmware": generated_calib_outside_firmware,
    "firmware_tests_outside_layer": firmware_tests_outside_layer,
    "firmware_internal_outside_firmware": firmware_internal_outside_firmware,
}


@pytest.fixture(scope="module")
def files() -> dict[str, str]:
    return load_sources()


def test_load_sources_tree_layers_all_found(files):
    for folder in ("firmware", "firmware/app", "hal", "hal/linux", "hal/cortexm", "host_sim", "host_sim/ecu",
                   "tables/generated", "tests/firmware"):
        assert any(under(p, folder) for p in files), f"no C source in {folder}/"
    assert len(includes(files)) > 300


def test_resolve_every_quoted_include_unique_target(files):
    assert unresolved(files) == []


def test_firmware_include_outside_firmware_hal_h_generated_none(files):
    assert firmware_outside_layer(files) == []


def test_firmware_system_include_beyond_stdint_stdbool_stddef_none(files):
    assert firmware_system_headers(files) == []


def test_firmware_include_of_firmware_app_none(files):
    assert firmware_includes_app(files) == []


def test_app_include_outside_firmware_hal_h_calib_none(files):
    assert app_outside_layer(files) == []


def test_firmware_sources_hal_call_none(files):
    assert firmware_calls_hal(files) == []


def test_stage_include_of_brake_ctrl_can_or_app_none(files):
    assert stages_include_upper(files) == []


def test_mode_h_include_of_brake_ctrl_h_none(files):
    assert not [i for i in includes(files) if i.src == "firmware/mode.h" and i.target == "firmware/brake_ctrl.h"]


def test_firmware_include_graph_cycle_none(files):
    assert firmware_include_cycles(files) == []


def test_hal_h_quoted_include_none(files):
    assert hal_h_includes(files) == []


def test_hal_linux_include_outside_hal_lcm_gen_none(files):
    assert hal_linux_outside_layer(files) == []


def test_hal_public_headers_include_beyond_hal_h_none(files):
    assert hal_public_headers_outside_hal(files) == []


def test_hal_cortexm_include_outside_hal_and_two_firmware_headers_none(files):
    assert hal_cortexm_outside_layer(files) == []


def test_hal_cortexm_system_include_beyond_stdint_stdbool_stddef_none(files):
    assert hal_cortexm_system_headers(files) == []


def test_host_sim_include_of_hal_linux_none(files):
    assert host_sim_includes_hal_linux(files) == []


def test_host_sim_include_of_firmware_app_outside_ecu_start_up_none(files):
    assert host_sim_includes_app(files) == []


def test_host_sim_include_of_hal_cortexm_beyond_pil_format_none(files):
    assert host_sim_includes_cortexm(files) == []


def test_firmware_hal_generated_calib_include_of_host_sim_none(files):
    assert lower_layers_include_host_sim(files) == []


def test_generated_calib_include_outside_firmware_none(files):
    assert generated_calib_outside_firmware(files) == []


def test_firmware_unit_tests_include_outside_firmware_fakes_unity_none(files):
    assert firmware_tests_outside_layer(files) == []


def test_brake_tick_h_include_outside_firmware_none(files):
    assert firmware_internal_outside_firmware(files) == []


def makefile_var(name: str) -> str:
    with open(ROOT / "Makefile", encoding="utf-8") as f:
        m = re.search(rf"^{name}\s*:=\s*(.*)$", f.read(), re.M)
    assert m, f"{name} not in the Makefile"
    return " ".join(m.group(1).split())


def test_makefile_layer_include_paths_as_documented_equal():
    """The compile-time half of the rules, as docs/ARCHITECTURE.md states them."""
    assert makefile_var("FW_INC") == "-Ifirmware -Ihal -Itables/generated"
    assert makefile_var("HOST_INC") == "-Ifirmware -Ihal -Ihost_sim -Itables/generated"
    assert makefile_var("HAL_LINUX_INC") == "-Ihal -Ihal/linux -I$(LCM_GEN)"
    assert makefile_var("CORTEXM_INC") == "$(FW_INC) -Ihal/cortexm"
    assert makefile_var("LINK_INC") == "$(HOST_INC) -Ihost_sim/lcm -Ihost_sim/vcan -I$(LCM_GEN)"


# One violation per rule, put into a copy of the sources: (rule, file, text appended or replaced).
VIOLATIONS = [
    ("unresolved", "firmware/mode.c", '#include "no_such_header.h"\n'),
    ("firmware_outside_layer", "firmware/mode.h", '#include "sil.h"\n'),
    ("firmware_outside_layer", "firmware/guard.c", '#include "hal_host.h"\n'),
    ("firmware_system_headers", "firmware/fxp.c", "#include <math.h>\n"),
    ("firmware_system_headers", "firmware/app/app.c", "#include <stdio.h>\n"),
    ("firmware_includes_app", "firmware/ecu.c", '#include "app/app.h"\n'),
    ("app_outside_layer", "firmware/app/app.c", '#include "hal_host.h"\n'),
    ("app_outside_layer", "firmware/app/app.c", '#include "plant.h"\n'),
    ("firmware_calls_hal", "firmware/lamp.c", "static void f(void) { hal_brake_lamp_set(true); }\n"),
    ("stages_include_upper", "firmware/mode.h", '#include "brake_ctrl.h"\n'),
    ("stages_include_upper", "firmware/hyd.c", '#include "ecu.h"\n'),
    ("firmware_outside_layer", "firmware/demand.c", '#include "vehicles.h"\n'),
    ("firmware_include_cycles", "firmware/fxp.h", '#include "hyd.h"\n'),
    ("hal_h_includes", "hal/hal.h", '#include "brake_io.h"\n'),
    ("hal_linux_outside_layer", "hal/linux/hal_linux.c", '#include "ecu.h"\n'),
    ("hal_linux_outside_layer", "hal/linux/hal_lcm.c", '#include "link.h"\n'),
    ("hal_public_headers_outside_hal", "hal/host_link.h", '#include "hal_linux.h"\n'),
    ("hal_cortexm_outside_layer", "hal/cortexm/hal_stm32f4.c", '#include "brake_ctrl.h"\n'),
    ("hal_cortexm_system_headers", "hal/cortexm/can_ring.c", "#include <string.h>\n"),
    ("host_sim_includes_hal_linux", "host_sim/sil.c", '#include "hal_linux.h"\n'),
    ("host_sim_includes_app", "host_sim/link.c", '#include "app.h"\n'),
    ("host_sim_includes_cortexm", "host_sim/sil_main.c", '#include "board.h"\n'),
    ("lower_layers_include_host_sim", "hal/linux/can_raw.c", '#include "report.h"\n'),
    ("generated_calib_outside_firmware", "tables/generated/calib_ma2020.h", '#include "plant_params.h"\n'),
    ("generated_calib_outside_firmware", "tables/generated/calib_yang2020.c", '#include "calib_fields.h"\n'),
    ("firmware_tests_outside_layer", "tests/firmware/test_mode.c", '#include "vehicles.h"\n'),
    ("firmware_internal_outside_firmware", "host_sim/sil.c", '#include "brake_tick.h"\n'),
]


@pytest.mark.parametrize("rule,path,text", VIOLATIONS, ids=[f"{r}:{p}" for r, p, _ in VIOLATIONS])
def test_checks_injected_violation_reported(files, rule, path, text):
    assert RULES[rule](files) == [], "the rule must hold on the real tree first"
    bad = dict(files)
    assert path in bad
    bad[path] = bad[path] + "\n" + text
    hits = RULES[rule](bad)
    assert hits and all(path in h or "->" in h for h in hits), hits


def test_checks_commented_out_include_ignored(files):
    bad = dict(files)
    bad["firmware/mode.h"] += '\n/* #include "sil.h" */\n// #include <math.h>\n'
    assert firmware_outside_layer(bad) == [] and firmware_system_headers(bad) == []


def test_resolve_header_in_two_include_dirs_ambiguous():
    files = {"firmware/x.c": '#include "dup.h"\n', "firmware/app/dup.h": "", "host_sim/dup.h": ""}
    assert unresolved(files) == ['firmware/x.c:1: #include "dup.h" -> ?ambiguous:firmware/app/dup.h,host_sim/dup.h']
