"""Moved to :mod:`loadersim.vehicle.loader_model` (issue 25).

This alias warns and goes in the next release (:mod:`loadersim._core._moved`).
"""

from .._core._moved import alias
from ..vehicle import loader_model

alias(__name__, loader_model)
