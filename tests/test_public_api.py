"""The public API: every name ``chime_core`` exports resolves, and the internal packages say they are internal."""

import importlib

import pytest

import chime_core


@pytest.mark.parametrize("name", sorted(set(chime_core.__all__) - {"__version__"}))
def test_every_public_name_resolves(name):
    assert getattr(chime_core, name) is not None


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'Lerner'"):
        chime_core.Lerner  # noqa: B018


@pytest.mark.parametrize("package", ["chime_core.engine", "chime_core.experiment", "chime_core.report"])
def test_internal_packages_say_so(package):
    assert "Internal" in (importlib.import_module(package).__doc__ or "")
