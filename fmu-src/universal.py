"""Merge thin Mach-O libraries into one universal ("fat") library, as `llvm-lipo -create` lays it out, for
machines without llvm: `python fmu-src/universal.py OUT THIN...` (the Makefile uses llvm-lipo when present).

Layout (Apple's <mach-o/fat.h>): a big-endian fat_header (magic 0xcafebabe, number of slices), one fat_arch
per slice (cputype, cpusubtype, offset, size, align as a power of two), then each slice at an offset aligned
to its CPU's page size: 2^14 for arm64, 2^12 otherwise. tests/test_platforms.py checks the output against
llvm-lipo's, byte for byte."""
from __future__ import annotations

import struct
import sys
from pathlib import Path

FAT_MAGIC = 0xCAFEBABE
THIN_MAGIC_64 = 0xFEEDFACF          # a 64-bit Mach-O file, little-endian on both of our CPUs
CPU_TYPE_ARM64 = 0x0100000C


def slice_info(data: bytes, name: str) -> tuple[int, int, int]:
    """(cputype, cpusubtype, alignment exponent) of a thin 64-bit Mach-O file."""
    if len(data) < 12 or struct.unpack_from("<I", data)[0] != THIN_MAGIC_64:
        raise SystemExit(f"{name}: not a thin 64-bit Mach-O file")
    cputype, cpusubtype = struct.unpack_from("<ii", data, 4)
    return cputype, cpusubtype, 14 if cputype == CPU_TYPE_ARM64 else 12


def merge(slices: list[bytes], names: list[str]) -> bytes:
    """The universal file of the thin files `slices`, in the given order."""
    infos = [slice_info(d, n) for d, n in zip(slices, names)]
    if len({i[0] for i in infos}) != len(infos):
        raise SystemExit("two slices of the same CPU type")
    header = struct.pack(">II", FAT_MAGIC, len(slices))
    offset, entries = 8 + 20 * len(slices), []
    for data, (cputype, cpusubtype, align) in zip(slices, infos):
        offset = -(-offset // (1 << align)) * (1 << align)
        entries.append((cputype, cpusubtype, offset, len(data), align))
        offset += len(data)
    out = bytearray(header + b"".join(struct.pack(">iiIII", *e) for e in entries))
    for data, (_, _, at, _, _) in zip(slices, entries):
        out += bytes(at - len(out)) + data
    return bytes(out)


def main(argv: list[str]) -> None:
    """OUT THIN...: write the universal file OUT."""
    if len(argv) < 2:
        raise SystemExit("usage: universal.py OUT THIN...")
    Path(argv[0]).write_bytes(merge([Path(p).read_bytes() for p in argv[1:]], argv[1:]))


if __name__ == "__main__":
    main(sys.argv[1:])
