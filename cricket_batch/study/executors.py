"""Executors: run trials in a local pool of worker processes, or as Ray tasks.

Both take the config and a list of :class:`TrialSpec` and yield one :class:`Outcome` per
trial as it finishes, in completion order.  Results come back to the caller (the sweep
writes the files), so a worker never touches the output folder.

Failure isolation: a trial that raises becomes a row with ``failure_reason =
row.error_reason(exc)`` ("error: <ExcType>: <message>"); a trial that kills its worker
(segfault, out of memory, ``os._exit``) becomes a row with ``failure_reason =
row.CRASHED``, and the pool starts a replacement worker.

Test hooks (checked inside the worker, before the trial runs): ``CRICKET_CRASH_TRIAL`` and
``CRICKET_RAISE_TRIAL`` hold a comma list of trial ids or ``gait:height:seed`` selectors
(``rolling:0.5h:1``, ``rolling:0.03:0``); a selected trial kills its worker with SIGSEGV,
or raises ``RuntimeError``.
"""

from __future__ import annotations

import logging
import os
import signal
import time
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import pandas as pd

from ..model.config import Config, parse_height
from .row import CRASHED, error_reason, failed_row, identify, identity, is_broken
from .trial import run_trial

CRASH_ENV = "CRICKET_CRASH_TRIAL"
RAISE_ENV = "CRICKET_RAISE_TRIAL"
EXECUTORS = ("local", "ray")


class ExecutorUnavailable(RuntimeError):
    """The executor asked for cannot be used here (e.g. Ray is not installed)."""


@dataclass(frozen=True)
class TrialSpec:
    """One point of a sweep grid."""

    trial_id: str
    gait: str
    step_height_m: float
    seed: int
    overrides: tuple = ()  # ((config key, value), ...): a point of the --set axes


@dataclass
class Outcome:
    """What came back for one trial: its row, its series (None when it errored or
    crashed), its metadata, and how it ran (``wall_s``, ``peak_rss_mb``, ``pid``)."""

    spec: TrialSpec
    row: dict
    series: pd.DataFrame | None
    meta: dict | None
    stats: dict = field(default_factory=dict)

    @property
    def failure_reason(self) -> str | None:
        return self.row.get("failure_reason")

    @property
    def broken(self) -> bool:
        """Errored or crashed (as opposed to a physical failure such as ``stuck``)."""
        return is_broken(self.failure_reason)


def failure_row(cfg: Config, config_hash: str, spec: TrialSpec, reason: str) -> dict:
    """The row of a trial that produced no result (:func:`row.failed_row`), with the
    identity of its effective config (``config_hash`` is the sweep's config's)."""
    try:
        eff = identify(cfg, spec.gait, spec.step_height_m, spec.seed, spec.overrides).cfg
        config_hash, h_m = eff.hash(), eff.h_m
    except ValueError:  # a point the config model refuses: named by the sweep's config
        h_m = cfg.h_m
    ident = identity(h_m, config_hash, spec.trial_id, spec.gait, spec.step_height_m, spec.seed)
    return failed_row(ident, reason, spec.overrides)


# --------------------------------------------------------------------------- one trial
def _selected(env: str, cfg: Config, spec: TrialSpec) -> bool:
    text = os.environ.get(env, "")
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        if item == spec.trial_id:
            return True
        parts = item.split(":")
        if len(parts) != 3:
            continue
        gait, height, seed = parts
        try:
            h_m = parse_height(height, cfg.h_m)
            s = int(seed)
        except ValueError:
            continue
        if gait == spec.gait and abs(h_m - spec.step_height_m) < 1e-9 and s == spec.seed:
            return True
    return False


def _die() -> None:  # pragma: no cover - runs in a worker that then dies
    try:
        import resource

        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # no core file
    except (ImportError, ValueError, OSError):
        pass
    os.kill(os.getpid(), signal.SIGSEGV)
    os._exit(139)


def peak_rss_mb() -> float:
    """This process's peak resident set size (MB)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_one(cfg: Config, config_hash: str, spec: TrialSpec) -> Outcome:
    """Run one trial in this process; an exception becomes an ``error: ...`` row."""
    if _selected(CRASH_ENV, cfg, spec):
        _die()
    t0 = time.perf_counter()
    series = meta = None
    try:
        if _selected(RAISE_ENV, cfg, spec):
            raise RuntimeError(f"{RAISE_ENV} asked trial {spec.trial_id} to raise")
        res = run_trial(cfg, spec.gait, spec.step_height_m, spec.seed, overrides=spec.overrides)
        if res.row["trial_id"] != spec.trial_id:
            raise RuntimeError(
                f"the worker computed config hash {res.row['config_hash']}, expected "
                f"{config_hash} (is the URDF the same file on every node?)"
            )
        row, series, meta = res.row, res.series, res.meta
    except Exception as exc:
        row = failure_row(cfg, config_hash, spec, error_reason(exc))
        series = meta = None
    stats = {
        "wall_s": time.perf_counter() - t0,
        "peak_rss_mb": peak_rss_mb(),
        "pid": os.getpid(),
    }
    return Outcome(spec, row, series, meta, stats)


def crashed(cfg: Config, config_hash: str, spec: TrialSpec, **stats) -> Outcome:
    return Outcome(spec, failure_row(cfg, config_hash, spec, CRASHED), None, None, stats)


# --------------------------------------------------------------------------- local pool
def _worker_main(conn, cfg: Config, config_hash: str) -> None:  # pragma: no cover - child
    """One worker process: receive a spec, run it (its own PyBullet client, created and
    closed inside ``run_trial``), send the outcome back; ``None`` or EOF ends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    try:  # the engine's C-level chatter (b3Warning ...) would garble the caller's terminal
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)
    except OSError:
        pass
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):
            return
        if spec is None:
            return
        out = run_one(cfg, config_hash, spec)
        try:
            conn.send(out)
        except (BrokenPipeError, OSError):
            return


