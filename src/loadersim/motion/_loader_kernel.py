"""Moved to :mod:`loadersim.vehicle._loader_kernel` (issue 25).

This alias warns and goes in the next release (:mod:`loadersim._core._moved`).
"""

from .._core._moved import alias
from ..vehicle import _loader_kernel

alias(__name__, _loader_kernel)
