"""Monte Carlo and parameter sweeps on Dask, and their paired statistics."""
