"""Output: figures, result files, the HTML report and how files are written.

``figures`` (what every figure shares: Matplotlib on first use, the plot convention),
``plotting`` (plans, sweeps), ``map_plots`` (workspace, statics, spectra),
``servo_plots`` (closed-loop runs), ``results`` (the CSV, JSON and PNG files of
results), ``report`` (the HTML page) and ``_files`` (atomic writes).

Below the computing stages: the plots receive results and only draw, the writers
only write, and this subpackage imports none of the stages (``loadersim.mechanism``
... ``loadersim.control``), so a result's ``.plot()`` and ``.save()`` may call into it.
"""
