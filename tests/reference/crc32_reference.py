#!/usr/bin/env python3
"""Independent reference for dfq_crc32: Python's zlib.crc32 (the zlib implementation).
Prints the CRC of the vectors that tests/test_crc32.c checks, and of a 1 MiB pseudo-random
buffer whose bytes are b[i] = (i * 2654435761 >> 13) & 0xff (computed the same way in C).
Output: crc32_reference.txt beside this script."""
import zlib

VECTORS = [b"", b"a", b"abc", b"123456789", b"The quick brown fox jumps over the lazy dog",
           bytes(32), bytes([0xff]) * 32]

for v in VECTORS:
    print("%-48r 0x%08x" % (v, zlib.crc32(v)))

N = 1 << 20
buf = bytes(((i * 2654435761) >> 13) & 0xff for i in range(N))
print("pattern 1MiB                                     0x%08x" % zlib.crc32(buf))
print("pattern first 1000 bytes                         0x%08x" % zlib.crc32(buf[:1000]))
