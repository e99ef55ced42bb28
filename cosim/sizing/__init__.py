"""Motor sizing across the catalog, and parameter studies on Dask.

Modules
-------
design      gains for Eq 11 per motor and gear (pole placement at the paper's poles, or LQR)
engines     how a case is simulated: monolithic reference or FMU co-simulation
assessment  peaks, margins and the verdict of one run against the datasheet
cases       the paper burn per motor and gear ratio: design, run, assess
report      text table, margin and torque-speed plots, report.md
study       a study's TOML file, its runs and the scenario of each run
sweep       a study's runs on dask.distributed, appended to a CSV file as they finish, and Parquet
cluster     a dask scheduler and workers as separate processes on this host (tests, benchmarks)
"""
