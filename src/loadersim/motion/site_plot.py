"""Moved to :mod:`loadersim.site.site_plot` (issue 25).

This alias warns and goes in the next release (:mod:`loadersim._core._moved`).
"""

from .._core._moved import alias
from ..site import site_plot

alias(__name__, site_plot)
