"""Tools for the tests and benchmarks, not a pipeline stage: ``crosscheck`` (an
independent MuJoCo model; MuJoCo is imported only when it is called)."""
