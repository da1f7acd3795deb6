"""Fast, linear-scaling stable argsort of non-negative integer keys.

numpy's ``np.sort`` of an int64 array uses a vectorized (AVX2/AVX-512) sort that costs about the
same per element at any size (measured on the 2-core benchmark machine: 25-36 ns per element from
0.4M to 16M), while ``np.argsort`` is 3 to 10 times slower and grows with the size (75 ns at 0.4M,
360 ns at 16M: cache misses on the index array). ``np.unique(sorted=False)`` (hashing) is slower
still (0.7-1.6 us per element). So the argsorts of the mesh stages pack each key with its index
into one int64, sort the values and read the index back from the low bits: a stable argsort at
``np.sort`` speed. When key and index do not fit into 63 bits together, two such stable passes
sort by the key's low bits and then by its high bits (least significant digit first).
"""

from __future__ import annotations

import numpy as np


def bits_for(n: int) -> int:
    """Bits needed to hold the values ``0 .. n - 1`` (at least 1)."""
    return max(1, int(n - 1).bit_length())


def argsort_keys(key: np.ndarray, key_bits: int) -> np.ndarray:
    """Stable argsort of ``key`` (N,) non-negative integers below ``2**key_bits``: (N,) int64.

    Equal keys keep their index order, so the result equals ``np.argsort(key, kind="stable")``.
    """
    return sort_keys(key, key_bits)[0]


def sort_keys(key: np.ndarray, key_bits: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`argsort_keys` and the sorted keys: ``(order, key[order])``, both (N,) int64 (the
    sorted keys come from the packed values, without a gather)."""
    key = np.asarray(key)
    n = len(key)
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    idx_bits = bits_for(n)
    low = np.int64((1 << idx_bits) - 1)
    if key_bits + idx_bits <= 63:
        packed = key.astype(np.int64) << np.int64(idx_bits)
        packed |= np.arange(n, dtype=np.int64)
        packed.sort()
        return packed & low, packed >> np.int64(idx_bits)
    room = 63 - idx_bits  # key bits that fit beside the index
    if n < (1 << 16) or 2 * room < key_bits:  # small inputs, or too wide keys: numpy's stable sort
        order = np.argsort(key, kind="stable").astype(np.int64, copy=False)
        return order, key.astype(np.int64)[order]
    # two stable passes, least significant part first (LSD): low bits, then high bits
    k64 = key.astype(np.int64)
    rest = key_bits - room
    low_part = k64 & np.int64((1 << rest) - 1)
    first = argsort_keys(low_part, rest)
    high = (k64 >> np.int64(rest))[first]
    second, high_sorted = sort_keys(high, room)
    order = first[second]
    return order, (high_sorted << np.int64(rest)) | low_part[order]


def argsort_u64(key: np.ndarray) -> np.ndarray:
    """Stable argsort of 64-bit keys (uint64, or int64 read as their bit patterns): two passes of
    :func:`argsort_keys` on the low and then the high 32 bits (least significant first)."""
    k = np.ascontiguousarray(key).view(np.uint64)
    order = argsort_keys((k & np.uint64(0xFFFFFFFF)).astype(np.int64), 32)
    high = (k[order] >> np.uint64(32)).astype(np.int64)
    return order[argsort_keys(high, 32)]


def float_sort_keys(x: np.ndarray) -> np.ndarray:
    """(N,) uint64 keys whose unsigned order is the order of the float64 values ``x`` (no NaN;
    -0.0 sorts just before 0.0)."""
    bits = np.ascontiguousarray(x, dtype=np.float64).view(np.uint64)
    sign = (bits >> np.uint64(63)).astype(bool)
    return np.where(sign, ~bits, bits | np.uint64(1 << 63))
