"""Where the blinks of a smile animation go: the thesis's guideline (Ch6 §6.1).

Examples
--------
>>> place_blinks(90, 240, 30, 300)
[30, 232]
"""

from __future__ import annotations


def place_blinks(
    onset: int,
    offset: int,
    fps: float,
    n_frames: int,
    *,
    lead_s: float = 2.0,
    before_offset_s: float = 0.25,
) -> list[int]:
    """Closed-eye frames for blinks in a smile animation, by the thesis's guideline.

    Ch6 §6.1: "Eye blinks should occur well in advance of the start of the smile (2 seconds) and
    very close to the smile end (less than half a second), before the face reaches a fully
    neutral position." One blink goes ``lead_s`` before ``onset`` if that frame is in the clip,
    one ``before_offset_s`` before ``offset`` (never before the onset).

    Parameters
    ----------
    onset, offset : int
        Smile start and end frames in the clip.
    fps : float
        Frame rate of the clip.
    n_frames : int
        Clip length in frames.
    lead_s, before_offset_s : float
        Seconds before onset and before offset (``before_offset_s`` must be < 0.5).

    Returns
    -------
    list of int
        Frames at which the eye is closed, in time order.
    """
    if not 0 <= onset <= offset < n_frames:
        raise ValueError(
            f"onset/offset: need 0 <= onset <= offset < n_frames, got {onset}, {offset}, {n_frames}"
        )
    if not 0 <= before_offset_s < 0.5:
        raise ValueError(f"before_offset_s: the guideline says < 0.5 s, got {before_offset_s}")
    frames = []
    early = int(round(onset - lead_s * fps))
    if early >= 0:
        frames.append(early)
    frames.append(max(int(round(offset - before_offset_s * fps)), onset))
    return frames
