"""Live operation: the real-time loop beside planning and control (docs/live.md).

A source of cab motion (``sources``: UDP datagrams of ``packets``, a replayed log,
plug-ins) feeds the online planner (``online``: the causal plan, one sample per
cycle, compiled); the safety supervisor (``supervisor``) keeps every command within
the design's limits; the outputs (``outputs``: setpoint datagrams, the status
stream; ``recording``; the virtual platform of :mod:`loadersim.control.virtual`)
take the commands; ``loop`` runs it all at a fixed rate.
"""
