"""Every Examples section of the package's docstrings runs and prints what it shows.

The modules are found by walking the package, so an example added anywhere is
run here without being listed. Examples that need a data file the tests may
lack are marked ``# doctest: +SKIP`` in their docstrings.
"""

import doctest
import importlib
import inspect
import pkgutil
import tempfile

import pytest

import skgru


def _modules_with_examples():
    names = []
    for info in pkgutil.walk_packages(skgru.__path__, prefix="skgru."):
        if info.name.endswith(".__main__"):
            continue  # importing it runs the command line
        module = importlib.import_module(info.name)
        try:
            source = inspect.getsource(module)
        except (OSError, TypeError):
            continue
        if ">>> " in source:
            names.append(info.name)
    return names


MODULES = _modules_with_examples()


def test_the_public_estimators_modules_have_examples():
    # The walk finds what it should: a walk that found nothing would pass below.
    for name in ("skgru.regressors", "skgru.ensemble", "skgru.persistence", "skgru.preprocessing"):
        assert name in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name, tmp_path, monkeypatch):
    # Examples that make temporary folders make them here, and matplotlib
    # draws off screen.
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    module = importlib.import_module(name)
    result = doctest.testmod(
        module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, report=False
    )
    assert result.attempted > 0
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed"
