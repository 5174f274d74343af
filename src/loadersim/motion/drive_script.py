"""Moved to :mod:`loadersim.vehicle.drive_script` (issue 25).

This alias warns and goes in the next release (:mod:`loadersim._core._moved`).
"""

from .._core._moved import alias
from ..vehicle import drive_script

alias(__name__, drive_script)
