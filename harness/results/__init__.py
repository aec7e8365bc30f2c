"""What a run produces: metrics (metrics.py), result files (outputs.py) and plots (plots.py)."""
