#!/usr/bin/env python3
"""Fetch Unity (ThrowTheSwitch 2.6.1) from its pinned PyPI wheel into the build folder.

The wheel vyperling==0.0.4 ships Unity's C sources with their MIT licence;
it is checked against a pinned SHA-256 and only the C files are unpacked.
Nothing of it is committed. Point UNITY_DIR at your own Unity checkout's
src/ folder to skip this step.
"""
import argparse
import hashlib
import os
import subprocess
import sys
import tempfile
import zipfile

WHEEL = "vyperling==0.0.4"
WHEEL_FILE = "vyperling-0.0.4-py3-none-any.whl"
SHA256 = "028f4419cf4f49cfaed51256290718753a78cc035923fbf43acc8bcd62d205cb"
MEMBERS = ("unity.c", "unity.h", "unity_internals.h")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dest", required=True, help="folder to unpack unity.c/.h into")
    ap.add_argument("--download-dir", required=True, help="where the wheel is cached")
    args = ap.parse_args()
    os.makedirs(args.download_dir, exist_ok=True)
    wheel = os.path.join(args.download_dir, WHEEL_FILE)
    if not os.path.exists(wheel):
        subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--no-deps",
                        "--disable-pip-version-check", "--only-binary=:all:",
                        "-d", args.download_dir, WHEEL], check=True)
    with open(wheel, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    if digest != SHA256:
        os.remove(wheel)
        print(f"fetch_unity: {wheel}: sha256 {digest} != pinned {SHA256}", file=sys.stderr)
        return 1
    os.makedirs(args.dest, exist_ok=True)
    with zipfile.ZipFile(wheel) as z:
        names = {os.path.basename(n): n for n in z.namelist() if "/c/" in n}
        for m in MEMBERS + ("UNITY_LICENSE",):
            if m not in names:
                print(f"fetch_unity: {wheel}: {m} not in wheel", file=sys.stderr)
                return 1
            data = z.read(names[m])
            fd, tmp = tempfile.mkstemp(dir=args.dest)
            with os.fdopen(fd, "wb") as out:
                out.write(data)
            os.replace(tmp, os.path.join(args.dest, m))
    print(f"unity: {args.dest} from {WHEEL} (sha256 ok)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
