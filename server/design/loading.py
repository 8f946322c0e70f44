"""Reading a design from its YAML file (and stimulus CSV), with every problem located.

`load_design` never raises a traceback at a user: YAML syntax errors, schema errors and
consistency errors (undeclared levels, missing clips, ...) all become `Problem`s that print as
`FILE:LINE:COLUMN: message`.
"""

from __future__ import annotations

import csv
import hashlib
import io
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from perceptlab.server.design.checks import check_design
from perceptlab.server.design.positions import Position, Positions, scan
from perceptlab.server.design.schema import Design, Stimulus
from pydantic import ValidationError

MAX_DESIGN_BYTES = 2_000_000


@dataclass(frozen=True)
class Problem:
    position: Position
    message: str

    def __str__(self) -> str:
        return f"{self.position}: {self.message}"


class DesignError(ValueError):
    """A design file with problems; `problems` lists each one with its position."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = problems
        super().__init__("\n".join(str(problem) for problem in problems))


@dataclass
class LoadedDesign:
    """A valid design with where it came from; its stimuli are inline whatever their source."""

    design: Design
    path: Path
    text: str  # the YAML text followed by the stimulus CSV's text, if any
    clip_dir: Path
    sha256: str = field(init=False)

    def __post_init__(self) -> None:
        self.sha256 = hashlib.sha256(self.text.encode()).hexdigest()


def load_design(path: str | Path, *, check_files: bool = True) -> LoadedDesign:
    """Load and check a design file; raise `DesignError` listing every problem found."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as error:
        raise DesignError(
            [Problem(Position(str(path), 1, 1), error.strerror or str(error))]
        ) from None
    if len(raw) > MAX_DESIGN_BYTES:
        message = f"file is larger than {MAX_DESIGN_BYTES} bytes"
        raise DesignError([Problem(Position(str(path), 1, 1), message)])
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise DesignError([Problem(Position(str(path), 1, 1), f"not UTF-8: {error}")]) from None
    return parse_design(text, path, check_files=check_files)


def parse_design(text: str, path: Path, *, check_files: bool = True) -> LoadedDesign:
    positions = Positions(str(path))
    data, problems = _read_yaml(text, positions)
    if problems:
        raise DesignError(problems)
    try:
        design = Design.model_validate(data)
    except ValidationError as error:
        raise DesignError(_schema_problems(error, positions)) from None
    full_text = text
    if design.stimuli_file:
        csv_path = path.parent / design.stimuli_file
        csv_text, stimuli, problems = _read_stimuli_csv(csv_path, design, positions)
        if problems:
            raise DesignError(problems)
        full_text = f"{text}\n# --- {design.stimuli_file} ---\n{csv_text}"
        # From here on the design is self-contained, as it is stored with each version.
        design = design.model_copy(update={"stimuli": stimuli, "stimuli_file": None})
    clip_dir = (path.parent / (design.clips.dir or f"../stimuli/clips/{design.slug}")).resolve()
    messages = check_design(design, clip_dir if check_files else None)
    problems = [Problem(_where(loc, positions), message) for loc, message in messages]
    if problems:
        raise DesignError(problems)
    return LoadedDesign(design, path, full_text, clip_dir)


def _read_yaml(text: str, positions: Positions) -> tuple[object, list[Problem]]:
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = (
            Position(positions.file, mark.line + 1, mark.column + 1) if mark else positions.find(())
        )
        context = error.context
        if context and error.context_mark and error.context_mark is not mark:
            started = error.context_mark
            context += f" (started at line {started.line + 1}, column {started.column + 1})"
        message = ", ".join(part for part in (context, error.problem) if part)
        return None, [Problem(where, f"YAML syntax: {message}")]
    except yaml.YAMLError as error:
        return None, [Problem(positions.find(()), f"YAML: {error}")]
    duplicates = [Problem(where, message) for where, message in scan(node, positions)]
    if duplicates:
        return None, duplicates
    if not isinstance(data, dict):
        return None, [Problem(positions.find(()), "the design must be a YAML mapping (key: value)")]
    return data, []


def _schema_problems(error: ValidationError, positions: Positions) -> list[Problem]:
    problems = []
    for item in error.errors(include_url=False):
        loc = tuple(item["loc"])
        field_name = ".".join(str(part) for part in loc if not _is_tag(part)) or "design"
        if item["type"] == "extra_forbidden":
            problems.append(Problem(positions.key(loc), f"{field_name}: unknown key"))
        elif item["type"] == "missing":
            problems.append(Problem(positions.find(loc), f"{field_name}: required key is missing"))
        else:
            message = item["msg"].removeprefix("Value error, ")
            problems.append(Problem(positions.find(loc), f"{field_name}: {message}"))
    return problems


def _is_tag(part: object) -> bool:
    return part in ("likert", "slider", "staircase", "quest", "rating-model", "choice-model")


def _where(loc: tuple, positions: Positions) -> Position:
    if loc and isinstance(loc[0], Position):
        return loc[0]
    return positions.find(loc)


def _read_stimuli_csv(
    csv_path: Path, design: Design, positions: Positions
) -> tuple[str, list[Stimulus], list[Problem]]:
    where = positions.find(("stimuli_file",))
    try:
        text = csv_path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        return "", [], [Problem(where, f"stimuli_file: cannot read {csv_path}: {error}")]
    reader = csv.reader(io.StringIO(text))
    header = next(reader, [])
    file = str(csv_path)
    missing = [name for name in ("id", "file") if name not in header]
    if missing:
        return text, [], [Problem(Position(file, 1, 1), f"missing column(s): {', '.join(missing)}")]
    factor_names = {factor.name for factor in design.factors}
    problems = [
        Problem(
            Position(file, 1, column), f"column '{name}' is not id, file, a factor or make.<key>"
        )
        for column, name in enumerate(header, start=1)
        if name not in ("id", "file") and name not in factor_names and not name.startswith("make.")
    ]
    stimuli: list[Stimulus] = []
    positions.values[("stimuli",)] = Position(file, 1, 1)
    for line, row in enumerate(reader, start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            message = f"expected {len(header)} fields, found {len(row)}"
            problems.append(Problem(Position(file, line, 1), message))
            continue
        record = dict(zip(header, row, strict=True))
        levels: dict[str, str] = {}
        make: dict[str, str | int | float] = {}
        for name, value in record.items():
            if name.startswith("make.") and value != "":
                make[name.removeprefix("make.")] = _number(value)
            elif name in factor_names and value != "":
                levels[name] = value
        stimulus = {"id": record["id"], "file": record["file"], "levels": levels, "make": make}
        try:
            stimuli.append(Stimulus.model_validate(stimulus))
        except ValidationError as error:
            for item in error.errors(include_url=False):
                column = header.index(str(item["loc"][0])) + 1 if item["loc"][0] in header else 1
                problems.append(Problem(Position(file, line, column), item["msg"]))
        else:
            positions.values[("stimuli", len(stimuli) - 1)] = Position(file, line, 1)
            for name in header:
                key = ("stimuli", len(stimuli) - 1, "levels" if name in factor_names else name)
                cell = Position(file, line, header.index(name) + 1)
                positions.values.setdefault(key, cell)
                if name in factor_names:
                    positions.values[(*key, name)] = cell
    return text, stimuli, problems


def _number(text: str) -> str | int | float:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text
