"""Encode RGB frame arrays as browser-playable video with the ffmpeg shipped in imageio-ffmpeg.

Notes
-----
``.mp4`` is written as H.264 (libx264, yuv420p, ``+faststart`` so the moov atom comes first and a
browser can start playing before the download ends); ``.webm`` as VP9 (libvpx-vp9, yuv420p).
Metadata is stripped, the bit-exact flags set and the encoder runs on one thread, so the same frames
give the same bytes on any machine (x264's output depends on its thread count, which would otherwise
follow the number of cores), which keeps the sha256 column of a manifest stable across rebuilds. The
build runs one encoder per worker process (:mod:`~.workers`), so one thread each uses the cores
without oversubscribing them.

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> frames = np.zeros((4, 32, 32, 3), dtype=np.uint8)
>>> out = pathlib.Path(tempfile.mkdtemp()) / "black.mp4"
>>> encode(frames, out, fps=30).name
'black.mp4'
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import imageio_ffmpeg
import numpy as np

CODECS: dict[str, list[str]] = {
    ".mp4": [
        "-c:v",
        "libx264",
        "-preset",
        "veryfast",
        "-crf",
        "18",
        "-profile:v",
        "high",
        "-movflags",
        "+faststart",
    ],
    ".webm": [
        "-c:v",
        "libvpx-vp9",
        "-b:v",
        "0",
        "-crf",
        "32",
        "-deadline",
        "realtime",
        "-cpu-used",
        "8",
    ],
}


def encode(frames: np.ndarray, path: Path, *, fps: int) -> Path:
    """Write ``frames`` (n × height × width × 3, uint8 RGB) to ``path``.

    The file is written to a temporary name first and renamed, so an interrupted build never leaves
    a truncated clip under the final name.

    Parameters
    ----------
    frames : numpy.ndarray
        Frames as ``uint8`` RGB, shape ``(n, height, width, 3)``; height and width must be even
        (yuv420p subsamples chroma by two).
    path : pathlib.Path
        Output file; its suffix chooses the codec (``.mp4`` → H.264, ``.webm`` → VP9).
    fps : int
        Frame rate written into the stream.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        If the suffix is not ``.mp4``/``.webm`` (field ``file``) or the frame shape is unusable
        (field ``frames``).
    RuntimeError
        If ffmpeg fails; the message carries ffmpeg's stderr.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in CODECS:
        raise ValueError(f"file: {path.name!r} must end in .mp4 or .webm")
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
        raise ValueError(f"frames: expected uint8 (n, h, w, 3), got {frames.dtype} {frames.shape}")
    n, height, width, _ = frames.shape
    if n < 1 or height % 2 or width % 2:
        raise ValueError(f"frames: need n >= 1 and even width/height, got {frames.shape}")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}{suffix}")
    cmd = [
        imageio_ffmpeg.get_ffmpeg_exe(),
        "-y",
        "-loglevel",
        "error",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
        "-s",
        f"{width}x{height}",
        "-r",
        str(fps),
        "-i",
        "-",
        "-an",
        "-pix_fmt",
        "yuv420p",
        *CODECS[suffix],
        "-threads",
        "1",
        "-map_metadata",
        "-1",
        "-fflags",
        "+bitexact",
        "-flags:v",
        "+bitexact",
        str(tmp),
    ]
    try:
        proc = subprocess.run(
            cmd, input=np.ascontiguousarray(frames).tobytes(), capture_output=True
        )
    except BaseException:  # interrupted (a build stopped): leave no partial file behind
        tmp.unlink(missing_ok=True)
        raise
    if proc.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise RuntimeError(f"ffmpeg failed for {path.name}: {proc.stderr.decode(errors='replace')}")
    os.replace(tmp, path)
    return path
