"""Seed sweeps: algorithms x env ids x variants x seeds, on this machine or on a Ray cluster.

    python -m cleancrit.sweep --algos ppo --env-ids InvertedPendulum-v5 Hopper-v5 \\
        --variants vanilla motif+criticality --seeds 1-20 --workers 2
    python -m cleancrit.sweep --seeds 1,3,5 -- --num-envs 4 --hidden-size 128   # after --: to every run
    python -m cleancrit.sweep --backend ray --ray-address auto ...             # on a Ray cluster

Every run is the subprocess ``python algos/<algo>_crit.py --env-id E --seed S --exp-name
<algo>_<variant><exp-suffix> --threads T [--total-timesteps N] <variant flags> <flags after -->``.
The algorithms write ``runs/<env>__<exp_name>__<seed>__<time>/`` relative to their working
directory, so each run starts in a scratch directory whose ``runs`` entry is a link to
``--runs-dir``: all output lands there whatever the backend.

A (env, exp name, seed) combination is skipped when a run directory for it holds ``done.json``
(and, with ``--total-timesteps``, was configured for that many steps); when one holds a
checkpoint but no ``done.json`` and the algorithm's ``--help`` lists ``--resume``, the run is
resumed instead of restarted (with only ``--threads`` and ``--total-timesteps``: a resumed run
keeps its saved settings). Failed runs are retried ``--retries`` times, from the failed
attempt's checkpoint when it left one and the algorithm can resume, else afresh; each run's stdout
and stderr go to ``<log-dir>/<env>__<exp_name>__<seed>.{stdout,stderr}.log`` (appended per
attempt) and the runs that still fail are listed with their last stderr lines at the end.

Ray: each run is one Ray task asking for ``--threads-per-run`` CPUs and ``--num-gpus`` GPUs;
Ray schedules them and ``ray.wait`` reports them as they finish. Every node must have this
checkout and its Python environment at the same path as the driver (a shared home, or the
same image). Output: either ``--runs-dir`` is on a filesystem every node mounts at the same
path (the default), or ``--ray-copy-back`` makes each task write into node-local scratch and
return its run directory (and logs) as a tar archive that the driver unpacks into
``--runs-dir`` (no resume in that mode: a node cannot see earlier checkpoints).
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import tyro

PROJECT_ROOT = Path(__file__).resolve().parent.parent
ALGOS = ("ppo", "vpg", "ddpg", "td3", "sac")
# The paper's variants as the algorithms' own flags (README: Flags).
VARIANT_FLAGS = {
    "vanilla": [],
    "motif": ["--crit", "--lambda-crit", "0"],
    "criticality": ["--crit", "--lambda-motif", "0"],
    "motif+criticality": ["--crit"],
    "eq18": ["--crit", "--crit-grad", "eq18"],
    "criticality_eq18": ["--crit", "--lambda-motif", "0", "--crit-grad", "eq18"],
    "esn": ["--init", "esn"],
    "meanfield": ["--init", "meanfield"],
    "lyapunov": ["--crit", "--crit-mode", "lyapunov"],
    "mutual": ["--crit", "--crit-mode", "mutual"],
}
STDERR_TAIL_LINES = 15


@dataclass
class Args:
    algos: tuple[str, ...] = ("ppo",)
    """algorithms: scripts algos/<algo>_crit.py (ppo, vpg, ddpg, td3, sac)"""
    env_ids: tuple[str, ...] = ("InvertedPendulum-v5",)
    """environment ids, e.g. Hopper-v5 cleancrit/HalfCheetah-V-v5"""
    variants: tuple[str, ...] = ("vanilla", "motif+criticality")
    """vanilla, motif, criticality, motif+criticality, eq18 (both terms, --crit-grad eq18),
    criticality_eq18, esn, meanfield, lyapunov, mutual (the mutual-pair control)"""
    seeds: str = "1-5"
    """seeds: a range '1-20', a list '1,3,5', or both '1-5,10'"""
    total_timesteps: int | None = None
    """passed to every run as --total-timesteps (None: the algorithm's default)"""
    exp_suffix: str = ""
    """appended to every exp name (<algo>_<variant><suffix>): keeps sweeps with different extra
    flags apart, since completed runs are found again by (env, exp name, seed)"""
    runs_dir: str = "runs"
    """where run directories land (created if missing)"""
    log_dir: str | None = None
    """per-run stdout/stderr logs (None: <runs-dir>/sweep_logs)"""
    backend: Literal["local", "ray"] = "local"
    """'local': worker processes on this machine; 'ray': one Ray task per run"""
    workers: int | None = None
    """runs at the same time (local backend, and the CPUs of a local Ray instance);
    None: cores // threads-per-run"""
    threads_per_run: int | None = None
    """torch threads (and OMP/MKL threads) of each run, also its Ray CPU request;
    None: cores // workers, at least 1"""
    retries: int = 1
    """extra attempts for a run that fails"""
    resume: bool = True
    """resume an unfinished run from its checkpoint when the algorithm supports --resume"""
    ray_address: str | None = None
    """address of a running Ray cluster ('auto', 'ray://head:10001'); None starts a local one"""
    num_gpus: float = 0.0
    """GPUs each Ray task asks for (fractions share a GPU)"""
    ray_copy_back: bool = False
    """Ray without a shared filesystem: tasks return their run directory as a tar archive"""
    dry_run: bool = False
    """print the commands and exit"""
    extra: tyro.conf.Suppress[tuple[str, ...]] = ()
    """flags for every run: everything after '--' on the command line"""


@dataclass(frozen=True)
class RunSpec:
    """One run of the sweep; (env, exp_name, seed) finds it again in the runs folder."""

    algo: str
    env_id: str
    variant: str
    seed: int
    exp_name: str

    @property
    def key(self) -> str:
        return f"{safe_env(self.env_id)}__{self.exp_name}__{self.seed}"


@dataclass
class Job:
    """What one attempt needs; picklable, so a Ray task can run it on another node."""

    spec: RunSpec
    script: str
    argv: list[str]
    runs_dir: str
    log_stem: str
    threads: int
    project_root: str
    copy_back: bool = False
    resume_dir: str | None = None  # continue this run directory instead of starting a new one
    resume_argv: list[str] = dataclasses.field(default_factory=list)  # the flags a resume may give
    attempt: int = 1


@dataclass
class Result:
    returncode: int
    stderr_tail: str
    run_dir: str | None = None  # absolute path of the run directory the attempt wrote
    archive: bytes | None = None  # copy-back: tar of the run directory
    logs: dict[str, str] | None = None  # copy-back: {"stdout": ..., "stderr": ...}


class SweepError(Exception):
    """Bad input: reported as one line, exit status 2."""


def safe_env(env_id: str) -> str:
    """The env id as the algorithms put it in run names."""
    return env_id.replace("/", "-").replace(":", "-")


def parse_seeds(text: str) -> list[int]:
    """'1-20' -> 1..20, '1,3,5' -> [1, 3, 5], '1-3,7' -> [1, 2, 3, 7]; order kept, no repeats."""
    seeds: list[int] = []
    for part in text.replace(" ", "").split(","):
        match = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not match:
            raise SweepError(f"bad seed range {text!r}: use '1-20', '1,3,5' or '1-5,10'")
        lo = int(match.group(1))
        hi = int(match.group(2)) if match.group(2) is not None else lo
        if hi < lo:
            raise SweepError(f"bad seed range {part!r}: the end is below the start")
        seeds += [s for s in range(lo, hi + 1) if s not in seeds]
    return seeds


def build_specs(args: Args) -> list[RunSpec]:
    for algo in args.algos:
        if algo not in ALGOS:
            raise SweepError(f"unknown algorithm {algo!r} (choose from {', '.join(ALGOS)})")
        if not (PROJECT_ROOT / "algos" / f"{algo}_crit.py").is_file():
            raise SweepError(f"algorithm {algo!r}: algos/{algo}_crit.py does not exist in {PROJECT_ROOT}")
    for variant in args.variants:
        if variant not in VARIANT_FLAGS:
            raise SweepError(f"unknown variant {variant!r} (choose from {', '.join(VARIANT_FLAGS)})")
    if not args.env_ids:
        raise SweepError("no env ids given (--env-ids)")
    seeds = parse_seeds(args.seeds)
    return [
        RunSpec(algo, env_id, variant, seed, f"{algo}_{variant}{args.exp_suffix}")
        for algo in args.algos
        for env_id in args.env_ids
        for variant in args.variants
        for seed in seeds
    ]


def read_run_dir(path: Path) -> tuple[str, dict, bool] | None:
    """(key, config, finished) of a run directory, from config.json or else its name."""
    config = {}
    if (path / "config.json").is_file():
        try:
            config = json.loads((path / "config.json").read_text())
        except (OSError, json.JSONDecodeError):
            config = {}
    parts = path.name.split("__")
    if "env_id" in config and "exp_name" in config and "seed" in config:
        key = f"{safe_env(config['env_id'])}__{config['exp_name']}__{config['seed']}"
    elif len(parts) == 4 and parts[3].isdigit():
        key = "__".join(parts[:3])
    else:
        return None
    return key, config, (path / "done.json").is_file()


def existing_runs(runs_dir: Path) -> dict[str, list[tuple[Path, dict, bool]]]:
    """Run directories under runs_dir by key, oldest first."""
    found: dict[str, list[tuple[Path, dict, bool]]] = {}
    if not runs_dir.is_dir():
        return found
    for path in sorted(runs_dir.iterdir(), key=lambda p: p.name.rsplit("__", 1)[-1]):
        info = read_run_dir(path) if path.is_dir() else None
        if info is not None:
            found.setdefault(info[0], []).append((path, info[1], info[2]))
    return found


@functools.lru_cache(maxsize=None)
def supports_resume(script: str) -> bool:
    """Whether the algorithm has a --resume flag (cleancrit.run and cleancrit.checkpoint)."""
    try:
        out = subprocess.run(
            [sys.executable, str(script), "--help"],
            capture_output=True,
            text=True,
            timeout=120,
            cwd=tempfile.gettempdir(),
            env=child_env(1, str(PROJECT_ROOT)),
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return "--resume" in out.stdout


def child_env(threads: int, project_root: str) -> dict[str, str]:
    """The run's environment: its thread count for torch's and numpy's pools, and the project
    importable even though the run starts outside it."""
    env = dict(os.environ)
    for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        env[name] = str(threads)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (project_root, env.get("PYTHONPATH")) if p)
    return env


def tail(path: str, lines: int = STDERR_TAIL_LINES) -> str:
    try:
        with open(path, errors="replace") as f:
            return "".join(f.readlines()[-lines:])
    except OSError:
        return ""


def execute_run(job: Job) -> Result:
    """Run one attempt as a subprocess (locally or inside a Ray task) and say how it went."""
    scratch = tempfile.mkdtemp(prefix="cleancrit-sweep-")
    try:
        out_runs = os.path.join(scratch, "out") if job.copy_back else job.runs_dir
        os.makedirs(out_runs, exist_ok=True)
        os.symlink(os.path.abspath(out_runs), os.path.join(scratch, "runs"))
        log_stem = os.path.join(scratch, "log") if job.copy_back else job.log_stem
        # a resumed run keeps its saved settings: only the flags it may change are given
        argv = ["--resume", job.resume_dir, *job.resume_argv] if job.resume_dir else job.argv
        command = [sys.executable, job.script, *argv]
        started = int(time.time())
        with open(log_stem + ".stdout.log", "a") as out, open(log_stem + ".stderr.log", "a") as err:
            header = f"=== attempt {job.attempt}, {time.strftime('%Y-%m-%d %H:%M:%S')}: {' '.join(command)}\n"
            out.write(header)
            err.write(header)
            out.flush()
            err.flush()
            returncode = subprocess.run(
                command, cwd=scratch, stdout=out, stderr=err, env=child_env(job.threads, job.project_root)
            ).returncode
        run_dir = job.resume_dir or newest_run_dir(out_runs, job.spec.key, since=started - 1)
        result = Result(returncode, tail(log_stem + ".stderr.log"), run_dir)
        if job.copy_back:
            result.logs = {s: Path(f"{log_stem}.{s}.log").read_text(errors="replace") for s in ("stdout", "stderr")}
            if run_dir is not None:
                buffer = io.BytesIO()
                with tarfile.open(fileobj=buffer, mode="w:gz") as archive:
                    archive.add(run_dir, arcname=os.path.basename(run_dir))
                result.archive = buffer.getvalue()
                result.run_dir = os.path.join(os.path.abspath(job.runs_dir), os.path.basename(run_dir))
        return result
    finally:
        os.unlink(os.path.join(scratch, "runs"))  # the link first: never delete through it
        shutil.rmtree(scratch, ignore_errors=True)


def newest_run_dir(runs_dir: str, key: str, since: int) -> str | None:
    """The run directory this attempt created: its name is <key>__<unix time>, time >= since."""
    best = None
    for name in os.listdir(runs_dir):
        head, _, stamp = name.rpartition("__")
        if head == key and stamp.isdigit() and int(stamp) >= since and (best is None or name > best):
            best = name
    return os.path.join(os.path.abspath(runs_dir), best) if best else None


class Progress:
    """One status line, rewritten in place on a terminal, printed once per change elsewhere.
    Runs submitted and not yet reported are running up to the backend's capacity (how many
    runs fit at once), pending beyond it."""

    def __init__(self, total: int, skipped: int, capacity: int):
        self.total, self.done, self.skipped, self.capacity = total, skipped, skipped, capacity
        self.outstanding = self.failed = 0
        self.tty = sys.stdout.isatty()
        self.last = ""

    def update(self, message: str | None = None, **changes: int) -> None:
        for name, delta in changes.items():
            setattr(self, name, getattr(self, name) + delta)
        running = min(self.outstanding, self.capacity)
        pending = self.total - self.done - running - self.failed
        line = (
            f"sweep: done {self.done}/{self.total} ({self.skipped} already complete) | "
            f"running {running} | failed {self.failed} | pending {pending}"
        )
        if message:
            print(("\r\033[K" if self.tty else "") + message, flush=True)
        if line != self.last or message:
            print(("\r\033[K" + line) if self.tty else line, end="" if self.tty else "\n", flush=True)
            self.last = line

    def close(self) -> None:
        if self.tty:
            print(flush=True)


class LocalBackend:
    """At most `workers` runs at a time, each a subprocess started from a thread of a pool."""

    def __init__(self, workers: int):
        self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=workers)
        self.capacity = workers

    def submit(self, job: Job):
        return self.pool.submit(execute_run, job)

    def wait(self, handles):
        finished, _ = concurrent.futures.wait(handles, return_when=concurrent.futures.FIRST_COMPLETED)
        out = []
        for handle in finished:
            try:
                out.append((handle, handle.result()))
            except Exception as e:  # noqa: BLE001 - the sweep goes on and reports it
                out.append((handle, Result(-1, f"sweep: {type(e).__name__}: {e}\n")))
        return out

    def shutdown(self):
        self.pool.shutdown(wait=True, cancel_futures=True)


