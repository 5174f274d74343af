"""Moved to :mod:`loadersim.vehicle.drive` (issue 25).

This alias warns and goes in the next release (:mod:`loadersim._core._moved`).
"""

from .._core._moved import alias
from ..vehicle import drive

alias(__name__, drive)
