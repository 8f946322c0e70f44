"""Adaptive procedures and psychometric functions: staircases, QUEST+, fits, thresholds."""
