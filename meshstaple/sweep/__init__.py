"""Sweeps over design spaces: grids, a resumable store, local and Dask execution."""
