"""The modules that left ``loadersim.motion`` (issue 25): their old paths still import,
with a DeprecationWarning naming the new home, and give the very same objects."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from loadersim._core._moved import MOVED


@pytest.mark.parametrize(("old", "new"), sorted(MOVED.items()))
def test_old_path_warns_and_is_the_new_module(old, new):
    home = importlib.import_module(new)
    sys.modules.pop(old, None)  # a first import of the old path in this process
    with pytest.warns(DeprecationWarning, match=f"{old} has moved to {new}"):
        alias = importlib.import_module(old)
    assert alias is home
    for name in getattr(home, "__all__", ()):
        assert getattr(alias, name) is getattr(home, name)


def test_from_import_of_an_old_path_gives_the_same_class():
    from loadersim.site.site import Site
    from loadersim.vehicle.loader_model import LoaderModel

    for old in ("loadersim.motion.site", "loadersim.motion.loader_model"):
        sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning):
        from loadersim.motion.loader_model import LoaderModel as OldModel
        from loadersim.motion.site import Site as OldSite
    assert OldSite is Site and OldModel is LoaderModel


def test_the_warning_points_at_the_users_import():
    """Shown by Python's default filters (they show DeprecationWarnings of __main__)."""
    run = subprocess.run(
        [sys.executable, "-c", "import loadersim.motion.drive_script"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert run.stderr.startswith("<string>:1: DeprecationWarning: loadersim.motion.drive_script")
