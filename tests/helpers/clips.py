"""Real H.264 clips for a design, as `perceptlab stimuli build` makes them."""

from __future__ import annotations

from pathlib import Path


def build_design_clips(yaml_path: Path) -> None:
    from perceptlab.server.design.loading import load_design
    from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips

    loaded = load_design(yaml_path, check_files=False)
    design = loaded.design
    specs = [ClipSpec(s.id, s.file, dict(s.levels), dict(s.make)) for s in design.every_stimulus]
    clips = design.clips
    build_clips(
        specs,
        loaded.clip_dir,
        fps=clips.fps,
        width=clips.width,
        height=clips.height,
        progress=False,
    )
