"""What the commands share, said once: the settings, a session on their database, a database
URL as it may be shown, a design found by its slug, a design file loaded, output to a file or
stdout.

Standard library only at import; each helper imports what it uses when called.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from perceptlab.server.config import Settings
    from perceptlab.server.design.loading import LoadedDesign
    from sqlalchemy.orm import Session


def settings() -> Settings:
    from perceptlab.server.config import get_settings

    return get_settings()


def database_session() -> Session:
    """A session on the settings' database: ``with database_session() as session: ...``."""
    from perceptlab.server.store.db import make_engine, make_sessionmaker

    return make_sessionmaker(make_engine(settings().database_url))()


def shown_url(url: str) -> str:
    """A database URL as it may be printed or logged: ``postgresql://user:***@host/db`` (a
    ``password=`` query parameter hidden too). Nothing prints a database URL but through this."""
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    try:
        shown = make_url(url).render_as_string(hide_password=True)
    except (ArgumentError, ValueError):  # not a URL SQLAlchemy reads: hide what looks like one
        shown = re.sub(r"^([^:/]+://[^:/@]*:).*@", r"\1***@", url)
    return re.sub(r"([?&]password=)[^&]*", r"\1***", shown, flags=re.IGNORECASE)


def load(path: Path, *, check_files: bool = True) -> LoadedDesign:
    from perceptlab.server.design.loading import load_design

    return load_design(path, check_files=check_files)


def find_design(slug: str, folder: Path | None = None) -> LoadedDesign | None:
    """The first design file (by name) in `folder` (default: the settings' experiments folder)
    whose slug is `slug`, its clip files unchecked; files that do not load are passed over."""
    from perceptlab.server.design.loading import DesignError

    for path in sorted(Path(folder or settings().experiments_dir).glob("*.yaml")):
        try:
            loaded = load(path, check_files=False)
        except DesignError:
            continue
        if loaded.design.slug == slug:
            return loaded
    return None


def design_of_slug(slug: str, folder: Path | None = None) -> LoadedDesign:
    """:func:`find_design`, or a ValueError naming the slug and the folder."""
    folder = folder or settings().experiments_dir
    loaded = find_design(slug, folder)
    if loaded is None:
        raise ValueError(f"slug: no design with slug '{slug}' in {folder}")
    return loaded


def write(text: str, output: str | Path | None, *, say: bool = True) -> None:
    """`text` to stdout, or to the file `output` (then ``wrote FILE`` on stderr, if `say`)."""
    if output is None:
        sys.stdout.write(text)
        return
    Path(output).write_text(text, encoding="utf-8")
    if say:
        print(f"wrote {output}", file=sys.stderr)
