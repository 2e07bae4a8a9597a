"""The one Dask distributed executor of campaigns and of the Collaborative engines' batched work:
tasks to a cluster, results as they finish, every worker checked to run this code version.

A scheduler without TLS runs whatever task any client sends it, so a cluster reachable by
others should be secured: ``tls://`` addresses with Dask's own certificates
(:class:`Cluster` with :class:`TlsFiles`, the CLI's ``--tls-ca-file``, ``--tls-cert``,
``--tls-key``, or Dask's ``distributed.comm.tls`` configuration).
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from aamverify.errors import InputError
from aamverify.execution.provenance import code_version

__all__ = ["CONNECT_TIMEOUT_S", "Cluster", "TlsFiles", "check_worker_versions", "dask_map",
           "security"]

CONNECT_TIMEOUT_S = 20.0
_R = TypeVar("_R")


@dataclass(frozen=True)
class TlsFiles:
    """A client's TLS files (PEM): the certificate authority the scheduler's and workers'
    certificates are signed by, this client's certificate and its private key."""

    ca_file: str
    cert: str
    key: str

    def check(self) -> None:
        for flag, path in (("--tls-ca-file", self.ca_file), ("--tls-cert", self.cert),
                           ("--tls-key", self.key)):
            if not Path(path).is_file():
                raise InputError(f"{flag} {path}: no such file: allowed a PEM file")


@dataclass(frozen=True)
class Cluster:
    """Where a Dask scheduler is (``tcp://host:8786`` or ``tls://host:8786``) and, for a
    ``tls://`` one, the client's certificates (``None``: Dask's own configuration)."""

    address: str
    tls: TlsFiles | None = None

    def __str__(self) -> str:
        return self.address


def security(tls: TlsFiles):
    """Dask's :class:`~distributed.security.Security` of a client with ``tls``: encryption
    required, the peers' certificates checked against the authority."""
    tls.check()
    return _distributed().security.Security(
        tls_ca_file=tls.ca_file, tls_client_cert=tls.cert, tls_client_key=tls.key,
        require_encryption=True)


def check_worker_versions(versions: dict, local: str) -> None:
    """Every Dask worker must run this code version (else its rows could differ silently)."""
    if not versions:
        raise InputError("--scheduler: the Dask cluster has no workers: start some with "
                         "'dask worker ADDRESS'")
    other = {w: v for w, v in versions.items() if v != local}
    if other:
        w, v = sorted(other.items())[0]
        raise InputError(f"--scheduler: Dask worker {w} runs aamverify {v}, this run {local}: "
                         "allowed workers with the same code (pip install the same aamverify "
                         "on every machine)")


def _distributed():
    try:  # imported when a Dask run starts: about a second of start-up no local run needs
        import distributed
    except ImportError:
        raise InputError("--executor dask: the 'distributed' package is not installed: "
                         "pip install 'dask[distributed]'") from None
    return distributed


def _connect(scheduler: str | Cluster):
    Client = _distributed().Client
    cluster = scheduler if isinstance(scheduler, Cluster) else Cluster(str(scheduler))
    sec = security(cluster.tls) if cluster.tls is not None else None
    if cluster.tls is not None and not cluster.address.startswith("tls://"):
        raise InputError(f"--scheduler {cluster.address}: TLS certificates given for a "
                         "scheduler without TLS: allowed a tls:// address with them")
    try:
        return Client(cluster.address, timeout=CONNECT_TIMEOUT_S, security=sec)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        hint = (" (a tls:// scheduler needs --tls-ca-file, --tls-cert and --tls-key, or Dask's "
                "distributed.comm.tls configuration)"
                if cluster.address.startswith("tls://") and cluster.tls is None else "")
        raise InputError(f"--scheduler {cluster.address}: cannot reach a Dask scheduler ({exc})"
                         f"{hint}: allowed the address a running dask scheduler prints, e.g. "
                         "tcp://host:8786 or tls://host:8786") from None


def dask_map(task: Callable[[Any, Any], _R], shared: Any, items: Sequence[Any],
             scheduler: Any) -> Generator[_R, None, None]:
    """``task(shared, item)`` for every item, one Dask task each on the cluster whose scheduler
    is ``scheduler`` (an address, a :class:`Cluster`, or a ``distributed.Client``), yielded as
    tasks finish. ``shared`` is sent to every worker once; every worker must run this code
    version."""
    distributed = _distributed()
    own = not isinstance(scheduler, distributed.Client)
    client = _connect(scheduler) if own else scheduler
    try:
        check_worker_versions(client.run(code_version), code_version())
        remote = client.scatter(shared, broadcast=True)
        futures = [client.submit(task, remote, item, pure=False) for item in items]
        for fut in distributed.as_completed(futures):
            yield fut.result()
            fut.release()
    finally:
        if own:
            client.close()
