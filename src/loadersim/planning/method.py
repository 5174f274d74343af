"""The one switch between the compiled kernels and the NumPy reference.

Every entry point that has both paths (:func:`loadersim.planning.planner.plan`,
:func:`~loadersim.planning.planner.plan_from_rates`,
:func:`loadersim.planning.blockplan.plan_to_directory`,
:func:`loadersim.planning.sweep.sweep`, :func:`loadersim.control.servo.simulate`) takes
the keyword ``method``:

* ``"compiled"`` (default): the Numba kernels (:mod:`loadersim.mechanism._fast`,
  :mod:`loadersim.control._fast_servo`) where Numba is installed, else the reference;
* ``"reference"``: the plain NumPy / Python path, the clear definition the kernels are
  tested against (``tests/planning/test_methods.py``).
"""

from __future__ import annotations

from ..errors import InputError

__all__ = ["METHODS", "check_method"]

#: The implementations an entry point can run: the compiled kernels or the NumPy reference.
METHODS = ("compiled", "reference")


def check_method(method: str) -> bool:
    """Whether ``method`` asks for the compiled path; refuse an unknown one.

    Parameters
    ----------
    method : {"compiled", "reference"}

    Returns
    -------
    bool
        True for "compiled".

    Raises
    ------
    InputError
        If ``method`` is not one of :data:`METHODS`.
    """
    if not isinstance(method, str) or method not in METHODS:
        raise InputError(f"method {method!r}: choose one of {', '.join(METHODS)}")
    return method == "compiled"