def _start_helpers_deaf_to_ctrl_c() -> None:
    """Start multiprocessing's fork server (and its resource tracker) with SIGINT ignored,
    which they inherit (and so does every worker the fork server forks): a Ctrl-C sent to
    the whole process group, as a terminal sends it, then reaches only this process, which
    stops the workers itself.  Otherwise a Ctrl-C while the fork server is still importing
    the package prints its KeyboardInterrupt traceback.  The window with SIGINT ignored
    here is the spawn only (the fork server imports in its own time)."""
    import threading
    from multiprocessing import forkserver

    if threading.current_thread() is not threading.main_thread():
        forkserver.ensure_running()
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, old)


class _Worker:
    def __init__(self, ctx, cfg: Config, config_hash: str):
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(
            target=_worker_main,
            args=(child, cfg, config_hash),
            daemon=True,
            name="cricket-worker",
        )
        self.proc.start()
        child.close()
        self.spec: TrialSpec | None = None
        self.t0 = 0.0

    def give(self, spec: TrialSpec) -> None:
        self.spec = spec
        self.t0 = time.perf_counter()
        self.conn.send(spec)

    def stop(self, timeout: float = 5.0) -> None:
        if self.proc.is_alive():
            if self.spec is None:
                try:
                    self.conn.send(None)
                except (BrokenPipeError, OSError):
                    pass
            else:
                self.proc.terminate()
            self.proc.join(timeout)
            if self.proc.is_alive():
                self.proc.kill()
                self.proc.join(timeout)
        self.conn.close()


class LocalPool:
    """A pool of ``jobs`` worker processes, one trial at a time each.

    Workers start from a fork server that has already imported the package (and
    PyBullet, with no client connected), so starting one, or a replacement after a crash,
    is cheap, and no PyBullet state is ever inherited from the caller.
    """

    name = "local"

    def __init__(self, jobs: int | None = None, start_method: str = "forkserver"):
        self.jobs = jobs or os.cpu_count() or 1
        if self.jobs < 1:
            raise ValueError(f"jobs must be >= 1, got {self.jobs}")
        self.start_method = start_method
        self.workers_started = 0

    def _context(self):
        import multiprocessing as mp

        ctx = mp.get_context(self.start_method)
        if self.start_method == "forkserver":
            ctx.set_forkserver_preload([__name__])
            _start_helpers_deaf_to_ctrl_c()
        return ctx

    def run(self, cfg: Config, config_hash: str, specs: Iterable[TrialSpec]) -> Iterator[Outcome]:
        from multiprocessing.connection import wait

        pending = deque(specs)
        if not pending:
            return
        ctx = self._context()
        workers: list[_Worker] = []
        lost = [0]  # workers lost in a row before taking a trial

        def start() -> _Worker:
            w = _Worker(ctx, cfg, config_hash)
            self.workers_started += 1
            workers.append(w)
            return w

        def retire(w: _Worker) -> None:
            w.stop()
            workers.remove(w)

        def feed(w: _Worker | None) -> None:
            """Give the next pending trial to ``w`` (or to a new worker if ``w`` is None
            or has died)."""
            while pending:
                if w is None or not w.proc.is_alive():
                    if w is not None:
                        retire(w)
                    w = start()
                spec = pending.popleft()
                try:
                    w.give(spec)
                    lost[0] = 0
                    return
                except OSError:  # died between the check and the send: not its fault
                    lost[0] += 1
                    if lost[0] > 3 + 2 * self.jobs:
                        raise RuntimeError("worker processes die as soon as they start") from None
                    w.spec = None
                    pending.appendleft(spec)
                    retire(w)
                    w = None
            if w is not None:
                retire(w)

        try:
            for _ in range(min(self.jobs, len(pending))):
                feed(None)
            while any(w.spec is not None for w in workers):
                busy = [w for w in workers if w.spec is not None]
                ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy]))
                for w in busy:
                    died = w.proc.sentinel in ready
                    if w.conn not in ready and not died:
                        continue
                    out = _receive(w.conn)
                    if out is None and not died and w.proc.is_alive():
                        continue  # spurious wake-up
                    spec, wall = w.spec, time.perf_counter() - w.t0
                    w.spec = None
                    if out is None:  # the worker died with this trial in flight
                        w.proc.join(5.0)
                        out = crashed(
                            cfg,
                            config_hash,
                            spec,
                            wall_s=wall,
                            exitcode=w.proc.exitcode,
                            pid=w.proc.pid,
                        )
                        retire(w)
                        w = None
                    yield out
                    feed(w)
        finally:
            for w in workers:
                w.stop()


