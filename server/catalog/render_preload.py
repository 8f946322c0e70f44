"""Imported once by the clip render workers' fork server (:mod:`.rendering`), never elsewhere.

Importing it loads the stimulus code and fits the blink model (about 3 s), so every worker the
fork server starts, including one replacing a worker that died, inherits them and starts in
milliseconds instead of seconds.
"""

from perceptlab.stimuli.models.recordings import blink_data
from perceptlab.stimuli.pipeline.build import render_clip

blink_data()

__all__ = ["render_clip"]
