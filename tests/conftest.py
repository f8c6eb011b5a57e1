from contextlib import contextmanager

import numpy as np
import pytest

from nanorotor.system import System


@pytest.fixture(scope="session")
def paper_system() -> System:
    """The paper's dumbbell and trap (omega set to 2.19e6 rad/s), no feedback."""
    return System()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@contextmanager
def local_dask_cluster(n_workers: int):
    """(cluster, client): a local Dask cluster of ``n_workers`` single-thread processes on the
    loopback address, without a dashboard, closed after use."""
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield cluster, client
