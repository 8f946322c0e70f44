"""perceptlab: perceptual rating experiments over pre-rendered clips.

One import package whose parts live in the repository's top-level folders:

- ``perceptlab.server``: the web service, the study logic and the command line (``server/``);
- ``perceptlab.analysis``: statistics on any long-format table (``analysis/``);
- ``perceptlab.stimuli``: the thesis's blink and smile models and clip rendering (``stimuli/``);
- ``perceptlab.web``: the participant and dashboard pages, as package data (``web/``);
- ``perceptlab.migrations``: the Alembic environment and versions (``migrations/``).

``analysis`` and ``stimuli`` are libraries: they never import ``server`` or each other.
"""


def __getattr__(name: str) -> str:
    # `__version__` read when asked (the web app's title): importlib.metadata and its search of
    # the installed distributions cost every command ~30 ms, `perceptlab --help` included.
    if name != "__version__":
        raise AttributeError(f"module 'perceptlab' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("perceptlab")
    except PackageNotFoundError:  # imported from a checkout that was never installed
        return "0+unknown"
