"""Modules that moved, and the aliases left at their old paths for one release.

Issue 25 took the simulated world out of ``loadersim.motion``: the driven loader went
to ``loadersim.vehicle``, the site it rides on to ``loadersim.site``. Each old path is
a module of a few lines that imports the new one and calls :func:`alias`: the import
warns (a ``DeprecationWarning`` naming the new home) and the old name then *is* the
new module, so ``from loadersim.motion.site import Site`` gives the same class, and a
later import of the old path finds it in ``sys.modules`` (the warning comes once).
"""

from __future__ import annotations

import sys
import warnings
from types import ModuleType

__all__ = ["MOVED", "alias"]

#: Old path -> new path of every module that moved (the CHANGELOG's "Moved" table).
MOVED = {
    "loadersim.motion.loader_params": "loadersim.vehicle.loader_params",
    "loadersim.motion.loader_model": "loadersim.vehicle.loader_model",
    "loadersim.motion._loader_kernel": "loadersim.vehicle._loader_kernel",
    "loadersim.motion.loader_reference": "loadersim.vehicle.loader_reference",
    "loadersim.motion.drive": "loadersim.vehicle.drive",
    "loadersim.motion.drive_script": "loadersim.vehicle.drive_script",
    "loadersim.motion.site": "loadersim.site.site",
    "loadersim.motion.site_features": "loadersim.site.site_features",
    "loadersim.motion.site_field": "loadersim.site.site_field",
    "loadersim.motion.site_file": "loadersim.site.site_file",
    "loadersim.motion.site_plot": "loadersim.site.site_plot",
    "loadersim.motion._site_kernel": "loadersim.site._site_kernel",
}


def alias(old: str, new: ModuleType) -> ModuleType:
    """Make the module being imported as ``old`` the module ``new``, with a warning.

    Called at the module level of the alias at the old path: the warning points at
    the import that named the old path (the import machinery's frames are skipped).
    """
    home = MOVED[old]
    if new.__name__ != home:  # the alias and the table disagree: a mistake of ours
        raise RuntimeError(f"{old} is an alias of {home}, not of {new.__name__}")
    warnings.warn(
        f"{old} has moved to {home}; import it from there (the old path goes in the next release)",
        DeprecationWarning,
        stacklevel=3,
    )
    sys.modules[old] = new
    return new
