"""The site a driven loader rides on, beside the pipeline: a 2D terrain height field.

``site`` (:class:`~loadersim.site.site.Site` and its constructors), its features
(``site_features``: bumps, potholes, kerbs, ramps), its ISO 8608 field
(``site_field``, drawn from the road profiles of ``loadersim.motion.terrain``), its file
(``site_file``, TOML), its map (``site_plot``) and its height compiled for the vehicle's
step (``_site_kernel``). Of the pipeline only the live loop imports it
(docs/architecture.md).
"""
