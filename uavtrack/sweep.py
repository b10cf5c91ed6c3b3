"""``uavtrack sweep``: every (scenario, policy, seed) cell run once in the in-process simulator,
one JSON record per run, resumable, on local worker processes or on a Ray cluster.

Records go to ``OUT/records.jsonl`` as each run ends (one line, flushed and synced), so a sweep
that is stopped loses at most the runs under way; started again with the same ``OUT`` it runs only
the cells that have no record. A cell is keyed by the scenario file's content (SHA-256), the
policy (and a learned policy's file, by its SHA-256), the seed and the number of decision steps: a scenario file that changed is a new cell, and records of other sweeps in
the same folder are kept and left out of this sweep's summary. A last line cut short by a crash
is dropped (and said so); a damaged line elsewhere stops the sweep with its line number.

Parallel runs use local worker processes (``--jobs``, default: the cores), or the cells go to an
existing Ray cluster (``--ray ADDRESS`` or ``auto``): Ray is the engine, each cell one task; the
records are the same either way (runs are seeded per cell), apart from ``wall_s``.

The summary (uavtrack/sweep_summary.py) is written to ``OUT/summary.json`` and
``OUT/summary.md``.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any, TextIO

import yaml

from planner.config import ConfigError, scenario_from_mapping
from uavtrack.usage import UsageError

RECORDS = "records.jsonl"
#: Record fields that depend on the machine, not on the run (left out when comparing runs).
TIMING_FIELDS = ("wall_s", "worker")


@dataclass(frozen=True)
class ScenarioFile:
    """A scenario to sweep: where it came from, its text (workers parse it: on a Ray cluster
    they need not share this file system) and the SHA-256 of that text."""

    path: str
    text: str
    sha256: str
    name: str
    family: str

    @classmethod
    def read(cls, path: Path) -> ScenarioFile:
        from uavtrack.config_io import read_yaml

        text, data = read_yaml(path)
        scenario = scenario_from_mapping(data, str(path))  # refused here, not in a worker
        generated = data.get("x-generated") if isinstance(data, dict) else None
        family = str(generated.get("family", "given")) if isinstance(generated, dict) else "given"
        sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
        return cls(str(path), text, sha, scenario.name, family)


@dataclass(frozen=True)
class Cell:
    """One run: a scenario, a policy (with the SHA-256 of its file, for a learned one), a seed
    and how many decision steps to fly."""

    scenario: ScenarioFile
    policy: str
    seed: int
    steps: int
    policy_sha256: str = ""
    #: The learned policy's file when not the shipped one (``--policy-file``), as an absolute
    #: path: workers read it there (on a Ray cluster, every node must see it at that path).
    policy_file: str = ""
    #: The learned policy's file as the records name it.
    policy_label: str = ""

    @property
    def key(self) -> tuple[str, str, str, int, int]:
        return (self.scenario.sha256, self.policy, self.policy_sha256, self.seed, self.steps)


def scenario_files(paths: Sequence[Path]) -> list[ScenarioFile]:
    """The scenarios named on the command line: files, and every ``*.yaml`` of each folder (in
    name order). Two files with the same scenario name are refused (records are read by name)."""
    found: list[Path] = []
    for p in paths:
        if p.is_dir():
            inside = sorted(p.glob("*.yaml"))
            if not inside:
                raise ConfigError(f"{p}: no scenario files (*.yaml) in this folder")
            found.extend(inside)
        elif p.exists():
            found.append(p)
        else:
            raise ConfigError(f"{p}: no such file or folder")
    unique: dict[Path, Path] = {}  # a file named twice (a folder and a file in it) counts once
    for p in found:
        unique.setdefault(p.resolve(), p)
    files = [ScenarioFile.read(p) for p in unique.values()]
    seen: dict[str, str] = {}
    for f in files:
        if f.name in seen:
            raise ConfigError(f"{f.path}: scenario name {f.name!r} is also {seen[f.name]}'s")
        seen[f.name] = f.path
    return files


def plan_cells(
    files: Sequence[ScenarioFile],
    policies: Sequence[str],
    seeds: Sequence[int],
    steps: int | None = None,
    policy_file: Path | None = None,
) -> list[Cell]:
    """Every (scenario, policy, seed), scenario-major, for ``steps`` decision steps (None: each
    scenario's own); each learned policy checked to have its file for each scenario before
    anything runs (``policy_file``, or the shipped one: uavtrack.policy_io.policy_path). A
    policy may carry settings (planner/sim/policy_spec.py); its cells name its canonical spec."""
    from planner.sim.factory import PolicyOptions, learned_kind
    from planner.sim.policy import PolicyFileError
    from planner.sim.policy_spec import parse_policy_spec
    from uavtrack.policy_io import open_policy, policy_label, policy_path

    given = "" if policy_file is None else str(Path(policy_file).resolve())
    specs = {policy: parse_policy_spec(policy) for policy in policies}
    cells = []
    for f in files:
        scenario = _scenario(f)
        learned: dict[str, tuple[str, str, str]] = {}  # policy -> (SHA-256, file, label)
        for policy in policies:
            spec = specs[policy]
            # A missing or unfit policy file is refused now, in one line.
            options = spec.options(PolicyOptions(policy_file=policy_file))
            try:
                open_policy(spec.name, scenario, options)
            except PolicyFileError:
                raise
            except ValueError as exc:
                raise ConfigError(f"{policy}: {exc}") from None
            kind = learned_kind(spec.name)
            if kind is None:
                learned[policy] = ("", "", "")
                continue
            path = policy_path(scenario, kind, policy_file)
            sha = hashlib.sha256(path.read_bytes()).hexdigest()
            label = shown_path(str(path)) if given else policy_label(path)
            learned[policy] = (sha, given, label)
        length = scenario.time.steps if steps is None else steps
        cells += [
            Cell(f, specs[p].text, s, length, *learned[p]) for p in policies for s in seeds
        ]
    return list(dict.fromkeys(cells))  # each cell once, in order


def _scenario(f: ScenarioFile) -> Any:
    return scenario_from_mapping(yaml.safe_load(f.text), f.path)


def run_cell(cell: Cell) -> dict[str, Any]:
    """One run: the simulator with a fresh policy, seeded by the cell; its record."""
    from planner.sim.metrics import run_metrics
    from planner.sim.simulator import Simulator
    from uavtrack.families import features
    from planner.sim.factory import PolicyOptions, learned_kind
    from planner.sim.policy_spec import parse_policy_spec
    from uavtrack.policy_io import open_policy, policy_path

    started = time.perf_counter()
    scenario = _scenario(cell.scenario)
    spec = parse_policy_spec(cell.policy)
    options = spec.options(
        PolicyOptions(policy_file=Path(cell.policy_file) if cell.policy_file else None)
    )
    kind = learned_kind(spec.name)
    if kind is not None:
        # The file flown must be the one the cell was planned with (its key holds the hash).
        path = policy_path(scenario, kind, options.policy_file)
        if hashlib.sha256(path.read_bytes()).hexdigest() != cell.policy_sha256:
            raise ConfigError(
                f"{path}: changed since the sweep was planned; start the sweep again"
            )
    policy = open_policy(spec.name, scenario, options)
    record = Simulator(scenario).run(policy, cell.seed, cell.steps)
    metrics = run_metrics(record).to_json()
    loss = metrics["tracking_loss"]
    return {
        "scenario": cell.scenario.name,
        "scenario_sha256": cell.scenario.sha256,
        "file": shown_path(cell.scenario.path),
        "family": cell.scenario.family,
        "features": features(scenario),
        "d_min_m": scenario.algorithm.d_min_m,
        "policy": cell.policy,
        "policy_sha256": cell.policy_sha256,
        **({"policy_file": cell.policy_label} if cell.policy_label else {}),
        **metrics,
        "total_loss": int(sum(loss.values())),  # type: ignore[union-attr]
        "total_unreachable": int(sum(metrics["unreachable_steps"].values())),  # type: ignore[union-attr]
        "wall_s": round(time.perf_counter() - started, 3),
        "worker": os.getpid(),
    }


def shown_path(path: str) -> str:
    """A scenario file as a record names it: relative to the working folder when it lies in it
    (records kept with a project then name no folder of the machine that made them)."""
    p = Path(path)
    if p.is_absolute():
        try:
            return str(p.relative_to(Path.cwd()))
        except ValueError:
            return path
    return path


def record_key(record: dict[str, Any]) -> tuple[str, str, str, int, int]:
    return (str(record["scenario_sha256"]), str(record["policy"]),
            str(record.get("policy_sha256", "")), int(record["seed"]),
            int(record["steps"]))  # fmt: skip


def read_records(path: Path, warn: TextIO | None = None) -> list[dict[str, Any]]:
    """The records of ``path`` (none if it does not exist). A last line cut short (a crash in
    the middle of writing it) is removed from the file, and said so on ``warn`` (default: the
    standard error); a damaged line elsewhere is refused."""
    warn = warn or sys.stderr
    if not path.exists():
        return []
    raw = path.read_bytes()
    if raw and not raw.endswith(b"\n"):
        last = raw.rsplit(b"\n", 1)[-1]
        try:  # a whole record whose newline was not written: end its line, keep it
            record_key(json.loads(last))
        except (ValueError, KeyError, TypeError):
            pass
        else:
            with path.open("ab") as f:
                f.write(b"\n")
            raw += b"\n"
    lines = raw.split(b"\n")
    records: list[dict[str, Any]] = []
    good_end = 0
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            good_end += len(line) + 1
            continue
        try:
            record = json.loads(line)
            record_key(record)
        except (ValueError, KeyError, TypeError):
            if number == len(lines):  # the last line, without its newline: cut short
                print(f"{path}: the last record was cut short (a stopped sweep); dropped, its"
                      " cell runs again", file=warn)  # fmt: skip
                with path.open("r+b") as f:
                    f.truncate(good_end)
                break
            raise ConfigError(f"{path}: line {number} is not a sweep record") from None
        records.append(record)
        good_end += len(line) + 1
    return records


class RecordFile:
    """``records.jsonl``, appended to one line per finished run."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._file = path.open("a", encoding="utf-8")

    def append(self, record: dict[str, Any]) -> None:
        self._file.write(json.dumps(record, sort_keys=True, separators=(",", ":")) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


def run_sweep(
    cells: Sequence[Cell],
    out: Path,
    jobs: int | None = None,
    ray_address: str | None = None,
    progress: bool = True,
    log: TextIO | None = None,
) -> list[dict[str, Any]]:
    """Run every cell of ``cells`` that has no record in ``out`` yet; return the records of all
    of ``cells`` (old and new), in the order of ``cells``. Progress goes to ``log`` (default:
    the standard error at the time of the call)."""
    log = log or sys.stderr
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot create: {exc.strerror or exc}") from None
    path = out / RECORDS
    done = {record_key(r): r for r in read_records(path, log)}
    todo = [c for c in cells if c.key not in done]
    if len(todo) < len(cells):
        print(f"sweep: {len(cells) - len(todo)} of {len(cells)} runs already recorded in {path};"
              f" running the other {len(todo)}", file=log)  # fmt: skip
    records = RecordFile(path)
    bar = _progress(len(cells), len(cells) - len(todo), progress, log)
    try:
        engine = _ray_results if ray_address else _local_results
        for record in engine(todo, jobs or os.cpu_count() or 1, ray_address) if todo else ():
            records.append(record)
            done[record_key(record)] = record
            bar(record)
    except KeyboardInterrupt:
        # Count what the file holds: the signal may come between a record's line and `done`.
        records.close()
        recorded = {record_key(r) for r in read_records(path, log)}
        missing = sum(c.key not in recorded for c in cells)
        print(f"\nsweep: stopped; {len(cells) - missing} of {len(cells)} runs recorded in {path};"
              " the same command runs the rest", file=log)  # fmt: skip
        raise
    finally:
        records.close()
        bar(None)
    return [done[c.key] for c in cells]


class RunFailed(RuntimeError):
    """A run raised: the message names its cell (the records of the others are kept)."""


def _failed(cell: Cell, exc: BaseException) -> RunFailed:
    return RunFailed(f"the run of {cell.scenario.name} ({cell.scenario.path}) with"
                     f" {cell.policy}, seed {cell.seed}, failed: {type(exc).__name__}: {exc}")  # fmt: skip


def _local_results(cells: Sequence[Cell], jobs: int, _: str | None) -> Iterator[dict[str, Any]]:
    if jobs <= 1 or len(cells) <= 1:
        for cell in cells:
            try:
                record = run_cell(cell)
            except Exception as exc:
                raise _failed(cell, exc) from exc
            yield record
        return
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
        pending: dict[Future[dict[str, Any]], Cell] = {}
        queue = iter(cells)
        try:
            for cell in _take(queue, 2 * jobs):
                pending[pool.submit(run_cell, cell)] = cell
            while pending:
                finished, _running = wait(pending, return_when=FIRST_COMPLETED)
                done_now = [(future, pending.pop(future)) for future in finished]
                for future, _cell in done_now:  # every good one recorded before any error
                    if future.exception() is None:
                        yield future.result()
                for future, cell in done_now:
                    error = future.exception()
                    if error is not None:
                        raise _failed(cell, error)
                for cell in _take(queue, len(finished)):
                    pending[pool.submit(run_cell, cell)] = cell
        except BaseException:
            for future in pending:
                future.cancel()
            # Stopped (Ctrl-C, SIGTERM) or failed: the runs in progress are dropped, not waited
            # for (a terminal's Ctrl-C reaches the workers too; a SIGTERM to this process alone
            # does not, and they would run on, orphaned, to the end of their cells).
            terminate_workers(pool)
            raise


def terminate_workers(pool: ProcessPoolExecutor) -> None:
    """Stop a process pool's workers now, not at the end of their work (the executor has no
    public way to)."""
    for proc in list(getattr(pool, "_processes", {}).values()):
        proc.terminate()


def _ray_results(cells: Sequence[Cell], jobs: int, address: str | None) -> Iterator[dict[str, Any]]:
    _check_reachable(address)
    import ray

    try:
        ray.init(address=address, log_to_driver=False, logging_level="ERROR")
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise UsageError(f"--ray {address}: cannot join the Ray cluster: {exc}") from None
    try:
        task = ray.remote(run_cell)
        width = max(2, 2 * int(ray.cluster_resources().get("CPU", jobs)))
        queue = iter(cells)
        pending = {task.remote(c): c for c in _take(queue, width)}
        while pending:
            finished, _ = ray.wait(list(pending), num_returns=1)
            for ref in finished:
                cell = pending.pop(ref)
                try:
                    record = ray.get(ref)
                except Exception as exc:  # the task's own error, as Ray hands it back
                    raise _failed(cell, getattr(exc, "cause", None) or exc) from exc
                yield record
            pending |= {task.remote(c): c for c in _take(queue, len(finished))}
    finally:
        ray.shutdown()


def _check_reachable(address: str | None) -> None:
    """A HOST:PORT that nothing answers on is refused at once (Ray itself would retry for
    minutes); ``auto`` is left to Ray, which finds the cluster on this machine."""
    import socket

    if not address or address == "auto" or ":" not in address:
        return
    host, _, port = address.rpartition(":")
    if not port.isdigit():
        raise UsageError(f"--ray {address}: expected HOST:PORT or auto")
    try:
        with socket.create_connection((host, int(port)), timeout=5.0):
            pass
    except OSError as exc:
        raise UsageError(f"--ray {address}: cannot join the Ray cluster: nothing answers there"
                         f" ({exc.strerror or exc}); is its head node started (ray start"
                         " --head)?") from None  # fmt: skip


def _take(queue: Iterator[Cell], n: int) -> list[Cell]:
    out = []
    for _ in range(n):
        cell = next(queue, None)
        if cell is None:
            break
        out.append(cell)
    return out


def _progress(total: int, already: int, on: bool, log: TextIO) -> Callable[[dict[str, Any] | None], None]:
    """A tqdm bar with an ETA on a terminal; otherwise a line every 5 % of the runs."""
    if not on:
        return lambda _: None
    if log.isatty():
        from tqdm import tqdm

        bar = tqdm(total=total, initial=already, unit="run", desc="sweep", file=log)

        def tick(record: dict[str, Any] | None) -> None:
            if record is None:
                bar.close()
                return
            bar.set_postfix_str(f"{record['scenario']} {record['policy']} {record['seed']}")
            bar.update(1)

        return tick
    count = [already]
    started = time.monotonic()
    every = max(1, total // 20)

    def line(record: dict[str, Any] | None) -> None:
        if record is None:
            return
        count[0] += 1
        ran = count[0] - already
        if ran % every and count[0] != total:
            return
        left = (time.monotonic() - started) / ran * (total - count[0])
        print(f"sweep: {count[0]}/{total} runs ({record['scenario']} {record['policy']} seed"
              f" {record['seed']}: loss {record['total_loss']}); about {left:.0f} s left",
              file=log, flush=True)  # fmt: skip

    return line


def comparable(records: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Records without the fields that depend on the machine, in key order (to compare two
    sweeps of the same cells, e.g. local and on Ray)."""
    rows = [{k: v for k, v in r.items() if k not in TIMING_FIELDS and k != "file"} for r in records]
    return sorted(rows, key=record_key)
