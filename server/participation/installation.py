"""This installation's secret, and the keyed hashes made with it.

The secret is made by a migration and stored in the database, so every worker and every instance
on that database uses the same one, and it survives restarts without any configuration.
"""

from __future__ import annotations

import hashlib
import hmac

from perceptlab.server.store.models import Installation
from sqlalchemy import select
from sqlalchemy.orm import Session

_SECRETS: dict[str, str] = {}  # database URL -> secret (it never changes once made)


def installation_secret(session: Session) -> str:
    url = session.get_bind().url.render_as_string(hide_password=False)
    if url not in _SECRETS:
        secret = session.scalar(select(Installation.secret).where(Installation.id == 1))
        if secret is None:
            raise RuntimeError(
                "the database has no installation secret: run 'perceptlab db upgrade'"
            )
        _SECRETS[url] = secret
    return _SECRETS[url]


def keyed_hash(secret: str, *parts: str, length: int = 32) -> str:
    """HMAC-SHA256 of the parts (joined unambiguously), as hex. Not reversible without the
    secret: an address hashed with it cannot be found by hashing every possible address."""
    message = "\x1f".join(parts).encode()
    return hmac.new(secret.encode(), message, hashlib.sha256).hexdigest()[:length]


def development_admin_token(session: Session) -> str:
    """The admin token `perceptlab serve` uses in development when none is set: derived from
    the installation's secret, so it is the same after every restart (a dashboard login lasts)
    and differs between databases. Never used in production, which requires its own token."""
    return keyed_hash(installation_secret(session), "development admin token")
