"""Imported once by the clip render workers' fork server (:mod:`.rendering`), never elsewhere.

Importing it loads the stimulus code and fits the blink model (about 3 s), so every worker the
fork server starts, including one replacing a worker that died, inherits them and starts in
milliseconds instead of seconds.
"""

from perceptlab.stimuli.build import render_clip
from perceptlab.stimuli.recordings import blink_data

blink_data()

__all__ = ["render_clip"]
