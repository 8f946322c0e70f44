"""The experimenter's review: dashboard, the live roster, decisions on participants and the
design's exclusion rules."""
