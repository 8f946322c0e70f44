"""`perceptlab ARGS` run from another checkout of the repository (CHECKOUT: a `git worktree`
of an older commit, say), with this environment's packages: `bench/cpu.py --baseline
CHECKOUT` serves that commit beside this one, to compare the two in the same run.

    .venv/bin/python bench/checkout.py CHECKOUT serve --port 8000 ...

The project is installed in editable mode: its import finder maps each `perceptlab.*` package
to a folder of this checkout; here the mapping is pointed at CHECKOUT's folders instead.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = str(Path(__file__).resolve().parents[1])


def main() -> int:
    checkout = str(Path(sys.argv[1]).resolve())
    for name, module in list(sys.modules.items()):
        if name.startswith("__editable___perceptlab") and hasattr(module, "MAPPING"):
            for table in (module.MAPPING, module.NAMESPACES):
                for key, value in table.items():
                    if isinstance(value, str):
                        table[key] = value.replace(HERE, checkout, 1)
                    else:
                        table[key] = [v.replace(HERE, checkout, 1) for v in value]
    sys.path[:] = [p for p in sys.path if p not in ("", HERE)]
    import perceptlab.server
    from perceptlab.server.cli import main as cli

    assert perceptlab.server.__file__.startswith(checkout), perceptlab.server.__file__
    return cli(sys.argv[2:])


if __name__ == "__main__":
    sys.exit(main())
