"""Co-simulation layer of truck-crane-fmu: command line, scenario files, sweeps, SSP.

Modules
-------
cli
    The ``truck-crane`` command (``python -m crane_cosim``).
scenario_files
    Scenarios as TOML files (:func:`load_scenario`, :func:`scenario_to_toml`).
fmu_run
    Scenarios through the TruckCrane FMU (fmpy), FMU build when stale.
sweep
    Stability sweeps on dask.distributed.
plots, summary, results_csv, api_stream
    Result plots, lift summary, incremental CSV, streamed API runs.
ssp
    SSP 1.0 packages (runner and Ecos engine).
"""