class RayBackend:
    """One Ray task per run with its CPU/GPU request; Ray schedules, ray.wait reports."""

    def __init__(self, args: Args, workers: int, threads: int):
        import ray  # optional dependency: pip install -e ".[ray]"

        self.ray = ray
        self.started_here = not ray.is_initialized()
        if self.started_here:
            if args.ray_address:
                ray.init(address=args.ray_address, log_to_driver=False)
            else:  # a local instance with the same concurrency bound as the local backend
                ray.init(
                    num_cpus=workers * threads,
                    num_gpus=None if args.num_gpus else 0,
                    include_dashboard=False,
                    log_to_driver=False,
                )
        self.task = ray.remote(execute_run).options(
            num_cpus=threads, num_gpus=args.num_gpus, max_retries=0
        )  # retries are the sweep's
        resources = ray.cluster_resources()  # for the progress line: runs that fit at once
        self.capacity = int(resources.get("CPU", threads) // threads)
        if args.num_gpus:
            self.capacity = min(self.capacity, int(resources.get("GPU", 0) // args.num_gpus))

    def submit(self, job: Job):
        return self.task.remote(job)

    def wait(self, handles):
        ready, _ = self.ray.wait(list(handles), num_returns=1)
        out = []
        for handle in ready:
            try:
                out.append((handle, self.ray.get(handle)))
            except self.ray.exceptions.RayError as e:  # a node or worker died
                out.append((handle, Result(-1, f"ray: {type(e).__name__}: {e}\n")))
        return out

    def shutdown(self):
        if self.started_here:
            self.ray.shutdown()


def plan(args: Args, specs: list[RunSpec], runs_dir: Path, log_dir: Path, threads: int):
    """(jobs to run, number already complete): skip finished runs, resume unfinished ones."""
    found = existing_runs(runs_dir)
    jobs, complete = [], 0
    for spec in specs:
        dirs = found.get(spec.key, [])
        wanted = args.total_timesteps
        if any(
            done and (wanted is None or config.get("total_timesteps") in (None, wanted)) for _, config, done in dirs
        ):
            complete += 1
            continue
        script = PROJECT_ROOT / "algos" / f"{spec.algo}_crit.py"
        argv = [
            "--env-id",
            spec.env_id,
            "--seed",
            str(spec.seed),
            "--exp-name",
            spec.exp_name,
            "--threads",
            str(threads),
        ]
        if args.total_timesteps is not None:
            argv += ["--total-timesteps", str(args.total_timesteps)]
        argv += VARIANT_FLAGS[spec.variant] + list(args.extra)
        resume_argv = ["--threads", str(threads)]
        if args.total_timesteps is not None:
            resume_argv += ["--total-timesteps", str(args.total_timesteps)]
        job = Job(
            spec,
            str(script),
            argv,
            str(runs_dir.resolve()),
            str(log_dir.resolve() / spec.key),
            threads,
            str(PROJECT_ROOT),
            args.ray_copy_back,
            resume_argv=resume_argv,
        )
        unfinished = [p for p, config, done in dirs if not done and has_checkpoint(str(p))]
        if unfinished and can_resume(args, job):
            job.resume_dir = str(unfinished[-1].resolve())
        jobs.append(job)
    return jobs, complete


def has_checkpoint(run_dir: str | None) -> bool:
    return run_dir is not None and any(
        os.path.isfile(os.path.join(run_dir, name)) for name in ("checkpoint.pt", "checkpoint.prev.pt")
    )


def can_resume(args: Args, job: Job) -> bool:
    """Resuming needs the flag, an algorithm with --resume, and the run directory on this
    filesystem (not with --ray-copy-back)."""
    return args.resume and not args.ray_copy_back and supports_resume(job.script)


def run_sweep(args: Args) -> int:
    specs = build_specs(args)
    cores = os.cpu_count() or 1
    for name in ("workers", "threads_per_run", "retries"):
        value = getattr(args, name)
        if value is not None and value < (0 if name == "retries" else 1):
            raise SweepError(f"--{name.replace('_', '-')} must be >= {0 if name == 'retries' else 1}, got {value}")
    threads = args.threads_per_run or max(1, cores // (args.workers or cores))
    workers = args.workers or max(1, cores // threads)
    if args.backend == "local" and workers * threads > cores:
        print(f"sweep: warning: {workers} workers x {threads} threads > {cores} cores", flush=True)
    runs_dir = Path(args.runs_dir)
    log_dir = Path(args.log_dir) if args.log_dir else runs_dir / "sweep_logs"
    jobs, complete = plan(args, specs, runs_dir, log_dir, threads)
    print(
        f"sweep: {len(specs)} runs ({len(args.algos)} algorithms x {len(args.env_ids)} envs x "
        f"{len(args.variants)} variants x {len(specs) // (len(args.algos) * len(args.env_ids) * len(args.variants))} "
        f"seeds), {complete} already complete, {sum(j.resume_dir is not None for j in jobs)} to resume; "
        f"backend {args.backend}, {workers} workers x {threads} threads",
        flush=True,
    )
    if args.dry_run:
        for job in jobs:
            argv = ["--resume", job.resume_dir, *job.resume_argv] if job.resume_dir else job.argv
            print(" ".join(["python", os.path.relpath(job.script, PROJECT_ROOT), *argv]))
        return 0
    if not jobs:
        return 0
    runs_dir.mkdir(parents=True, exist_ok=True)
    log_dir.mkdir(parents=True, exist_ok=True)

    backend = RayBackend(args, workers, threads) if args.backend == "ray" else LocalBackend(workers)
    progress = Progress(len(specs), complete, max(1, backend.capacity))
    failures: dict[RunSpec, tuple[Job, Result]] = {}
    try:
        handles = {backend.submit(job): job for job in jobs}
        progress.update(outstanding=len(handles))
        while handles:
            for handle, result in backend.wait(handles):
                job = handles.pop(handle)
                if result.archive is not None:  # copy-back: unpack the run directory here
                    with tarfile.open(fileobj=io.BytesIO(result.archive), mode="r:gz") as archive:
                        archive.extractall(runs_dir, filter="data")
                if result.logs is not None:
                    for stream, text in result.logs.items():
                        with open(f"{job.log_stem}.{stream}.log", "a") as f:
                            f.write(text)
                finished = (
                    result.returncode == 0
                    and result.run_dir is not None
                    and os.path.isfile(os.path.join(result.run_dir, "done.json"))
                )
                name = os.path.basename(result.run_dir) if result.run_dir else job.spec.key
                if finished:
                    progress.update(f"finished {name}", done=+1, outstanding=-1)
                elif job.attempt <= args.retries:
                    # continue from the failed attempt's checkpoint when there is one (a stopped
                    # or killed run), else start afresh
                    resume_dir = result.run_dir if has_checkpoint(result.run_dir) and can_resume(args, job) else None
                    retry = dataclasses.replace(job, attempt=job.attempt + 1, resume_dir=resume_dir)
                    progress.update(
                        f"failed {name} (exit {result.returncode}), attempt {retry.attempt} "
                        f"of {args.retries + 1} follows; log {job.log_stem}.stderr.log"
                    )
                    handles[backend.submit(retry)] = retry
                else:
                    failures[job.spec] = (job, result)
                    progress.update(
                        f"failed {name} (exit {result.returncode}) after {job.attempt} attempts",
                        failed=+1,
                        outstanding=-1,
                    )
    except KeyboardInterrupt:
        progress.close()
        print("sweep: interrupted; runs in flight were stopped (finished ones are kept and skipped next time)")
        return 130
    finally:
        backend.shutdown()
    progress.close()
    if failures:
        print(f"sweep: {len(failures)} run(s) failed:")
        for spec, (job, result) in failures.items():
            print(f"--- {spec.key} (exit {result.returncode}); full log {job.log_stem}.stderr.log")
            print(result.stderr_tail.rstrip() or "(no stderr)")
        return 1
    print(f"sweep: all {len(specs)} runs complete in {runs_dir}")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra: list[str] = []
    if "--" in argv:  # everything after -- goes to every run unchanged
        extra = argv[argv.index("--") + 1 :]
        argv = argv[: argv.index("--")]
    args = dataclasses.replace(tyro.cli(Args, args=argv), extra=tuple(extra))
    try:
        return run_sweep(args)
    except SweepError as e:
        print(f"sweep: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
