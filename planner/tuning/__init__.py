"""Validation and tuning: parameter sweeps (spec, local or Dask execution, run log,
ranked summary, plots).

Layer 6: imports ``sim`` and below.
"""
