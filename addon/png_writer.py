# SPDX-License-Identifier: GPL-3.0-or-later
"""A streaming PNG writer: 8-bit RGB rows in, a file out, a band of rows in memory at a time.

Saving through a Blender image needs the whole picture as float32 (16 bytes a pixel) plus the
image's own buffer; this writes the rows as they come (PNG specification, ISO/IEC 15948: signature,
IHDR, IDAT chunks of zlib data where each row starts with its filter type, IEND; each chunk is
length, type, data, CRC-32 of type and data). Pure Python and numpy.
"""

import struct
import zlib

SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _chunk(kind, data):
    return (
        struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    )


class Writer:
    """with Writer(path, width, height) as png: png.rows(uint8 array (n, width, 3), top row first)."""

    def __init__(self, path, width, height):
        self.path, self.width, self.height = path, int(width), int(height)
        self.written = 0

    def __enter__(self):
        self.file = open(self.path, "wb")
        self.zip = zlib.compressobj(6)
        header = struct.pack(">IIBBBBB", self.width, self.height, 8, 2, 0, 0, 0)  # 8-bit RGB
        self.file.write(SIGNATURE + _chunk(b"IHDR", header))
        return self

    def rows(self, band):
        """Append rows: a (n, width, 3) uint8 array, the top row of the band first."""
        n = band.shape[0]
        if band.shape[1:] != (self.width, 3) or band.dtype.name != "uint8":
            raise ValueError(f"rows must be (n, {self.width}, 3) uint8, got {band.shape} {band.dtype}")
        raw = bytearray()
        for row in band:
            raw += b"\x00"  # filter type None
            raw += row.tobytes()
        data = self.zip.compress(bytes(raw))
        if data:
            self.file.write(_chunk(b"IDAT", data))
        self.written += n

    def __exit__(self, kind, value, tb):
        try:
            if kind is None:
                if self.written != self.height:
                    raise ValueError(f"{self.written} rows written, the PNG has {self.height}")
                self.file.write(_chunk(b"IDAT", self.zip.flush()) + _chunk(b"IEND", b""))
        finally:
            self.file.close()
        return False
