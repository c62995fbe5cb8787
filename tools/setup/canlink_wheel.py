"""PEP 517 build backend of the staged canlink distribution (tools/canlink/pyproject.toml).

The venv has setuptools without the wheel package, and requirements.txt is not to grow for one
local package, so this backend builds the wheel itself: a zip of the package folder named in
[tool.canlink-wheel] with the .dist-info pip needs (METADATA, WHEEL, entry_points.txt, RECORD),
from the [project] table. Pure Python, no dependencies; used only through `make canlink-plugin`.
"""

from __future__ import annotations

import base64
import hashlib
import os
import tomllib
import zipfile

TAG = "py3-none-any"


def _project() -> tuple[dict, str]:
    with open("pyproject.toml", "rb") as f:
        doc = tomllib.load(f)
    return doc["project"], doc["tool"]["canlink-wheel"]["package"]


def _dist(name: str) -> str:
    return name.replace("-", "_")


def _metadata(proj: dict) -> str:
    lines = ["Metadata-Version: 2.1", f"Name: {proj['name']}", f"Version: {proj['version']}",
             f"Summary: {proj.get('description', '')}"]
    if "requires-python" in proj:
        lines.append(f"Requires-Python: {proj['requires-python']}")
    lines += [f"Requires-Dist: {d}" for d in proj.get("dependencies", [])]
    return "\n".join(lines) + "\n"


def _entry_points(proj: dict) -> str:
    out = []
    for group, eps in sorted(proj.get("entry-points", {}).items()):
        out.append(f"[{group}]")
        out += [f"{k} = {v}" for k, v in sorted(eps.items())]
        out.append("")
    return "\n".join(out)


def _record_line(arcname: str, data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode("ascii")
    return f"{arcname},sha256={digest},{len(data)}"


def get_requires_for_build_wheel(config_settings=None):
    return []


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    proj, package = _project()
    dist = _dist(proj["name"])
    info = f"{dist}-{proj['version']}.dist-info"
    files: list[tuple[str, bytes]] = []
    for root, dirs, names in os.walk(package):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for n in sorted(names):
            if n.endswith((".pyc", ".pyo")):
                continue
            path = os.path.join(root, n)
            with open(path, "rb") as f:
                files.append((path.replace(os.sep, "/"), f.read()))
    files.append((f"{info}/METADATA", _metadata(proj).encode()))
    files.append((f"{info}/WHEEL", f"Wheel-Version: 1.0\nGenerator: canlink_wheel\nRoot-Is-Purelib: true\n"
                                   f"Tag: {TAG}\n".encode()))
    files.append((f"{info}/entry_points.txt", _entry_points(proj).encode()))
    record = [_record_line(a, d) for a, d in files] + [f"{info}/RECORD,,"]
    files.append((f"{info}/RECORD", ("\n".join(record) + "\n").encode()))
    name = f"{dist}-{proj['version']}-{TAG}.whl"
    with zipfile.ZipFile(os.path.join(wheel_directory, name), "w", zipfile.ZIP_DEFLATED) as z:
        for arcname, data in files:
            z.writestr(zipfile.ZipInfo(arcname, date_time=(1980, 1, 1, 0, 0, 0)), data)
    return name
