"""Output: figures (``plotting``, ``servo_plots``), the HTML report and how files are written.

Below the computing stages: the plots receive results and only draw, and this
subpackage imports none of the stages (``loadersim.mechanism`` ... ``loadersim.control``),
so a result's ``.plot()`` may call into it.
"""
