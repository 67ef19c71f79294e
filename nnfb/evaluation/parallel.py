"""Running folds at once through joblib, with progress from the workers, and capping each worker's threads."""

from __future__ import annotations

import contextlib
import multiprocessing
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any, Protocol

from nnfb.data import StrokeTable
from nnfb.evaluation.results import FoldResult

if TYPE_CHECKING:
    from nnfb.evaluation.steps import FoldOptions
    from nnfb.methods import FeedbackMethod

Progress = Callable[[int, int, str], None]
"""``progress(done, total, message)``: ``done`` of ``total`` steps are finished; ``message`` names the last one."""


class FoldRunner(Protocol):
    """What :func:`parallel_folds` runs per novice: :func:`nnfb.evaluation.steps.evaluate_fold`."""

    def __call__(
        self,
        table: StrokeTable,
        novice: str,
        methods: Sequence[FeedbackMethod],
        options: FoldOptions,
        *,
        report: Callable[[str], None] | None = ...,
    ) -> FoldResult: ...


# joblib backends whose workers run on this machine and can reach a local multiprocessing manager.
_LOCAL_BACKENDS = {"LokyBackend", "MultiprocessingBackend", "SequentialBackend"}


def parallel_folds(
    run_fold: FoldRunner,
    table: StrokeTable,
    novices: Sequence[str],
    methods: Sequence[FeedbackMethod],
    options: FoldOptions,
    *,
    n_jobs: int,
    progress: Progress,
    total: int,
    steps_per_fold: int,
) -> list[FoldResult]:
    """``run_fold(table, novice, methods, options)`` for every novice through joblib, in ``novices`` order.

    With a local backend every step a worker reports reaches ``progress`` through a manager queue; a Dask/Ray
    worker on another machine cannot reach one, so progress then advances by ``steps_per_fold`` per fold.
    """
    from joblib import Parallel, delayed
    from joblib.parallel import get_active_backend

    backend, _ = get_active_backend()
    if type(backend).__name__ not in _LOCAL_BACKENDS:
        folds, done = [], 0
        tasks = (delayed(_fold_task)(run_fold, table, novice, methods, options, None) for novice in novices)
        for fold in Parallel(n_jobs=n_jobs, return_as="generator_unordered")(tasks):
            folds.append(fold)
            done += steps_per_fold
            progress(done, total, f"{fold.novice}: fold done")
        return sorted(folds, key=lambda f: list(novices).index(f.novice))
    with multiprocessing.Manager() as manager:
        queue = manager.Queue()
        outcome: dict[str, Any] = {}

        def work() -> None:
            try:
                tasks = (delayed(_fold_task)(run_fold, table, novice, methods, options, queue) for novice in novices)
                outcome["folds"] = Parallel(n_jobs=n_jobs)(tasks)
            except BaseException as err:  # re-raised on the caller's thread below
                outcome["error"] = err
            finally:
                queue.put(None)

        worker = threading.Thread(target=work, name="nnfb-protocol", daemon=True)
        worker.start()
        done = 0
        while (message := queue.get()) is not None:
            done += 1
            progress(min(done, total), total, message)
        worker.join()
    if "error" in outcome:
        raise outcome["error"]
    return list(outcome["folds"])


def _fold_task(
    run_fold: FoldRunner,
    table: StrokeTable,
    novice: str,
    methods: Sequence[FeedbackMethod],
    options: FoldOptions,
    queue: Any,
) -> FoldResult:
    report = None if queue is None else queue.put
    return run_fold(table, novice, methods, options, report=report)


@contextlib.contextmanager
def limited_threads(n: int | None) -> Iterator[None]:
    """Cap torch and BLAS/OpenMP threads to ``n`` inside the block and restore them after (None: leave as is)."""
    if n is None:
        yield
        return
    from threadpoolctl import threadpool_limits

    from nnfb.models.mlp import torch_threads

    with torch_threads(n), threadpool_limits(limits=n):
        yield


__all__ = ["FoldRunner", "Progress", "limited_threads", "parallel_folds"]
