"""Motion planning: the planner (``planner``), long logs in blocks (``blockplan``),
``metrics`` and ``sweep``."""
