"""The Dask client that sweeps, studies and tunes run their tasks on."""

from __future__ import annotations

from contextlib import contextmanager


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None):
    """A client of an existing scheduler, or of a local cluster made for the ``with`` block.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the local cluster, one thread each (default: one per core this
        process may use).
    scheduler : str, optional
        Address of an existing Dask scheduler; then ``workers`` is not used.

    Yields
    ------
    dask.distributed.Client
        Closed, with the local cluster, when the block ends.
    """
    from dask.distributed import Client, LocalCluster

    from ..master.concurrent_runs import default_workers

    cluster = None
    if scheduler is None:
        # dashboard_address=None does not disable the dashboard (dask/distributed#8136):
        # a random port, so that a second cluster does not warn that 8787 is in use.
        cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1,
                               processes=True, dashboard_address=":0")
    client = Client(scheduler or cluster)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
