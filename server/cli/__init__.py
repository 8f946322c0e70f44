"""The `perceptlab` command. Every subcommand reads the same settings (DATABASE_URL, ...)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

# Subcommands import what they need when they run: `perceptlab --help` stays instant.


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "run"):
        parser.print_help()
        return 2
    try:
        return args.run(args) or 0
    except (ValueError, RuntimeError) as error:
        from perceptlab.server.design.loading import DesignError

        # A design's problems are already FILE:LINE:COLUMN lines; other errors get the prefix.
        print(error if isinstance(error, DesignError) else f"perceptlab: {error}", file=sys.stderr)
        return 1


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="perceptlab", description=__doc__)
    commands = parser.add_subparsers(title="commands")

    serve = commands.add_parser("serve", help="serve every design in a folder")
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument("--port", type=int, default=8000)
    serve.add_argument("--experiments", type=Path, help="folder of designs (default experiments/)")
    serve.add_argument("--workers", type=int, default=1)
    serve.add_argument(
        "--forwarded-allow-ips",
        default=None,
        help="addresses of the reverse proxies whose X-Forwarded-For/-Proto to trust, comma-"
        "separated, or '*' when only the proxy can reach the app (default: 127.0.0.1, or "
        "$FORWARDED_ALLOW_IPS); the participant's address then comes from the proxy",
    )
    serve.add_argument(
        "--access-log", action="store_true", help="log every request (secrets are redacted)"
    )
    serve.set_defaults(run=_serve)

    db = commands.add_parser("db", help="database commands")
    db_commands = db.add_subparsers(title="db commands")
    upgrade = db_commands.add_parser("upgrade", help="apply the migrations")
    upgrade.set_defaults(run=_db_upgrade)

    export = commands.add_parser("export", help="export an experiment's responses")
    export.add_argument("slug")
    export.add_argument(
        "--format",
        choices=["csv", "json", "psych-ds"],
        default="csv",
        help="psych-ds: a Psych-DS dataset in the folder -o DIR",
    )
    export.add_argument("-o", "--output", type=Path)
    export.add_argument("--columns", action="store_true", help="list the columns and their meaning")
    export.add_argument("--include-pilot", action="store_true", help="add the pilot sessions")
    export.set_defaults(run=_export)

    validate = commands.add_parser("validate", help="check design files")
    validate.add_argument("files", nargs="+", type=Path)
    validate.add_argument("--no-files", action="store_true", help="do not check the clip files")
    validate.set_defaults(run=_validate)

    plan = commands.add_parser("schedule", help="print the trials a design gives participants")
    plan.add_argument("file", type=Path)
    plan.add_argument("--participants", type=int, default=1)
    plan.add_argument("--seed", type=int, default=1)
    plan.add_argument("--format", choices=["json", "text"], default="json")
    plan.set_defaults(run=_schedule)

    schema = commands.add_parser("schema", help="print the JSON Schema of the design YAML")
    schema.set_defaults(run=_schema)

    stimuli = commands.add_parser("stimuli", help="build clips")
    stimuli_commands = stimuli.add_subparsers(title="stimuli commands")
    build = stimuli_commands.add_parser("build", help="render the clips a design names")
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
    plot = stimuli_commands.add_parser(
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

    codes = commands.add_parser(
        "codes", help="the completed sessions' panel ids and codes, for the panel's approval"
    )
    codes.add_argument("slug")
    codes.add_argument("--format", choices=["tsv", "csv", "json"], default="tsv")
    codes.add_argument("-o", "--output", type=Path)
    codes.set_defaults(run=_codes)

    clips = commands.add_parser("clips", help="clips under their published names")
    clips_commands = clips.add_subparsers(title="clips commands")
    publish = clips_commands.add_parser(
        "publish",
        help="copy an experiment's clips into DIR/SLUG/ under their published (content-hash) "
        "names, to upload to PERCEPTLAB_CLIP_BASE_URL",
    )
    publish.add_argument("slug")
    publish.add_argument("dir", nargs="?", type=Path)
    publish.add_argument(
        "--experiments", type=Path, help="folder of designs (default experiments/)"
    )
    publish.add_argument(
        "--print-map", action="store_true", help="print each design file and its published name"
    )
    publish.set_defaults(run=_clips_publish)

    question = commands.add_parser(
        "mturk-question", help="print the ExternalQuestion XML for an MTurk-style panel"
    )
    question.add_argument("slug")
    question.add_argument("--url", required=True, help="the public base URL, e.g. https://lab.org")
    question.add_argument("--frame-height", type=int, default=800)
    question.set_defaults(run=_mturk_question)

    _prolific_parser(commands)
    __import__("perceptlab.server.cli.people", fromlist=["register"]).register(commands)

    from perceptlab.server.cli import running as running_cli
    from perceptlab.server.planning import bots as simulate

    running_cli.add_parsers(commands)  # pilot-url, recruiting

    bots = commands.add_parser("simulate", help="simulated participants through the HTTP API")
    simulate.add_arguments(bots)
    bots.set_defaults(run=simulate.run)

    from perceptlab.server.cli import lock as lock_cli
    from perceptlab.server.cli import power as power_cli

    power = commands.add_parser("power", help="power of the declared analysis, by simulation")
    power_cli.add_arguments(power)
    power.set_defaults(run=power_cli.run)
    lock = commands.add_parser("lock", help="preregister: freeze design, analysis and exclusions")
    lock_cli.add_arguments(lock)
    lock.set_defaults(run=lock_cli.run)

    from perceptlab.analysis import cli as analysis_cli

    analyze = commands.add_parser(
        "analyze", help="repeated-measures ANOVA and post hoc, on a CSV or an experiment's data"
    )
    analyze.add_argument("slug", nargs="?", help="analyse this experiment's stored responses")
    analyze.add_argument(
        "--include-pilot", action="store_true", help="with SLUG: analyse the pilot sessions too"
    )
    analysis_cli.add_arguments(analyze)
    analyze.add_argument(
        "--figures", type=Path, help="with SLUG of a choice design: write its figures (PNG) here"
    )
    analyze.add_argument(
        "--n-boot",
        type=int,
        default=None,
        help="with SLUG of a choice design: bootstrap resamples of the thresholds (default 1000)",
    )
    analyze.set_defaults(run=_analyze)
    return parser


def _prolific_parser(commands) -> None:
    """`perceptlab prolific ...`: the study on Prolific, through its API (PROLIFIC_API_TOKEN)."""
    prolific = commands.add_parser(
        "prolific",
        help="create, publish and review a Prolific study, pay bonuses (PROLIFIC_API_TOKEN)",
        description="Prolific's API with the token in PROLIFIC_API_TOKEN (PROLIFIC_API_URL: "
        "another service). review and bonus only print what they would do unless --apply.",
    )
    sub = prolific.add_subparsers(title="prolific commands")
    create = sub.add_parser("create", help="create a draft study from a design file")
    create.add_argument("file", type=Path, help="the design YAML (recruitment: prolific)")
    create.add_argument("--url", required=True, help="the public base URL, e.g. https://lab.org")
    create.add_argument("--reward", required=True, help="per participant, e.g. 2.50 (currency)")
    create.add_argument("--minutes", type=int, help="estimated minutes (default: from the clips)")
    create.add_argument("--seconds-per-response", type=float, default=4.0)
    create.add_argument("--overhead-minutes", type=float, default=2.0)
    create.add_argument(
        "--devices", default="desktop", help="comma-separated: desktop,tablet,mobile"
    )
    create.add_argument("--dry-run", action="store_true", help="print the request, send nothing")
    create.set_defaults(run=_prolific("create"))

    publish = sub.add_parser("publish", help="publish a draft study (recruiting starts)")
    publish.add_argument("study", help="the Prolific study id")
    publish.set_defaults(run=_prolific("publish"))

    listing = sub.add_parser("submissions", help="list a study's submissions")
    listing.add_argument("study", help="the Prolific study id")
    listing.add_argument("--format", choices=["text", "json"], default="text")
    listing.set_defaults(run=_prolific("submissions"))

    review = sub.add_parser(
        "review", help="approve completed sessions the exclusion rules keep; reject/return others"
    )
    review.add_argument("slug", help="the experiment whose sessions and rules decide")
    review.add_argument("study", help="the Prolific study id")
    review.add_argument("--excluded", choices=["reject", "return"], default="reject")
    review.add_argument("--apply", action="store_true", help="do it (default: print only)")
    review.set_defaults(run=_prolific("review"))

    bonus = sub.add_parser("bonus", help="pay bonuses: set them up, then pay")
    bonus.add_argument("study", help="the Prolific study id")
    amounts = bonus.add_mutually_exclusive_group(required=True)
    amounts.add_argument("--csv", type=Path, help="participant_id,amount lines")
    amounts.add_argument("--amount", help="this much to every approved participant, e.g. 0.50")
    bonus.add_argument("--apply", action="store_true", help="pay (default: print only)")
    bonus.set_defaults(run=_prolific("bonus"))


def _settings():
    from perceptlab.server.config import get_settings

    return get_settings()


def _serve(args: argparse.Namespace) -> int:
    import os

    import uvicorn
    from perceptlab.server.config import get_settings

    if args.experiments is not None:
        os.environ["PERCEPTLAB_EXPERIMENTS_DIR"] = str(args.experiments)
        get_settings.cache_clear()
    from perceptlab.server.http.app import create_app
    from perceptlab.server.http.logs import log_config

    generated = _settings().admin_token is None and _settings().environment == "development"
    if generated:  # the dashboard works out of the box on a laptop, and its login lasts restarts
        from perceptlab.server.cli.running import development_token

        token = development_token(_settings().database_url)
        if token is not None:
            os.environ["PERCEPTLAB_ADMIN_TOKEN"] = token
            get_settings.cache_clear()
    app = create_app()  # fails early, with a clear message, on an out-of-date database
    # (each design that is not served has been logged, with its first problem)
    base = f"http://{args.host}:{args.port}"
    for slug in app.state.registry.slugs():
        print(f"Participant URL: {base}/e/{slug}", flush=True)
    print(f"Dashboard: {base}/admin/login", flush=True)
    if generated:  # shown once, on the terminal of whoever started the server
        print(
            f"Admin token (development, kept across restarts): {_settings().admin_token}",
            flush=True,
        )
    options = {
        "host": args.host,
        "port": args.port,
        "log_config": log_config(),
        "access_log": args.access_log or args.workers > 1,
        "proxy_headers": True,
        "forwarded_allow_ips": args.forwarded_allow_ips,  # None: uvicorn's default (loopback)
    }
    if args.workers > 1:  # each worker builds its own app from the same settings
        uvicorn.run("perceptlab.server.http.asgi:app", workers=args.workers, **options)
    else:
        uvicorn.run(app, **options)
    return 0


def _db_upgrade(_args: argparse.Namespace) -> int:
    from perceptlab.server.store.migrate import upgrade

    url = _settings().database_url
    upgrade(url)
    print(f"database at the newest migration: {url}")
    return 0


def _export(args: argparse.Namespace) -> int:
    from perceptlab.server.data.export import describe, export_rows, to_csv, to_json
    from perceptlab.server.store.db import make_engine, make_sessionmaker

    if args.format == "psych-ds" and not args.columns:
        from perceptlab.server.data.psychds import write_dataset

        if args.output is None:
            raise ValueError("--format psych-ds writes a folder: give it with -o DIR")
        with make_sessionmaker(make_engine(_settings().database_url))() as session:
            written = write_dataset(session, args.slug, args.output, args.include_pilot)
        print(f"wrote {len(written)} files of a Psych-DS dataset in {args.output}", file=sys.stderr)
        return 0
    with make_sessionmaker(make_engine(_settings().database_url))() as session:
        columns, rows = export_rows(session, args.slug, include_pilot=args.include_pilot)
    if args.columns:
        docs = describe(columns)
        text = "".join(f"{name:<18} {docs[name]}\n" for name in columns)
    else:
        text = to_csv(columns, rows) if args.format == "csv" else to_json(columns, rows)
    _write(text, args.output)
    return 0


def _codes(args: argparse.Namespace) -> int:
    import csv
    import io

    from perceptlab.server.data.codes import completion_codes
    from perceptlab.server.store.db import make_engine, make_sessionmaker

    with make_sessionmaker(make_engine(_settings().database_url))() as session:
        columns, rows = completion_codes(session, args.slug)
    if args.format == "json":
        text = json.dumps({"columns": columns, "rows": rows}, indent=1) + "\n"
    else:
        buffer = io.StringIO()
        delimiter = "\t" if args.format == "tsv" else ","
        writer = csv.DictWriter(buffer, columns, delimiter=delimiter, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        text = buffer.getvalue()
    _write(text, args.output)
    return 0


def _clips_publish(args: argparse.Namespace) -> int:
    """Every clip of every version (the designs folder's and the database's), renamed."""
    from perceptlab.server.catalog.clips import ClipLibrary, design_files, publish
    from perceptlab.server.catalog.registry import stored_designs
    from perceptlab.server.store.db import make_engine, make_sessionmaker

    if args.dir is None and not args.print_map:
        raise ValueError("give the folder to write the clips to (DIR), or --print-map")
    loaded = _design_of_slug(args.slug, args.experiments or _settings().experiments_dir)
    designs = [loaded.design]
    try:
        with make_sessionmaker(make_engine(_settings().database_url))() as session:
            designs += stored_designs(session, args.slug)
    except Exception as error:  # no database yet: the current design's clips are all there is
        print(f"perceptlab: older versions not read from the database: {error}", file=sys.stderr)
    library = ClipLibrary(loaded.clip_dir)
    missing = sorted({file for design in designs for file in library.add(design_files(design))})
    if missing:
        raise ValueError(f"clip files not found in {loaded.clip_dir}: {', '.join(missing)}")
    if args.print_map:
        for clip in library.clips():
            print(f"{clip.file}\t{clip.name}")
    if args.dir is not None:
        target = args.dir / args.slug
        copied = publish(library, target)
        print(
            f"{target}: {len(library.clips())} clips ({copied} copied); upload {args.dir} so that "
            f"PERCEPTLAB_CLIP_BASE_URL/{args.slug}/NAME serves them",
            file=sys.stderr,
        )
    return 0


def _design_of_slug(slug: str, folder: Path):
    from perceptlab.server.design.loading import DesignError

    for path in sorted(folder.glob("*.yaml")):
        try:
            loaded = _load(path, check_files=False)
        except DesignError:
            continue
        if loaded.design.slug == slug:
            return loaded
    raise ValueError(f"slug: no design with slug '{slug}' in {folder}")


def _validate(args: argparse.Namespace) -> int:
    failed = 0
    for file in args.files:
        try:
            loaded = _load(file, check_files=not args.no_files)
        except _design_error() as error:
            print(error, file=sys.stderr)
            failed += 1
            continue
        design = loaded.design
        print(f"{file}: ok ({design.slug}: {len(design.stimuli)} stimuli)")
    return 1 if failed else 0


def _schedule(args: argparse.Namespace) -> int:
    from perceptlab.server.design.schedule import between_cells, schedule

    if args.participants < 1:
        raise ValueError("--participants must be at least 1")
    design = _load(args.file, check_files=False).design
    cells = between_cells(design)
    participants = []
    for number in range(1, args.participants + 1):
        between = cells[(number - 1) % len(cells)]  # balanced, as the server assigns them
        trials = schedule(design, args.seed + number - 1, between)
        participants.append(
            {"participant": number, "between": between, "trials": [t.to_dict() for t in trials]}
        )
    if args.format == "json":
        print(json.dumps({"participants": participants}, indent=1))
        return 0
    for participant in participants:
        print(f"participant {participant['participant']} {participant['between']}")
        for trial in participant["trials"]:
            flag = " practice" if trial["practice"] else ""
            order = f" {trial['order']}" if trial.get("order") else ""  # a choice trial's
            print(
                f"  {trial['index']:4d} block {trial['block']:2d} {trial['stimulus']}{order}{flag}"
            )
    return 0


def _schema(_args: argparse.Namespace) -> int:
    from perceptlab.server.design.schema import json_schema

    print(json.dumps(json_schema(), indent=1))
    return 0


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
    from perceptlab.server.design.adaptive import grid_clips
    from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips

    for file in args.files:
        loaded = _load(file, check_files=False)
        design = loaded.design
        specs = [
            ClipSpec(stimulus=s.id, file=s.file, levels=dict(s.levels), make=dict(s.make))
            for s in design.every_stimulus + grid_clips(design)  # the adaptive grid too
        ]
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
        )
        print(f"{file}: {len(specs)} clips, manifest {manifest}")
    return 0


def _mturk_question(args: argparse.Namespace) -> int:
    from perceptlab.server.design.schema import is_slug
    from perceptlab.server.panels.protocols import external_question

    if not is_slug(args.slug):
        raise ValueError(f"slug: '{args.slug}' is not a valid experiment slug")
    if not args.url.startswith(("https://", "http://")):
        raise ValueError("--url must start with https:// (panels embed only https pages)")
    url = f"{args.url.rstrip('/')}/e/{args.slug}"
    sys.stdout.write(external_question(url, args.frame_height))
    return 0


def _stimuli_plot(args: argparse.Namespace) -> int:
    from perceptlab.stimuli.models.plot import plot_clip, plot_families

    paths = [plot_clip(c, args.out_dir) for c in args.clip] or plot_families(args.out_dir)
    for path in paths:
        print(path)
    return 0


def _analyze(args: argparse.Namespace) -> int:
    """`--data FILE.csv` analyses a file; `SLUG` the stored data, as the design's analysis says."""
    from perceptlab.analysis import cli as analysis_cli

    if args.slug is None:
        return analysis_cli.run(args)
    from perceptlab.server.review.exclusions import screened_data
    from perceptlab.server.store.db import make_engine, make_sessionmaker

    with make_sessionmaker(make_engine(_settings().database_url))() as session:
        screened = screened_data(session, args.slug, include_pilot=args.include_pilot)
    if screened.design.trial == "choice":  # the choice report, not an ANOVA
        from perceptlab.server.planning.choice_analysis import run_cli

        return run_cli(screened, args)
    if args.figures or args.n_boot is not None:
        raise ValueError("--figures and --n-boot belong to the report of a choice design")
    from perceptlab.server.planning.analysis_plan import analysis_call, in_design_order

    # the design's analysis section, with the flags that were given on top
    call = analysis_call(screened.design.analysis, analysis_cli.given_options(args))
    if screened.data.empty:
        raise ValueError(f"slug: experiment '{args.slug}' has no responses to analyse yet")
    args.exclusions_report = screened.excluded
    from perceptlab.server.planning.lock import status

    with make_sessionmaker(make_engine(_settings().database_url))() as session:
        args.preregistration = status(session, args.slug, call)
    args.title = getattr(args, "title", None) or screened.design.title
    frame = in_design_order(screened.design, screened.data)
    return analysis_cli.run_on_frame(frame, args, call)


def _prolific(name: str):
    """The handler of `perceptlab prolific NAME`, in prolific_cli (imported when it runs)."""

    def run(args: argparse.Namespace) -> int:
        from perceptlab.server.cli import prolific as prolific_cli

        return getattr(prolific_cli, name)(args)

    return run


def _write(text: str, output: Path | None) -> None:
    if output is None:
        sys.stdout.write(text)
    else:
        output.write_text(text, encoding="utf-8")
        print(f"wrote {output}", file=sys.stderr)


def _load(path: Path, *, check_files: bool = True):
    from perceptlab.server.design.loading import load_design

    return load_design(path, check_files=check_files)


def _design_error() -> type[Exception]:
    from perceptlab.server.design.loading import DesignError

    return DesignError


if __name__ == "__main__":
    sys.exit(main())
