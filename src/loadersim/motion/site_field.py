"""Moved to :mod:`loadersim.site.site_field` (issue 25).

This alias warns and goes in the next release (:mod:`loadersim._core._moved`).
"""

from .._core._moved import alias
from ..site import site_field

alias(__name__, site_field)
