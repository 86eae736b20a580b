"""Sweeps and renders on Dask: a sweep's cases (`cases`), one case on a worker (`case`), the sweep and its
table (`sweep`), a run folder rendered again (`render_dir`), where it runs (`cluster`) and the run record
that a run folder keeps (`record`).
"""
