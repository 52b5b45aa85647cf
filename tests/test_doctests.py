"""Run the Examples sections of the public modules' docstrings (they are documentation that
must stay true)."""
import doctest
import importlib
import pkgutil

import pytest

import modten_design

MODULES = sorted(m.name for m in pkgutil.walk_packages(modten_design.__path__, "modten_design.")
                 if not m.name.split(".")[-1].startswith("_"))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} docstring example(s) failed in {name}"
