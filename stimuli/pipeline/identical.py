"""Clips of different files with the same bytes, read off a build's manifest.

Two stimuli whose clips are byte for byte the same show a participant one clip twice under two
names: a practice clip that is also a rated one makes its first rating a second viewing, and two
"exemplars" that are one clip halve a cell's variety. Clips are published under the hash of their
bytes, so a browser also takes the second from its cache. A design that means to show one clip
twice names one file twice instead.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from perceptlab.stimuli.pipeline.build import read_manifest

__all__ = ["identical_clips"]


def identical_clips(manifest: Path) -> list[list[str]]:
    """Groups of two or more clip files of ``manifest`` that have the same sha256.

    Parameters
    ----------
    manifest : pathlib.Path
        A ``manifest.csv`` written by :func:`~.build.build_clips`.

    Returns
    -------
    list of list of str
        Each group's files in manifest order, the groups in the order of their first file; empty
        when every file's bytes are its own.

    Examples
    --------
    Two linear blinks of one duration starting on one frame are one clip:

    >>> import tempfile
    >>> from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips
    >>> out = Path(tempfile.mkdtemp())
    >>> same = {"model": "blink", "profile": "SL", "duration_frames": 9, "blur": "none"}
    >>> specs = [ClipSpec("a", "a.mp4", {}, same), ClipSpec("b", "b.mp4", {}, same)]
    >>> identical_clips(build_clips(specs, out, width=64, height=48, progress=False))
    [['a.mp4', 'b.mp4']]
    """
    by_bytes: dict[str, list[str]] = defaultdict(list)
    for row in read_manifest(Path(manifest)).values():
        by_bytes[row["sha256"]].append(row["file"])  # a build's files are unique
    return [files for files in by_bytes.values() if len(files) > 1]
