"""The designs being served and their clips: the registry of design versions, clips under
opaque names, and clips rendered on demand by worker processes."""
