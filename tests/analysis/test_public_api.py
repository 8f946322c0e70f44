"""The names `perceptlab.analysis` hands out: functions and classes (never a submodule that
happens to share the name), loaded lazily so that importing the package stays cheap."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import subprocess
import sys

import perceptlab.analysis as analysis
import pytest

HEAVY = ("numpy", "pandas", "scipy", "matplotlib")
# pure Python, for the design's validation and the command line's --help
LIGHT = [
    "perceptlab.analysis",
    "perceptlab.analysis.options",
    "perceptlab.analysis.anova.contrast_spec",
    "perceptlab.analysis.mixed.random_spec",
]


def submodules() -> list[str]:
    prefix = f"{analysis.__name__}."
    return [info.name for info in pkgutil.walk_packages(analysis.__path__, prefix=prefix)]


def test_all_lists_every_lazy_name():
    assert analysis.__all__ == sorted(analysis._EXPORTS)


def test_no_module_of_the_package_shares_a_public_name():
    # importing perceptlab.analysis.X sets the attribute X to the module, hiding a function X
    direct = {info.name for info in pkgutil.iter_modules(analysis.__path__)}
    assert direct and not direct & set(analysis.__all__)


def test_every_public_name_is_a_function_or_class_after_every_submodule_is_imported():
    for name in submodules():
        importlib.import_module(name)
    listed = dir(analysis)
    for name in analysis.__all__:
        value = getattr(analysis, name)
        assert inspect.isfunction(value) or inspect.isclass(value), (name, value)
        assert value.__name__ == name and name in listed
        home = f"{analysis.__name__}.{analysis._EXPORTS[name]}"
        assert value.__module__ == home and getattr(sys.modules[home], name) is value
        assert vars(analysis)[name] is value  # cached: no second __getattr__ call
    assert {"options", "__version__"}.isdisjoint(analysis.__all__)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="has no attribute 'nosuch'"):
        analysis.nosuch  # noqa: B018


def test_importing_the_package_and_its_option_modules_loads_no_statistics():
    code = (
        f"import sys\nfor name in {LIGHT!r}:\n    __import__(name)\n"
        "import perceptlab.server.design.loading\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
