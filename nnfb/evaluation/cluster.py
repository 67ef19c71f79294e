"""The protocol on a Dask cluster (``distributed``): connecting to one, checking its workers, and the task graph.

How the work divides, per fold: two training tasks that run at once — the bundle (network and forest) and the six
evaluation classifiers; per method, search tasks over parts of the test strokes (about ``chunk_strokes`` each,
cut only at multiples of the method's ``batch_block``), which start as soon as the bundle is trained; and one
scoring task per method, which joins its parts in stroke order. Every task is a step of
:mod:`nnfb.evaluation.steps`, so the numbers are the ones :func:`~nnfb.evaluation.steps.evaluate_fold`
computes locally with the same seed; only the timings differ. With 3 folds and 6 methods there are some
3 × (2 + 6 × (parts + 1)) tasks, so more workers than folds still help.

The table travels with the tasks (sent to the cluster once); a worker needs the same nnfb code as the caller
(version and source files, checked before any work) and its dependencies, but no copy of the data file. Each task
caps torch's and BLAS's threads at the fold options' ``torch_threads``, and a worker process runs one protocol task
at a time whatever its number of threads, because torch's thread setting belongs to the process (start workers
with ``--nthreads 1`` and one process per core, and without Dask's profiler: :data:`LOCAL_WORKER_CONFIG`).
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import re
import threading
import uuid
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

from nnfb.data import StrokeTable
from nnfb.errors import InputError
from nnfb.evaluation.parallel import Progress, limited_threads
from nnfb.evaluation.results import FoldResult
from nnfb.evaluation.steps import (
    FoldOptions,
    assemble_fold,
    fold_kinds,
    fold_rows,
    method_parts,
    score_targets,
    search_part,
    train_fold_classifiers,
    train_fold_models,
)
from nnfb.text import count_text, quote
from nnfb.version import __version__

if TYPE_CHECKING:
    from distributed import Client

    from nnfb.methods import FeedbackMethod

CONNECT_TIMEOUT = 30.0  # seconds to reach a scheduler
WORKER_TIMEOUT = 120.0  # seconds to wait for a first worker (a local cluster's workers import torch first)

# Dask's statistical profiler walks the worker's stacks every 10 ms; the searches of RI, SV and ILP are tight Python
# loops over strokes, and on a busy machine it made them 2-3 times slower (measured: one worker, RI on 400 strokes,
# 5.2 s with it, 2.2 s without, 1.5 s outside Dask). Local clusters run without it; see the README for others.
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False}

_TASK_LOCK = threading.Lock()
# What 'dask scheduler' prints: [PROTOCOL://]HOST:PORT, HOST a name, an IPv4 or a bracketed IPv6 address.
_ADDRESS = re.compile(r"(?:(?:tcp|tls|ws|wss|ucx)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})")


def parse_cluster(spec: str) -> int | None:
    """``"local"`` → None (one worker per core), ``"local:N"`` → N workers; :class:`InputError` otherwise."""
    kind, _, count = spec.partition(":")
    if kind != "local" or (count and not (count.isdigit() and int(count) >= 1)):
        raise InputError(f"--cluster {quote(spec)} is not understood; use 'local' or 'local:N' with N ≥ 1 workers.")
    return int(count) if count else None


def parse_scheduler(address: str) -> str:
    """``address`` if it reads as a scheduler's address (``tcp://HOST:PORT``); :class:`InputError` otherwise."""
    match = _ADDRESS.fullmatch(address)
    if match is None or not 1 <= int(match.group(1)) <= 65535:
        raise InputError(
            f"--scheduler {quote(address)} is not a Dask scheduler address; give the one 'dask scheduler' prints, "
            "tcp://HOST:PORT (PORT from 1 to 65535)."
        )
    return address


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, cluster: str | None = None) -> Iterator[Client]:
    """A :class:`distributed.Client` for one run, closed afterwards — give exactly one of the two.

    ``scheduler`` (``tcp://HOST:PORT``) connects to a running cluster; ``cluster`` (``"local"`` or
    ``"local:N"``) starts a :class:`distributed.LocalCluster` of N single-threaded worker processes (default: one
    per core) and shuts it down after the run. Waits for a first worker and checks that every worker runs this
    nnfb version; :class:`InputError` (saying what to do) when the scheduler cannot be reached or no worker comes.
    """
    if (scheduler is None) == (cluster is None):
        raise InputError("Give either a scheduler address or a local cluster (--scheduler or --cluster), not both.")
    workers = parse_cluster(cluster) if cluster is not None else None
    if scheduler is not None:
        parse_scheduler(scheduler)
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError as err:
        raise InputError(
            "Running on a cluster needs the 'dask' and 'distributed' packages; install the versions in "
            "requirements.txt with pip."
        ) from err
    with contextlib.ExitStack() as stack:
        if cluster is not None:
            stack.enter_context(dask.config.set(LOCAL_WORKER_CONFIG))  # the worker processes inherit it
            # ERROR: a worker killed when the run is over (it took > 4 s to stop) is not worth a warning.
            local = LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                # No dashboard, and its HTTP server (health, metrics) on a free port: the default, 8787, may be taken.
                scheduler_kwargs={"dashboard_address": ":0"},
                silence_logs=logging.ERROR,
            )
            address = stack.enter_context(local).scheduler_address
        else:
            address = str(scheduler)
        try:
            client = stack.enter_context(Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False))
        except (OSError, TimeoutError, ValueError) as err:
            raise InputError(
                f"Cannot reach a Dask scheduler at {quote(address)} ({err}); start one with 'dask scheduler' "
                "and give the address it prints (tcp://HOST:PORT)."
            ) from None
        check_workers(client)
        yield client


