"""What the verbs of the ``gimbalctl`` command share: exit codes and the dask executor."""

from __future__ import annotations

from collections.abc import Callable

from .errors import ScenarioError

EXIT_OK = 0
EXIT_RUN_FAILED = 1
EXIT_USAGE = 2
#: Ctrl-C (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130
#: How to get the dask extra, gimbalctl being on no package index.
DASK_INSTALL = (
    'pip install "dask[distributed]>=2024.1", or reinstall gimbalctl with the extra: '
    'pip install "WHEEL[dask]" (WHEEL the gimbalctl .whl file) or, in the checkout, '
    'pip install -e ".[dask]"'
)
#: Seconds to wait for a dask scheduler before giving up.
DASK_TIMEOUT = 10


def dask_executor(address: str | None) -> tuple[object, Callable[[], None]]:
    """A dask executor for ``address`` (or none), and how to close what was opened."""
    if address is None:
        return None, lambda: None
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ScenarioError("--dask", f"needs the dask extra: {DASK_INSTALL}") from None
    # distributed ships without complete type information.
    if address == "local":
        cluster = LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)  # type: ignore[no-untyped-call]

        def close() -> None:
            client.close()  # type: ignore[no-untyped-call]
            cluster.close()

        return client, close
    try:
        remote = Client(address, timeout=DASK_TIMEOUT)  # type: ignore[no-untyped-call]
    except (OSError, ValueError) as error:
        raise ScenarioError("--dask", f"cannot reach the scheduler at {address}: {error}") from None
    return remote, remote.close
