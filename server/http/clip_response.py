"""A clip's response: the file with no ``Last-Modified``, its ETag the content hash.

Starlette's `FileResponse` adds the file's modification time, and clips are built in the order
of the design's stimuli, so that time would tell a level (or the build order) apart; the
content-addressed name and its ETag (`catalog/clips.py`) are all a cache needs. ``If-None-Match``
is answered by the route (304); ``If-Range`` is compared with the ETag alone.
"""

from __future__ import annotations

import os

from fastapi.responses import FileResponse


class ClipResponse(FileResponse):
    """`FileResponse` without ``Last-Modified`` and its own ETag: the caller gives the ETag."""

    def set_stat_headers(self, stat_result: os.stat_result) -> None:
        self.headers.setdefault("content-length", str(stat_result.st_size))

    def _should_use_range(self, http_if_range: str) -> bool:
        return not http_if_range.startswith("W/") and http_if_range == self.headers.get("etag")
