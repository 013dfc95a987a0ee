"""The tools' side of the ECU's seed and key (firmware_model/c/seed_key.h), one function for XCP and UDS."""

from __future__ import annotations

MASK32 = 0xFFFFFFFF


def key(seed: int, secret: int) -> int:
    """seed_key_v1: the seed xored with the secret, then two multiply-xorshift rounds."""
    k = seed ^ secret
    for _ in range(2):
        k = ((k ^ (k >> 16)) * 0x045D9F3B) & MASK32
    return k ^ (k >> 16)
