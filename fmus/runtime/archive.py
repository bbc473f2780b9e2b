"""A ZIP writer that copies members of other archives without recompressing them: the
runtime's parts are deflated once per runtime (``layout``) and copied into every FMU that
carries them (``pack``). Plain ZIP (no ZIP64: an FMU stays under 4 GB and 65535 members)."""
from __future__ import annotations

import struct
import zipfile
import zlib
from pathlib import Path

_LOCAL = struct.Struct("<IHHHHHIIIHH")
_CENTRAL = struct.Struct("<IHHHHHHIIIHHHHHII")
_END = struct.Struct("<IHHHHIIH")
_DATE = (1980, 1, 1, 0, 0, 0)


def file_mode(mode: int) -> int:
    """The Unix mode an FMU member is stored with: a regular file readable by everyone,
    executable by everyone if ``mode`` is executable by anyone. ``zipfile.writestr`` (so
    pythonfmu's builder) stores 0600: an FMU unpacked with a tool that keeps the stored
    modes (Info-ZIP ``unzip``, bsdtar) by one user could not be read by another (its
    modelDescription.xml, resources/slavemodule.txt)."""
    return 0o100755 if mode & 0o111 else 0o100644


def member(name: str, date_time=_DATE) -> zipfile.ZipInfo:
    """A ``zipfile.ZipInfo`` for a member written with ``writestr``, deflated, mode 0644."""
    info = zipfile.ZipInfo(name, date_time)
    info.external_attr = file_mode(0) << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    return info


def _dos(date_time) -> tuple[int, int]:
    y, mo, d, h, mi, s = date_time
    return (h << 11) | (mi << 5) | (s // 2), ((y - 1980) << 9) | (mo << 5) | d


class Writer:
    """``with Writer(path) as w: w.add(name, data); w.copy(other_zip)``."""

    def __init__(self, path: Path):
        self.out = open(path, "wb")
        self.central: list[bytes] = []

    def _member(self, name: str, method: int, crc: int, packed: bytes, size: int,
                mode: int, date_time=_DATE) -> None:
        encoded = name.encode()
        flags = 0 if name.isascii() else 0x800
        time, date = _dos(date_time)
        offset = self.out.tell()
        if offset > 0xFFFFFFFF or len(self.central) >= 0xFFFF:
            raise ValueError(f"{self.out.name}: too large for a plain ZIP")
        self.out.write(_LOCAL.pack(0x04034B50, 20, flags, method, time, date, crc,
                                   len(packed), size, len(encoded), 0) + encoded)
        self.out.write(packed)
        self.central.append(_CENTRAL.pack(0x02014B50, 0x0314, 20, flags, method, time, date,
                                          crc, len(packed), size, len(encoded), 0, 0, 0, 0,
                                          mode << 16, offset) + encoded)

    def add(self, name: str, data: bytes, mode: int = 0o100644, date_time=_DATE) -> None:
        """A member holding ``data``, deflated."""
        deflate = zlib.compressobj(6, zlib.DEFLATED, -15)
        packed = deflate.compress(data) + deflate.flush()
        self._member(name, zipfile.ZIP_DEFLATED, zlib.crc32(data), packed, len(data),
                     file_mode(mode), date_time)

    def copy(self, archive: Path) -> None:
        """Every member of ``archive``, as it is stored there (its mode ``file_mode``)."""
        with zipfile.ZipFile(archive) as zf, open(archive, "rb") as raw:
            for info in zf.infolist():
                raw.seek(info.header_offset)
                header = raw.read(_LOCAL.size)
                name_length, extra_length = struct.unpack("<HH", header[26:30])
                raw.seek(name_length + extra_length, 1)
                self._member(info.filename, info.compress_type, info.CRC,
                             raw.read(info.compress_size), info.file_size,
                             file_mode(info.external_attr >> 16), info.date_time)

    def __enter__(self) -> "Writer":
        return self

    def __exit__(self, *exc) -> None:
        start = self.out.tell()
        directory = b"".join(self.central)
        self.out.write(directory)
        self.out.write(_END.pack(0x06054B50, 0, 0, len(self.central), len(self.central),
                                 len(directory), start, 0))
        self.out.close()
