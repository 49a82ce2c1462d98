"""Saving and loading checkpoints (torch + stdlib only); cleancrit/run.py decides when.

A run directory holds ``checkpoint.pt`` (the latest) and ``checkpoint.prev.pt`` (the one
before). ``save_checkpoint`` writes ``checkpoint.pt.tmp``, fsyncs it, moves the old latest to
``checkpoint.prev.pt`` and renames the new file into place, so at every instant at least one
of the two is a complete file; ``load_checkpoint`` falls back to the previous one (with a line
on stderr) when the latest is missing or unreadable. Checkpoints are pickles (``torch.load``
with ``weights_only=False``): load only runs you made.

Every algorithm writes one checkpoint layout (``LAYOUT``; ``cleancrit.run.Run`` writes it):
``algo``, ``args``, ``run_name``, ``global_step``, ``counters`` (the loop's own: update,
next log step, ...), ``models`` and ``optimizers`` (name -> state dict), ``env_state``
(observation/reward normalisation statistics), ``replay`` (a buffer's filled part, or None),
``tensors`` (e.g. SAC's log alpha), ``generators`` (NumPy generator states), ``rng`` (the
global RNGs), ``recent_returns`` and ``wall_time_s``. model.pt holds ``algo``, ``args``,
``global_step``, ``models`` and ``obs_rms``. ``load_checkpoint`` and ``load_model`` also read
the layouts written before it (``upgrade_checkpoint``, ``upgrade_model``), so old runs resume
and evaluate. ``save_checkpoint`` refuses (FloatingPointError naming the entry) a state
holding a non-finite float tensor or array, so a NaN never replaces the last good checkpoint;
save only the filled part of a replay buffer (``np.empty`` slots may hold NaN bit patterns).

On resume: re-create the envs; ``set_env_state`` *before* their first reset (the reset
observation is normalised with the restored statistics); load the networks and optimisers;
``set_rng_state`` last, just before the loop (building nets and envs draws from the RNGs).
"""

from __future__ import annotations

import os
import random
import sys

import numpy as np
import torch

CHECKPOINT, PREVIOUS, MODEL = "checkpoint.pt", "checkpoint.prev.pt", "model.pt"
LAYOUT = 2
"""The version of the checkpoint and model.pt layouts; files without one are the first."""


# --- saving and loading -------------------------------------------------------------------


def non_finite_entry(obj, path: str = "") -> str | None:
    """The path (``models/actor/W``) of the first float tensor or array with a NaN or Inf in
    a nested dict/list/tuple, or None."""
    if isinstance(obj, torch.Tensor):
        return path if obj.is_floating_point() and not torch.isfinite(obj).all() else None
    if isinstance(obj, np.ndarray):
        return path if obj.dtype.kind == "f" and not np.isfinite(obj).all() else None
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, (list, tuple)) else ()
    for key, value in items:
        found = non_finite_entry(value, f"{path}/{key}" if path else str(key))
        if found is not None:
            return found
    return None


