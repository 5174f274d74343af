"""The mechanism: design, position and rate problems, workspace, dynamics, reactions, statics.

``geometry`` (the design) -> ``kinematics`` (Eq. 3.1) -> ``differential`` (Eqs. 3.2-3.5)
-> ``workspace`` -> ``dynamics`` (Eqs. 3.6-3.7) -> ``reactions``, ``statics``;
``paper`` (the paper's expressions as printed); ``_kernels`` and ``_fast`` (the
compiled chain and dynamics, checked against the NumPy reference in tests/mechanism/test_fast.py);
``assembly`` -> ``loop_closure`` -> ``assembly_dynamics`` (the as-built mechanism, its
position problem by Newton, its rates and loads; docs/assembly.md).
"""
