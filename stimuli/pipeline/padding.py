"""Pad a design's clips to one size, so that a clip's length in bytes tells no level apart.

A clip's size follows what it shows (a 13-frame clip is larger than a 9-frame one, a smooth
curve compresses better than an abrupt one), so ``Content-Length`` alone would tell a
participant, or anyone between them and the server, which condition a trial is. After a build
every clip it renders is made as long as the longest one plus :data:`PAD_MIN` bytes, rounded up
to a multiple of :data:`QUANTUM` (so that a rebuild of one clip seldom changes the size of the
others), with padding the formats define as having no content, which players and decoders skip:

- **MP4** (ISO BMFF): a top-level ``free`` box appended after the last box (ISO/IEC 14496-12,
  8.1.2: "the contents of a free-space box are irrelevant and may be ignored");
- **WebM** (Matroska/EBML): an ``EBML Void`` element (ID ``0xEC``) appended after the
  ``Segment``; Void elements may occur at any level and are skipped by readers.

The padding is recognised again (:func:`natural_size`), so padding is idempotent and a later
build that renders a longer clip pads the others anew: the padding is always the last element
of the file and nothing else is ever removed. Files are rewritten atomically (a temporary file
then :func:`os.replace`), as a clip is written, so a server reading them sees no half-padded
clip. The duration and frames are untouched (the ``moov`` box comes before ``mdat`` and the pad).
"""

from __future__ import annotations

import os
import secrets
import struct
from collections.abc import Iterable
from pathlib import Path

PAD_MIN = 16  # the smallest pad: a free box header with 8 bytes, a Void element of 16
QUANTUM = 1024  # the size of every clip is a multiple of it
MP4_FREE = b"free"
EBML_VOID = 0xEC
EBML_HEADER = 0x1A45DFA3
EBML_SEGMENT = 0x18538067


def natural_size(path: Path) -> int:
    """The size of the clip without the padding this module appends (its size if it has none)."""
    data = path.read_bytes()
    if path.suffix.lower() == ".webm":
        return _webm_natural(data)
    return _mp4_natural(data)


def pad_to(path: Path, size: int) -> bool:
    """Make the clip exactly `size` bytes long with a padding element; False if it already is.

    Raises ValueError when the clip without padding is longer than ``size - PAD_MIN`` or its
    container is not one this module reads (a WebM whose Segment has an unknown size)."""
    current = path.stat().st_size
    natural = natural_size(path)
    if current == size and natural < size:
        return False
    if size - natural < PAD_MIN:
        raise ValueError(f"{path.name}: {natural} bytes cannot be padded to {size}")
    body = path.read_bytes()[:natural]
    length = size - natural
    if path.suffix.lower() == ".webm":
        pad = bytes([EBML_VOID, 0x01]) + (length - 9).to_bytes(7, "big") + bytes(length - 9)
    else:
        pad = struct.pack(">I4s", length, MP4_FREE) + bytes(length - 8)
    tmp = path.with_name(f".{path.stem}.pad{os.getpid()}-{secrets.token_hex(4)}{path.suffix}")
    try:
        tmp.write_bytes(body + pad)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return True


def pad_all(paths: Iterable[Path]) -> list[Path]:
    """Pad every clip to one size: the longest without padding plus :data:`PAD_MIN` bytes,
    rounded up to a multiple of :data:`QUANTUM`. Return the clips rewritten (none when they are
    of that size already)."""
    paths = list(paths)
    if not paths:
        return []
    size = -(-(max(natural_size(path) for path in paths) + PAD_MIN) // QUANTUM) * QUANTUM
    return [path for path in paths if pad_to(path, size)]


def _mp4_natural(data: bytes) -> int:
    """Where the last top-level box starts, if it is a ``free`` box running to the end."""
    at, last = 0, None
    while at + 8 <= len(data):
        size, kind = struct.unpack(">I4s", data[at : at + 8])
        if size == 1:
            (size,) = struct.unpack(">Q", data[at + 8 : at + 16])
        elif size == 0:
            size = len(data) - at
        if size < 8 or at + size > len(data):
            return len(data)  # not a box structure this module wrote after
        last = (at, kind)
        at += size
    if last is not None and last[1] == MP4_FREE and at == len(data):
        return last[0]
    return len(data)


def _vint(data: bytes, at: int) -> tuple[int, int, bool]:
    """An EBML variable-length integer at `at`: (value, length, all-ones i.e. unknown size)."""
    first = data[at]
    length = 9 - first.bit_length()
    if not 1 <= length <= 8:
        raise ValueError("not an EBML variable-length integer")
    value = first & ((1 << (8 - length)) - 1)
    for byte in data[at + 1 : at + length]:
        value = (value << 8) | byte
    return value, length, value == (1 << (7 * length)) - 1


def _webm_natural(data: bytes) -> int:
    """Where a Void element after the Segment starts, if the file ends with one."""
    at = 0
    while at < len(data):
        first = data[at]
        id_length = 9 - first.bit_length()
        if not 1 <= id_length <= 4 or at + id_length >= len(data):
            break
        element = int.from_bytes(data[at : at + id_length], "big")
        size, size_length, unknown = _vint(data, at + id_length)
        end = at + id_length + size_length + size
        if unknown:
            raise ValueError("a WebM Segment of unknown size cannot be padded")
        if element == EBML_VOID and end == len(data):
            return at
        if element not in (EBML_HEADER, EBML_SEGMENT, EBML_VOID) or end > len(data):
            break
        at = end
    return len(data)
