"""Moved to :mod:`loadersim.vehicle.loader_reference` (issue 25).

This alias warns and goes in the next release (:mod:`loadersim._core._moved`).
"""

from .._core._moved import alias
from ..vehicle import loader_reference

alias(__name__, loader_reference)
