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
    """A session on the settings' database: ``with database_session() as session: ...``.

    Raises
    ------
    RuntimeError
        When the database is not there to be read: an SQLite file that does not exist (it is
        not created: a command run from the wrong folder would otherwise leave an empty
        database behind and fail on its missing tables), a server that does not answer, or a
        database without perceptlab's tables. The message says which and what to do.
    """
    from perceptlab.server.store.db import make_engine, make_sessionmaker
    from sqlalchemy import inspect
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import OperationalError

    url = settings().database_url
    shown = shown_url(url)
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite" and parsed.database not in (None, "", ":memory:"):
        path = Path(parsed.database)
        if not path.is_file():
            raise RuntimeError(
                f"no database at {shown} ({path.resolve()} does not exist): run the command "
                "where the study's database is, set DATABASE_URL to it, or create one with "
                "`perceptlab db upgrade`"
            )
    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            ready = inspect(connection).has_table("experiments")
    except OperationalError as error:
        raise RuntimeError(f"cannot open the database {shown}: {error.orig}") from None
    if not ready:
        raise RuntimeError(
            f"the database {shown} has no perceptlab tables: run `perceptlab db upgrade` "
            "(or set DATABASE_URL to the study's database)"
        )
    return make_sessionmaker(engine)()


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
