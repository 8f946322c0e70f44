"""Every docstring example of the libraries runs and gives what it shows."""

import doctest
import importlib
import pkgutil

import pytest

PACKAGES = ["perceptlab.analysis", "perceptlab.stimuli"]
# Examples that render clips or draw figures: seconds each.
SLOW = {
    "perceptlab.stimuli.models.plot",
    "perceptlab.stimuli.models.synthetic_smiles",
    "perceptlab.stimuli.pipeline.identical",
    "perceptlab.stimuli.pipeline.smile_clip",
}


def modules() -> list[str]:
    out = []
    for package in PACKAGES:
        root = importlib.import_module(package)
        out.append(package)
        out += [m.name for m in pkgutil.walk_packages(root.__path__, prefix=f"{package}.")]
    return out


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in modules()]
)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder()
    examples = sum(len(t.examples) for t in finder.find(module))
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
    if examples == 0:
        print(f"{name}: no docstring examples")  # shown with -rP; nothing to run, nothing failed
    assert result.attempted == examples
