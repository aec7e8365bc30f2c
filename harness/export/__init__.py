"""Exports of a scenario for other tools: an SSP package (ssp.py) and a container FMU (container.py)."""
