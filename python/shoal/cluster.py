"""Sweeps split into shards, run on Slurm through submitit (``pip install submitit``) or as
local processes.

Shard ``I`` of ``N`` runs the grid points ``k`` with ``k % N == I`` and writes
``part-I.csv`` and ``part-I.json`` into the output folder, exactly as
``shoal sweep FILE --shard I/N --out DIR``; the merge writes ``sweep.csv`` and the heatmap,
byte for byte those of one unsharded sweep, as ``shoal sweep merge DIR`` does.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Mapping

from . import Scenario, _param_spec, _scenario, _shoal


def run_shard(
    scenario: Scenario,
    out_dir: str | os.PathLike[str],
    index: int,
    shards: int,
    params: Mapping[str, Any] | None = None,
    metric: str | None = None,
    threads: int | None = None,
) -> str:
    """Run one shard; returns the path of its ``part-I.csv``. Threads default to
    ``SLURM_CPUS_PER_TASK`` where Slurm sets it."""
    if threads is None and os.environ.get("SLURM_CPUS_PER_TASK"):
        threads = int(os.environ["SLURM_CPUS_PER_TASK"])
    specs = [_param_spec(k, v) for k, v in (params or {}).items()]
    return _shoal.sweep_shard(
        scenario.path, scenario.to_toml(), specs, metric, index, shards, os.fspath(out_dir), threads
    )


def merge(out_dir: str | os.PathLike[str], figures: bool = True) -> int:
    """Merge the shards in ``out_dir``; returns the number of points. Raises
    ``shoal.SweepError`` naming any shard that is missing or unfinished."""
    return _shoal.sweep_merge(os.fspath(out_dir), figures)


def sweep_local(
    scenario: Scenario | str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    shards: int,
    params: Mapping[str, Any] | None = None,
    metric: str | None = None,
) -> int:
    """Run the shards as local processes (one thread each), then merge."""
    sc = _scenario(scenario)
    with ProcessPoolExecutor(max_workers=min(shards, os.cpu_count() or 1)) as ex:
        futs = [ex.submit(run_shard, sc, out_dir, i, shards, params, metric, 1) for i in range(shards)]
        for f in futs:
            f.result()
    return merge(out_dir)


def sweep_slurm(
    scenario: Scenario | str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    shards: int,
    params: Mapping[str, Any] | None = None,
    metric: str | None = None,
    folder: str | os.PathLike[str] = "slurm-logs",
    cpus_per_task: int = 1,
    wait: bool = True,
    **slurm: Any,
):
    """Submit the sweep to Slurm through submitit: a job array of ``shards`` tasks, then the
    merge as a job that depends on all of them (afterok). Extra keywords go to
    ``submitit.AutoExecutor.update_parameters`` (``slurm_partition=...``, ``timeout_min=...``).
    With ``wait``, blocks until the merge has finished and returns the number of points;
    otherwise returns ``(array jobs, merge job)``. If a shard fails, Slurm cancels the merge
    (``--kill-on-invalid-dep``) and ``result()`` raises; ``merge(out_dir)`` then names the
    missing shards."""
    try:
        import submitit
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("shoal.cluster.sweep_slurm needs submitit: pip install submitit") from e
    sc = _scenario(scenario)
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    ex = submitit.AutoExecutor(folder=os.fspath(folder), cluster="slurm")
    ex.update_parameters(slurm_array_parallelism=shards, cpus_per_task=cpus_per_task, **slurm)
    ex.update_parameters(name="shoal-sweep")
    jobs = ex.map_array(
        run_shard,
        [sc] * shards,
        [os.fspath(out)] * shards,
        list(range(shards)),
        [shards] * shards,
        [dict(params or {})] * shards,
        [metric] * shards,
        [cpus_per_task] * shards,
    )
    array_id = jobs[0].job_id.split("_")[0]
    mex = submitit.AutoExecutor(folder=os.fspath(folder), cluster="slurm")
    mex.update_parameters(cpus_per_task=1, name="shoal-merge", slurm_additional_parameters={"dependency": f"afterok:{array_id}", "kill-on-invalid-dep": "yes"}, **slurm)
    mjob = mex.submit(merge, os.fspath(out))
    if not wait:
        return jobs, mjob
    return mjob.result()