def save_checkpoint(run_dir: str, state: dict, writer=None, check_finite: bool = True) -> str:
    """Write ``state`` atomically to ``run_dir/checkpoint.pt`` (the old one becomes
    ``checkpoint.prev.pt``); flush ``writer`` (a SummaryWriter) first. Returns the path."""
    if check_finite and (bad := non_finite_entry(state)) is not None:
        raise FloatingPointError(
            f"not checkpointing a non-finite state ({bad}); the last good checkpoint stays in {run_dir}"
        )
    if writer is not None:
        writer.flush()
    path, prev, tmp = (os.path.join(run_dir, n) for n in (CHECKPOINT, PREVIOUS, CHECKPOINT + ".tmp"))
    with open(tmp, "wb") as f:
        torch.save(state, f, pickle_protocol=4)  # 4: NumPy arrays as raw bytes (2 inflates them ~1.5x)
        f.flush()
        os.fsync(f.fileno())
    if os.path.exists(path):
        os.replace(path, prev)  # from here until the next line only prev exists; load copes
    os.replace(tmp, path)
    try:  # make the renames durable too
        fd = os.open(run_dir, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass
    return path


def load_checkpoint(run_dir: str, algo: str | None = None, map_location="cpu") -> dict:
    """The latest readable checkpoint of ``run_dir``: ``checkpoint.pt``, else
    ``checkpoint.prev.pt`` with a line on stderr (an unreadable ``checkpoint.pt`` is then moved
    to ``checkpoint.pt.unreadable``, so that the next save keeps the good one). ValueError with
    one line when the directory or a readable checkpoint is missing, or when it was written by
    another ``algo``. The returned dict gets ``"path"``, the file it came from."""
    if not os.path.isdir(run_dir):
        raise ValueError(f"no such run directory: {run_dir}")
    problems = []
    for name in (CHECKPOINT, PREVIOUS):
        path = os.path.join(run_dir, name)
        if not os.path.exists(path):
            problems.append(f"{name} missing")
            continue
        try:
            state = torch.load(path, map_location=map_location, weights_only=False)
            if not isinstance(state, dict) or "global_step" not in state:
                raise ValueError("not a checkpoint dict")
        except Exception as e:  # truncated zip, bad pickle, wrong content: try the next one
            why = f"{type(e).__name__}: {(str(e).splitlines() or [''])[0][:100]}"
            if name == CHECKPOINT and os.path.exists(os.path.join(run_dir, PREVIOUS)):
                # set it aside, or the next save would rotate it over the good previous one
                os.replace(path, path + ".unreadable")
                why += f"; moved to {CHECKPOINT}.unreadable"
            problems.append(f"{name} unreadable ({why})")
            continue
        if problems:
            print(
                f"warning: {'; '.join(problems)}; using {path} (step {state['global_step']})",
                file=sys.stderr,
                flush=True,
            )
        if algo is not None and state.get("algo") != algo:
            raise ValueError(f"{path} is a {state.get('algo')!r} checkpoint, not {algo!r}")
        return upgrade_checkpoint(state) | {"path": path}
    raise ValueError(f"no usable checkpoint in {run_dir}: {'; '.join(problems)}")


def load_model(path: str) -> dict:
    """A model.pt, in today's layout, with ``"path"``. ValueError with one line if unreadable."""
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:
        raise ValueError(f"{path} unreadable ({type(e).__name__})") from None
    return upgrade_model(state) | {"path": path}


# --- the layouts before LAYOUT 2 ------------------------------------------------------------
# PPO and VPG kept their one network as "model" (now models["agent"]); PPO kept its optimisers
# as a list [agent, regularizer]; the off-policy scripts kept SAC's log alpha, the warm-up
# generator and every counter at the top level, and their networks at model.pt's top level.

RUN_KEYS = ("algo", "args", "run_name", "global_step", "rng", "recent_returns", "wall_time_s", "env_state", "path")
MODEL_META = ("algo", "args", "global_step", "obs_rms", "path")


def upgrade_checkpoint(state: dict) -> dict:
    """``state`` (a checkpoint of any layout) in today's layout."""
    if state.get("layout") == LAYOUT:
        return state
    old = dict(state)
    models = {"agent": old.pop("model")} if "model" in old else old.pop("models", {})
    optimizers = old.pop("optimizers", {})
    if isinstance(optimizers, list):
        optimizers = dict(zip(("agent", "reg"), optimizers))
    new = {k: old.pop(k) for k in RUN_KEYS if k in old} | {"layout": LAYOUT, "models": models, "optimizers": optimizers}
    new["replay"] = old.pop("replay", None)
    new["tensors"] = {"log_alpha": old.pop("log_alpha")} if "log_alpha" in old else {}
    new["generators"] = {"warmup": old.pop("warmup_rng")} if "warmup_rng" in old else {}
    return new | {"counters": old}  # what is left was the loop's counters


def upgrade_model(state: dict) -> dict:
    """``state`` (a model.pt of any layout) in today's layout."""
    if state.get("layout") == LAYOUT:
        return state
    meta = {k: state[k] for k in MODEL_META if k in state}
    models = {"agent": state["model"]} if "model" in state else {k: v for k, v in state.items() if k not in meta}
    return {"obs_rms": None} | meta | {"layout": LAYOUT, "models": models}


def saved_obs_rms(state: dict) -> dict | None:
    """The observation statistics of a checkpoint or a model.pt (None without normalisation)."""
    return (state.get("env_state") or {}).get("obs_rms", state.get("obs_rms"))


# --- RNG and environment state ------------------------------------------------------------


def rng_state() -> dict:
    """Python ``random``, NumPy's global generator, torch CPU and (when present) CUDA."""
    return {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else None,
    }


def set_rng_state(state: dict) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"].cpu())
    if state.get("cuda") is not None and torch.cuda.is_available():
        for i, s in enumerate(state["cuda"][: torch.cuda.device_count()]):
            torch.cuda.set_rng_state(s.cpu(), i)


def _wrappers(envs):
    e = envs
    while e is not None:
        yield e
        e = getattr(e, "env", None)


def _rms(attr, envs):
    """The first wrapper's own ``attr`` (a RunningMeanStd) down the stack, or None."""
    for w in _wrappers(envs):
        if vars(w).get(attr) is not None:
            return vars(w)[attr]
    return None


def env_state(envs) -> dict:
    """Normalisation statistics in a vector env's wrapper stack: observation
    (cleancrit.envs.NormalizeObservation's ``obs_rms``) and reward (gymnasium
    NormalizeReward's ``return_rms``); None where the wrapper is absent."""
    out = {}
    for key, attr in (("obs_rms", "obs_rms"), ("return_rms", "return_rms")):
        rms = _rms(attr, envs)
        out[key] = (
            None
            if rms is None
            else {
                "mean": np.array(rms.mean, dtype=np.float64),
                "var": np.array(rms.var, dtype=np.float64),
                "count": float(rms.count),
            }
        )
    return out


def set_env_state(envs, state: dict) -> None:
    """Restore ``env_state`` into freshly made envs (call before ``envs.reset``)."""
    for key in ("obs_rms", "return_rms"):
        saved, rms = state.get(key), _rms(key, envs)
        if (saved is None) != (rms is None):
            raise ValueError(
                f"checkpoint {'has' if saved is not None else 'lacks'} {key} "
                f"but the rebuilt envs {'do not' if rms is None else 'do'}"
            )
        if saved is not None:
            rms.mean, rms.var, rms.count = saved["mean"].copy(), saved["var"].copy(), saved["count"]
