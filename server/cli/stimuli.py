"""`perceptlab stimuli build|plot|sheet`: the clips a design names, rendered; curves drawn; a
contact sheet of a design's faces."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from perceptlab.server.cli.common import load


def add_stimuli(parser: argparse.ArgumentParser) -> None:
    commands = parser.add_subparsers(title="stimuli commands")
    build = commands.add_parser("build", help="render the clips a design names")
    build.add_argument("files", nargs="+", type=Path)
    build.add_argument("--quiet", action="store_true")
    build.add_argument(
        "--render",
        choices=["schematic", "mesh"],
        default=None,
        help="renderer for every face clip that does not name one (make.render)",
    )
    build.add_argument(
        "--jobs",
        type=_positive_int,
        default=None,
        help="clips rendered at once, one process each (default: every core; 1: one at a time)",
    )
    build.add_argument(
        "--size",
        type=_frame_size,
        default=None,
        metavar="WxH",
        help="render at W x H pixels instead of the design's clips.width/height (previews, "
        "test builds; a later build at the design's size renders the clips again)",
    )
    build.set_defaults(run=_stimuli_build)
    plot = commands.add_parser(
        "plot", help="draw the curve families, or single built clips' curves (--clip), as PNG"
    )
    plot.add_argument("out_dir", nargs="?", type=Path, default=Path("stimuli/plots"))
    plot.add_argument(
        "--clip",
        action="append",
        type=Path,
        default=[],
        help="a built clip or its curve CSV: plot its smile, head pitch and blink (repeatable)",
    )
    plot.set_defaults(run=_stimuli_plot)
    sheet = commands.add_parser(
        "sheet",
        help="a contact sheet of a design's faces: rest, mid-blink, closed and smile peak of "
        "each character, as PNG",
    )
    sheet.add_argument("file", type=Path, help="the design (YAML)")
    sheet.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        help="the PNG written (default: the design's file name with -sheet.png)",
    )
    sheet.add_argument(
        "--render",
        choices=["schematic", "mesh"],
        default=None,
        help="renderer for every face clip that does not name one (make.render)",
    )
    sheet.add_argument(
        "--size",
        type=_frame_size,
        default=None,
        metavar="WxH",
        help="each frame at W x H pixels instead of the design's clips.width/height",
    )
    sheet.set_defaults(run=_stimuli_sheet)


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _frame_size(text: str) -> tuple[int, int]:
    """``"WxH"`` → (width, height), both even and at least 16 (what the encoder takes)."""
    width, sep, height = text.lower().partition("x")
    if not sep or not width.isdigit() or not height.isdigit():
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 160x120, got {text!r}")
    size = int(width), int(height)
    if min(size) < 16 or size[0] % 2 or size[1] % 2:
        raise argparse.ArgumentTypeError(f"width and height must be even and >= 16, got {text!r}")
    return size


def _stimuli_build(args: argparse.Namespace) -> int:
    from perceptlab.stimuli.pipeline.build import build_clips
    from perceptlab.stimuli.pipeline.identical import identical_clips

    for file in args.files:
        loaded = load(file, check_files=False)
        design = loaded.design
        specs = _specs(design)
        if args.render:
            from perceptlab.stimuli.mesh.views import use_renderer

            specs = use_renderer(specs, args.render)
        width, height = args.size or (design.clips.width, design.clips.height)
        manifest = build_clips(
            specs,
            loaded.clip_dir,
            fps=design.clips.fps,
            width=width,
            height=height,
            progress=not args.quiet,
            jobs=args.jobs,
            # Not the adaptive grid: a clip rendered on demand is not padded (padding.py), and
            # a grid clip must have the same bytes either way.
            pad={s.file for s in design.every_stimulus},
        )
        print(f"{file}: {len(specs)} clips, manifest {manifest}")
        for group in identical_clips(manifest):
            print(
                f"{file}: note: {' and '.join(group)} are one clip (the same bytes), seen once "
                "per stimulus; if that is not meant, give each a make of its own (a duration, an "
                "exemplar, an onset_frame)",
                file=sys.stderr,
            )
    return 0


def _specs(design):  # type: ignore[no-untyped-def]
    """Every clip a design names as ClipSpecs, the adaptive grid's too."""
    from perceptlab.server.design.adaptive import grid_clips
    from perceptlab.stimuli.pipeline.build import ClipSpec

    return [
        ClipSpec(stimulus=s.id, file=s.file, levels=dict(s.levels), make=dict(s.make))
        for s in design.every_stimulus + grid_clips(design)
    ]


def _stimuli_sheet(args: argparse.Namespace) -> int:
    from perceptlab.stimuli.pipeline.sheet import contact_sheet, write_png

    design = load(args.file, check_files=False).design
    width, height = args.size or (design.clips.width, design.clips.height)
    image = contact_sheet(
        _specs(design),
        width=width,
        height=height,
        render=args.render,
        title=f"{design.slug}: {design.title} ({args.file.name}, {width} x {height})",
    )
    out = args.output or Path(f"{args.file.stem}-sheet.png")
    write_png(out, image)
    print(f"{args.file}: {out} ({image.shape[1]} x {image.shape[0]} pixels)")
    return 0


def _stimuli_plot(args: argparse.Namespace) -> int:
    from perceptlab.stimuli.models.plot import plot_clip, plot_families

    paths = [plot_clip(c, args.out_dir) for c in args.clip] or plot_families(args.out_dir)
    for path in paths:
        print(path)
    return 0
