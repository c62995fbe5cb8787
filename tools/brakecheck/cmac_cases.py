# SPDX-License-Identifier: MIT
"""Random AES-128 CMAC cases (key, message) shared by the host cross-check
(tests/tools/test_cmac_cross.py) and the Cortex-M4 run (tools/cmac_pil.py), so
both judge the same messages; and the reference MAC from Python cryptography."""
from __future__ import annotations

import random

SEED = 4493          # fixed: the same cases on every run
COUNT = 1000
MAX_LEN = 100        # message lengths 0..MAX_LEN bytes, uniform
KEY_BYTES = 16


def cases(count: int = COUNT, seed: int = SEED, max_len: int = MAX_LEN) -> list[tuple[bytes, bytes]]:
    """count (key, message) pairs: a random key each and a message of random length."""
    rng = random.Random(seed)
    out = []
    for _ in range(count):
        key = rng.randbytes(KEY_BYTES)
        out.append((key, rng.randbytes(rng.randint(0, max_len))))
    return out


def reference_mac(key: bytes, msg: bytes) -> bytes:
    """The 16-byte AES-128 CMAC of msg under key, by Python cryptography (OpenSSL)."""
    from cryptography.hazmat.primitives.ciphers import algorithms
    from cryptography.hazmat.primitives.cmac import CMAC

    c = CMAC(algorithms.AES(key))
    c.update(msg)
    return c.finalize()


def tool_line(key: bytes, msg: bytes) -> str:
    """One input line of build/host/cmac_tool."""
    return f"{key.hex()} {msg.hex() if msg else '-'}"
