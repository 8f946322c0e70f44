"""From a design's ``make`` to clip files: build, clip files, video encoding, workers."""
