"""What every stage shares: argument checks, CSV/JSON number formats, scratch buffers,
the result records' ``as_dict``.

Internal (no public names of :mod:`loadersim` live here); imports no stage.
"""