def check_workers(client: Client, timeout: float = WORKER_TIMEOUT) -> int:
    """Wait for a first worker and check that every worker runs this nnfb version; the number of workers."""
    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError:
        address = str(getattr(client.scheduler, "address", "the scheduler's address"))
        raise InputError(
            f"No Dask worker joined the scheduler at {quote(address)} within {timeout:.0f} s; "
            f"start 'dask worker {address} --nthreads 1' on each machine."
        ) from None
    try:
        found = client.run(_nnfb_identity)
    except Exception as err:  # a worker that cannot import nnfb fails to unpickle the probe
        raise InputError(
            f"A Dask worker cannot run nnfb ({type(err).__name__}: {err}); install nnfb {__version__} and its "
            "requirements on every worker (or put this checkout on the worker's PYTHONPATH)."
        ) from None
    check_identities(found, _nnfb_identity())
    return len(found)


def check_identities(found: dict[str, tuple[str, str]], mine: tuple[str, str]) -> None:
    """:class:`InputError` naming the first worker whose ``(version, code digest)`` differs from ``mine``."""
    wrong = {worker: tuple(identity) for worker, identity in found.items() if tuple(identity) != tuple(mine)}
    if wrong:
        worker, (version, code) = sorted(wrong.items())[0]
        raise InputError(
            f"Dask worker {quote(worker)} runs other nnfb code (version {version}, code {code[:12]}) than this "
            f"machine (version {mine[0]}, code {mine[1][:12]}); install the same nnfb on every worker."
        )


def worker_count(client: Client) -> int:
    """How many workers the client's cluster has now."""
    return len(client.scheduler_info(n_workers=-1).get("workers", {}))


def _nnfb_identity() -> tuple[str, str]:
    """This process's nnfb: its version and a SHA-256 of its source files (the same version string can hide
    edited code, and a worker with other code would compute other numbers)."""
    from pathlib import Path

    import nnfb
    from nnfb.version import __version__ as version

    root = Path(nnfb.__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return version, digest.hexdigest()


def _on_worker(step: Callable[..., Any], torch_threads: int | None, *args: Any) -> Any:
    """Run one protocol step on a worker: one at a time per process, torch/BLAS threads capped."""
    with _TASK_LOCK, limited_threads(torch_threads):
        return step(*args)


def _facts(step_result: Any) -> Any:
    return step_result.facts


def cluster_folds(
    client: Client,
    table: StrokeTable,
    novices: Sequence[str],
    methods: Sequence[FeedbackMethod],
    options: FoldOptions,
    *,
    chunk_strokes: int,
    progress: Progress,
) -> list[FoldResult]:
    """Every fold of ``novices`` on ``client``'s workers (see the module); folds in ``novices`` order.

    ``progress(done, total, message)`` is called on the caller's thread each time a task finishes.
    """
    from distributed import as_completed

    futures: list[Any] = []  # everything submitted, cancelled if the run fails
    messages: dict[Any, str] = {}  # by task key
    folds: list[tuple[Any, Any, list[Any]]] = []

    def submit(message: str | None, step: Callable[..., Any], *args: Any) -> Any:
        key = f"nnfb-{step.__name__.strip('_')}-{uuid.uuid4().hex}"  # what the Dask dashboard shows
        future = client.submit(_on_worker, step, options.torch_threads, *args, key=key)
        futures.append(future)
        if message is not None:
            messages[future.key] = message
        return future

    try:
        shared = client.scatter(table, hash=False)
        futures.append(shared)
        for novice in novices:
            # The number of test strokes is known before training: the same seeded choice as the fold's own.
            n_evaluated = len(fold_rows(table, novice, options)[3])
            kinds = ", ".join(fold_kinds(methods))
            models = submit(f"{novice}: trained {kinds}", train_fold_models, shared, novice, methods, options)
            classifiers = submit(
                f"{novice}: trained the six evaluation classifiers", train_fold_classifiers, shared, novice, options
            )
            scores = []
            for method in methods:
                parts = [
                    submit(
                        f"{novice}: {method.name} strokes {start + 1}–{stop}", search_part, models, method, start, stop
                    )
                    for start, stop in method_parts(method, n_evaluated, chunk_strokes)
                ]
                scores.append(
                    submit(f"{novice}: {method.name} done", score_targets, models, classifiers, method, parts, options)
                )
            folds.append((submit(None, _facts, models), submit(None, _facts, classifiers), scores))
        counted = [f for f in futures if f.key in messages]
        total = len(counted)
        progress(0, total, f"{count_text(len(novices), 'fold')} in {total} tasks: {', '.join(novices)}")
        for done, future in enumerate(as_completed(counted, loop=client.loop), start=1):
            if future.status == "error":
                future.result()  # raises the task's own exception (an InputError stays one)
            progress(done, total, messages[future.key])
        results = []
        for models_facts, classifier_facts, scores in folds:
            results.append(assemble_fold(models_facts.result(), classifier_facts.result(), client.gather(scores)))
        return results
    finally:
        client.cancel(futures)


__all__ = [
    "CONNECT_TIMEOUT",
    "LOCAL_WORKER_CONFIG",
    "WORKER_TIMEOUT",
    "check_identities",
    "check_workers",
    "cluster_folds",
    "dask_client",
    "parse_cluster",
    "parse_scheduler",
    "worker_count",
]
