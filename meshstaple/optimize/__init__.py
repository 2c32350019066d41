"""Design optimization on Optuna: ``meshstaple optimize`` (docs/optimize.md).

``spec``      the ``optimize:`` section, validated
``space``     a point of the space -> a design that runs (constraints, seed, outputs)
``study``     the Optuna study: SQLite store, sampler, trial records
``run``       exploration in batches, refinement, the report (``run_optimize``)
``refine``    the noise-aware race of the best candidates
``surface``   the optimum of a local quadratic fit, with bootstrap errors
``report``    the report in words, the best design, the trials CSV
``commands``  the command line
"""