def _receive(conn):
    """A worker's outcome if one is waiting on ``conn``, else None."""
    try:
        if conn.poll():
            return conn.recv()
    except Exception:  # EOF, or a message cut short by the worker's death
        pass
    return None


def stop_helpers() -> None:
    """Stop (and reap) multiprocessing's fork server and resource tracker, if running.

    They would otherwise outlive a process that exits right after a sweep, as orphans
    that an init which does not reap leaves as zombies.  Best effort: uses the
    standard library's private ``_stop`` where it exists; a later pool restarts them."""
    import contextlib
    from multiprocessing import forkserver, resource_tracker

    for helper in (
        getattr(forkserver, "_forkserver", None),
        getattr(resource_tracker, "_resource_tracker", None),
    ):
        stop = getattr(helper, "_stop", None)
        if stop is not None:
            with contextlib.suppress(Exception):
                stop()


# --------------------------------------------------------------------------- ray
def import_ray():
    try:
        import ray
    except ImportError:
        raise ExecutorUnavailable(
            "the ray executor needs Ray, which is not installed (pip install 'cricket-batch[ray]')"
        ) from None
    return ray


def ray_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("ray") is not None


class RayExecutor:
    """Each trial is a Ray task (one CPU, no retries: a crash is a result).

    Connects to ``address`` (or ``RAY_ADDRESS``) when given, else starts a local Ray with
    ``jobs`` CPUs; an already initialised Ray (``ray.init`` by the caller) is used as is.
    On a cluster, every node needs the package installed and the URDF at the same path.
    """

    name = "ray"

    def __init__(self, jobs: int | None = None, address: str | None = None):
        self.jobs = jobs
        self.address = address or os.environ.get("RAY_ADDRESS") or None

    def run(self, cfg: Config, config_hash: str, specs: Iterable[TrialSpec]) -> Iterator[Outcome]:
        ray = import_ray()
        specs = list(specs)
        if not specs:
            return
        started = False
        if not ray.is_initialized():
            kw = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR)
            if self.address:
                ray.init(address=self.address, **kw)
            else:
                ray.init(address="local", num_cpus=self.jobs or os.cpu_count() or 1, **kw)
            started = True
        from ray import exceptions as rex

        task = ray.remote(num_cpus=1, max_retries=0)(run_one)
        cfg_ref = ray.put(cfg)
        refs = {task.remote(cfg_ref, config_hash, s): (s, time.perf_counter()) for s in specs}
        try:
            while refs:
                done, _ = ray.wait(list(refs), num_returns=1)
                for ref in done:
                    spec, t0 = refs.pop(ref)
                    try:
                        yield ray.get(ref)
                    except rex.RayTaskError as exc:  # raised outside the trial (e.g. import)
                        cause = getattr(exc, "cause", None) or exc
                        row = failure_row(cfg, config_hash, spec, error_reason(cause))
                        yield Outcome(spec, row, None, None, {"wall_s": time.perf_counter() - t0})
                    except rex.RayError:  # worker or node died, out of memory
                        yield crashed(cfg, config_hash, spec, wall_s=time.perf_counter() - t0)
        finally:
            for ref in refs:
                try:
                    ray.cancel(ref, force=True)
                except Exception:  # noqa: BLE001 - best effort
                    pass
            if started:
                ray.shutdown()


def check_ray_address(address: str | None, timeout_s: float = 3.0) -> None:
    """Fail fast (``ExecutorUnavailable``) when a ``host:port`` Ray address does not accept
    connections: ``ray.init`` would retry for minutes.  ``auto``, ``local`` and ``ray://``
    client addresses are left to Ray."""
    import socket

    if not address or address in ("auto", "local") or "://" in address:
        return
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise ExecutorUnavailable(f"Ray address '{address}' is not host:port")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise ExecutorUnavailable(
            f"cannot reach the Ray cluster at {address} ({exc.strerror or exc})"
        ) from None


def make_executor(name: str, jobs: int | None = None, ray_address: str | None = None):
    if name == "local":
        return LocalPool(jobs)
    if name == "ray":
        import_ray()
        ex = RayExecutor(jobs, ray_address)
        check_ray_address(ex.address)
        return ex
    raise ValueError(f"unknown executor '{name}' (choose {', '.join(EXECUTORS)})")
