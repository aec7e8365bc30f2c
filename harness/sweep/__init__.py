"""Sweeps and Monte Carlo studies on Dask: definition ([sweep] table), worker (a batch of runs), journal
(resumable rows), cluster (the Dask client), report (sweep.csv, summary, plots) and run (the driver)."""
