"""The Dask client of a sweep: a LocalCluster (one single-threaded worker process per core) or an existing
scheduler."""
from __future__ import annotations

import os


def connect(scheduler: str | None, workers: int | None):
    """(client, cluster): cluster is None for an existing scheduler (which is left running)."""
    from dask.distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster), cluster
