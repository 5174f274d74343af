"""Moved to :mod:`loadersim.site._site_kernel` (issue 25).

This alias warns and goes in the next release (:mod:`loadersim._core._moved`).
"""

from .._core._moved import alias
from ..site import _site_kernel

alias(__name__, _site_kernel)
