"""The clips of adaptive trials, rendered ahead of need by the app's `Renderer`.

When an adaptive trial is created its own clips are asked for (`ensure`), and so are the clips
the trial after it may play (`prefetch`): the procedure's next value is one of its few
`candidates`, and another procedure's is its current value. The participant's page then asks
for its state, whose reply waits here, outside the database threads, until the clips of the
trial due exist (at most :data:`WAIT_S`); if they still do not, it is answered 503 with
Retry-After and the page asks again. With rendering off (`PERCEPTLAB_RENDER_WORKERS=0`) only the
grid built beforehand by `perceptlab stimuli build` is served, and a design whose grid is not
complete takes no new participant.
"""

from __future__ import annotations

import asyncio
import logging
from concurrent.futures import Future
from pathlib import Path

from perceptlab.server.catalog.clips import MISSING
from perceptlab.server.catalog.pins import VersionedClips
from perceptlab.server.catalog.registry import Registry
from perceptlab.server.catalog.rendering import ClipMissing, Renderer
from perceptlab.server.design.adaptive import grid_clips
from perceptlab.server.design.schema import Design
from perceptlab.server.participation.adaptive import ClipOrder, Pending, start_clips
from perceptlab.server.refusal import Refusal
from perceptlab.server.schemas import ParticipantPublic

log = logging.getLogger("perceptlab")

WAIT_S = 3.0  # the longest a state reply waits for its clips before it says "retry"


class AdaptiveClips:
    """Asks `renderer` (None: rendering off) for the clips of `registry`'s adaptive designs."""

    def __init__(self, renderer: Renderer | None, registry: Registry) -> None:
        self.renderer, self.registry = renderer, registry

    @property
    def rendering(self) -> bool:
        return self.renderer is not None and self.renderer.workers > 0

    def _library(self, design: Design) -> VersionedClips | None:
        return self.registry.clips(design.slug)

    def _request(self, design: Design, clip: ClipOrder, *, needed: bool) -> Future[Path] | None:
        library = self._library(design)
        if library is None or self.renderer is None:
            return None
        ask = self.renderer.ensure if needed else self.renderer.prefetch
        clips = design.clips
        return ask(library.root, clip.file, clip.make, clips.fps, clips.width, clips.height)

    def order(self, design: Design, clips: list[ClipOrder], ahead: list[ClipOrder]) -> None:
        """A trial was created: render its clips, then those the trial after it may play
        (`adaptive.ClipService`)."""
        if not self.rendering:
            return
        for clip in clips:
            self._request(design, clip, needed=True)
        for clip in ahead:
            self._request(design, clip, needed=False)

    def seconds(self, design: Design, file: str) -> float | None:
        """How long the clip plays, as its MP4 header says (None if unknown or missing)."""
        library = self._library(design)
        return library.seconds(file) if library is not None else None

    def order_start(self, design: Design) -> None:
        """Render ahead the first trial of each procedure: what new sessions start with."""
        if self.rendering:
            for clip in start_clips(design):
                self._request(design, clip, needed=False)

    def order_starts(self) -> None:
        """Render ahead the first trials of every design served (at the app's start)."""
        for slug in self.registry.slugs():
            served = self.registry.get(slug)
            if served is not None:
                self.order_start(served.design)

    def check_startable(self, design: Design) -> None:
        """Refuse a new session that could not be served its clips: the served version's pinned
        clips are gone (`pins.py`), or, for an adaptive design, rendering is off and the
        design's grid of clips is not built."""
        served = self.registry.get(design.slug)
        if served is not None and served.clips.gone(served.version_id):
            # Which clips, and so which levels, is the dashboard's to say, not a participant's.
            raise Refusal(
                "closed",
                "clips",
                "this study cannot be taken at the moment: its clips are not available",
            )
        if design.adaptive is None or self.rendering:
            return
        library = self._library(design)
        root = library.root if library is not None else None
        missing = [
            s.file for s in grid_clips(design) if root is None or not (root / s.file).is_file()
        ]
        if missing:
            raise Refusal(
                "closed",
                "clips",
                f"{len(missing)} clip(s) of this study's adaptive procedures are not built and "
                "rendering is off: the experimenter must run `perceptlab stimuli build` for it",
            )

    async def ready(
        self, design: Design, state: ParticipantPublic, due: Pending | None, *, retry: bool = True
    ) -> None:
        """Wait until the clips of the trial due exist (rendering them if needed), then give
        them their published names in `state`; refuse with "retry" if they take too long.

        Without `retry` (a start reply carrying the resume secret the server made: the client
        could not resume without it) the state is given as it is after the wait, whatever
        happened, the clips not ready named MISSING, and the client asks for the state again.
        """
        if due is None:
            return
        library = self._library(design)
        if library is None:
            return
        self.order(design, [], due.ahead)
        futures = [self._request(design, clip, needed=True) for clip in due.shown]
        waits = [asyncio.wrap_future(future) for future in futures if future is not None]
        try:
            await asyncio.wait_for(asyncio.gather(*waits), WAIT_S)
        except TimeoutError:
            if not retry:
                return
            raise Refusal(
                "unavailable", "clips", "the next clips are being prepared", retry_after=1
            ) from None
        except ClipMissing as error:  # the grid is incomplete: the experimenter's to fix
            log.error("%s: %s", design.slug, error)
            if not retry:
                return
            raise Refusal(
                "not_found",
                "clips",
                "a clip of this trial is not built and rendering is off: tell the experimenter",
            ) from None
        except Exception as error:  # a render failed (a worker died, ...): a retry renders again
            log.error("clip of %s trial %d not rendered: %s", design.slug, due.index, error)
            if not retry:
                return
            raise Refusal(
                "unavailable", "clips", "the next clips could not be prepared", retry_after=1
            ) from None
        # A stat each (a clip is hashed once, when first named): no thread hop for that.
        names = [library.name(clip.file) for clip in due.shown]
        if MISSING in names:
            if not retry:
                return
            raise Refusal("not_found", "clips", "a clip of the next trial is not on disk")
        for trial in state.trials:
            if trial.index == due.index:
                base = trial.clip_url.rsplit("/", 1)[0]
                trial.clip_urls = [f"{base}/{name}" for name in names]
                trial.clip_url = trial.clip_urls[0]
