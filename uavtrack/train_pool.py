"""Training cycles in several processes: the edge of planner.learn.training's batches.

``uavtrack train --parallel-cycles B --jobs J`` learns B cycles at a time (each from the tables as
the batch found them; planner/learn/training.py says how they are merged) and runs each batch
on J worker processes. Each worker builds its learner and simulators once, from the same
:class:`~planner.learn.training.LearnerSpec`, and keeps them over the cycles it flies (as the
sequential learner keeps its planning maps), so a cycle costs one run, not a start-up. The
tables depend on B only: J = 1 (every cycle here, in turn) gives the same file as any J.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from multiprocessing import get_context

from planner.learn.training import (
    BatchRunner,
    CycleOutcome,
    CycleTask,
    Learner,
    LearnerSpec,
    Tables,
    fly_from,
)
from planner.sim.simulator import Simulator
from uavtrack.sweep import terminate_workers

_worker: tuple[Learner, list[Simulator]] | None = None


class TrainingWorkerFailed(RuntimeError):
    """A worker process died (killed, out of memory) before its cycle came back."""


def _start(spec: LearnerSpec) -> None:
    global _worker
    # Ctrl-C in a terminal reaches every process of its group: the parent stops the workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _worker = (spec.learner(), spec.simulators())


def _fly(task: CycleTask, start: Tables) -> CycleOutcome:
    assert _worker is not None, "the worker was not started"
    learner, sims = _worker
    return fly_from(learner, sims, task, start)


@contextmanager
def worker_batches(jobs: int) -> Iterator[Callable[[LearnerSpec], BatchRunner]]:
    """A factory of batch runners (``train(..., run_batch=...)``) on ``jobs`` worker processes,
    shut down on leaving the block (on an error or Ctrl-C the workers are stopped, not waited
    for)."""
    pools: list[ProcessPoolExecutor] = []

    def make(spec: LearnerSpec) -> BatchRunner:
        pool = ProcessPoolExecutor(
            max_workers=jobs, mp_context=get_context("spawn"), initializer=_start,
            initargs=(spec,),
        )  # fmt: skip
        pools.append(pool)

        def run(tasks: Sequence[CycleTask], start: Tables) -> list[CycleOutcome]:
            futures = [pool.submit(_fly, task, start) for task in tasks]
            try:
                return [f.result() for f in futures]
            except BrokenProcessPool as exc:
                raise TrainingWorkerFailed(
                    f"a training worker process stopped during cycles {tasks[0].cycle + 1}-"
                    f"{tasks[-1].cycle + 1} (killed, or out of memory?): nothing was written;"
                    " run again with fewer --jobs"
                ) from exc

        return run

    try:
        yield make
    except BaseException:
        for pool in pools:
            terminate_workers(pool)
        raise
    finally:
        for pool in pools:
            pool.shutdown(wait=True, cancel_futures=True)
