"""What every stage shares: argument checks, CSV/JSON number formats, scratch buffers.

Internal (no public names of :mod:`loadersim` live here); imports no stage.
"""
