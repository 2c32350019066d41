"""Design optimization on Optuna: ``meshstaple optimize`` (docs/optimize.md).

The ``optimize:`` section is declared in :mod:`meshstaple.config.optimize`;
the command is :mod:`meshstaple.cli.optimize` and the figures
:mod:`meshstaple.plots.optimize`.

``space``     a point of the space -> a design that runs (constraints, seed, outputs)
``study``     the Optuna study: SQLite store, sampler, trial records
``run``       exploration in batches, refinement, the report (``run_optimize``)
``refine``    the noise-aware race of the best candidates
``surface``   the optimum of a local quadratic fit, with bootstrap errors
``report``    the report in words, the best design, the trials CSV
"""
