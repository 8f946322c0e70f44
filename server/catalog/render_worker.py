"""The worker process of :class:`~.rendering.Renderer`: renders the clips it is sent, one at a time.

Started from the fork server, which has imported :mod:`.render_preload` (so the code and the
fitted blink model are there already), or spawned where there is none. Each reply says whether
the clip was rendered or found on disk, or carries a :class:`RenderError` naming the clip.
"""

from __future__ import annotations

import os
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any


class RenderError(RuntimeError):
    """A clip could not be rendered (bad make, encoder error, its worker died, renderer closed)."""


def serve(conn: Connection) -> None:
    """Render each ``(path, make, fps, width, height, label)`` sent on ``conn``; ``None`` ends.

    Replies ``(True, rendered)`` (``rendered`` False when the file was there already, written
    by another server process meanwhile) or ``(False, RenderError)``.
    """
    from perceptlab.stimuli.pipeline.workers import prepare_worker

    prepare_worker(os.getppid())  # the fork server or the server: gone when the server is
    from perceptlab.stimuli.models.recordings import blink_data
    from perceptlab.stimuli.pipeline.build import render_clip

    blink_data()  # inherited from the fork server; else fitted now, not in the first clip's time
    while (message := conn.recv()) is not None:
        path, make, fps, width, height, label = message
        try:
            target = Path(path)
            if target.is_file():
                reply: tuple[bool, Any] = (True, False)
            else:
                render_clip(make, target, fps=fps, width=width, height=height, stimulus=label)
                reply = (True, True)
        except Exception as exc:  # sent back with the clip's name
            text = str(exc) if repr(label) in str(exc) else f"{label}: {type(exc).__name__}: {exc}"
            reply = (False, RenderError(text))
        conn.send(reply)
