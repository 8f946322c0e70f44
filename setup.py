"""The package list, found from the folders: `perceptlab.*` is assembled from the repository's
top-level folders (pyproject.toml's `[tool.setuptools]` cannot map several roots and find their
subpackages), so a new subfolder is in the wheel without being listed anywhere."""

from pathlib import Path

from setuptools import setup

HERE = Path(__file__).parent
# import name -> folder; every folder below one of these is a package (or package data).
ROOTS = {
    "perceptlab": "perceptlab",
    "perceptlab.server": "server",
    "perceptlab.analysis": "analysis",
    "perceptlab.stimuli": "stimuli",
    "perceptlab.web": "web",
    "perceptlab.migrations": "migrations",
}
SKIP = {"__pycache__", "clips"}  # stimuli/clips holds rendered clips, not the package's own
DATA = ["*.js", "*.css", "*.html", "*.json", "*.svg", "*.md", "*.mako", "*.csv", "*.gz", "*.npz"]


def packages() -> dict[str, str]:
    found = {}
    for name, folder in ROOTS.items():
        found[name] = folder
        for path in sorted((HERE / folder).rglob("*")):
            parts = path.relative_to(HERE / folder).parts
            if (
                path.is_dir()
                and not SKIP & set(parts)
                and not any(p.startswith(".") for p in parts)
            ):
                found[".".join([name, *parts])] = "/".join([folder, *parts])
    return found


FOUND = packages()
setup(
    packages=list(FOUND),
    package_dir={name: folder for name, folder in FOUND.items() if name in ROOTS},
    package_data={name: DATA for name in FOUND},
)
