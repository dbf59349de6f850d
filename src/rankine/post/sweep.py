"""Parameter sweeps on Dask: ``rankine sweep SCENE --vary KEY=V1,V2 ... -o DIR``.

Every combination of the ``--vary`` values is its own run directory DIR/runs/<key>=<value>_...,
made by ``rankine run`` in a subprocess on a Dask worker (a crash of one variant cannot take a
worker or the others down; a variant that fails is reported with its exit code and last message).
Without ``--scheduler`` a LocalCluster starts with one single-threaded worker per core (each run
gets ``--threads 1``); with ``--scheduler tcp://host:8786`` the runs go to an existing Dask
cluster, whose workers need rankine installed and DIR on a shared file system. While the runs go
on, the driver prints each run's simulated time from its stats.csv; at the end it writes
DIR/sweep.csv (one row per variant: directory, values, status, exit code, wall seconds, message)
and calls ``rankine compare`` on the successful runs into DIR/compare/.
"""
from __future__ import annotations

import csv
import itertools
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..io.output import atomic
from ..scene.load import load_scene


class SweepError(ValueError):
    pass


@dataclass
class Variant:
    values: dict[str, object]
    out: Path

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.values.items())


def parse_vary(items: list[str]) -> dict[str, list[str]]:
    """--vary KEY=V1,V2,... (a value that is a JSON list keeps its commas: KEY=[0,1,0];[1,0,0])."""
    out: dict[str, list[str]] = {}
    for item in items:
        key, eq, rest = item.partition("=")
        if not eq or not key.strip() or not rest.strip():
            raise SweepError(f"--vary {item!r}: expected KEY=V1,V2,... "
                             "e.g. 'Materials.0.Wang et al. 2020.beta=0.2,0.4'")
        values = rest.split(";") if ";" in rest else _split_top(rest)
        if key in out:
            raise SweepError(f"--vary {key}: given twice")
        out[key.strip()] = [v.strip() for v in values if v.strip()]
    if not out:
        raise SweepError("sweep needs at least one --vary KEY=V1,V2,...")
    return out


def _split_top(text: str) -> list[str]:
    """Split at commas outside brackets and quotes."""
    parts, depth, cur, quote = [], 0, "", False
    for ch in text:
        if ch == '"':
            quote = not quote
        if not quote and ch in "[{":
            depth += 1
        if not quote and ch in "]}":
            depth -= 1
        if ch == "," and depth == 0 and not quote:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return parts


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", text).strip("-")[:60]


def variants(vary: dict[str, list[str]], dest: Path) -> list[Variant]:
    keys = list(vary)
    out = []
    for combo in itertools.product(*(vary[k] for k in keys)):
        values = dict(zip(keys, combo))
        name = "_".join(f"{_slug(k.split('.')[-1])}={_slug(v)}" for k, v in values.items())
        out.append(Variant(values, dest / "runs" / name))
    names = [v.out.name for v in out]
    if len(set(names)) < len(names):                   # same last key segment twice: number them
        out = [Variant(v.values, dest / "runs" / f"{i:03d}_{v.out.name}") for i, v in enumerate(out)]
    return out


def run_variant(scene: str, out: str, sets: list[str], end: list[str], threads: int) -> tuple[int, float, str]:
    """What a Dask worker does: ``rankine run`` in a subprocess; (exit code, wall s, last message)."""
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "rankine.cli", "run", scene, "-o", out, "--quiet", "--force",
           "--threads", str(threads), *end]
    for s in sets:
        cmd += ["--set", s]
    p = subprocess.run(cmd, capture_output=True, text=True)
    lines = [ln for ln in (p.stdout + p.stderr).splitlines() if ln.startswith("rankine:")]
    return p.returncode, time.perf_counter() - t0, lines[-1] if lines else (p.stderr.strip().splitlines() or [""])[-1]


def _progress_of(v: Variant) -> str:
    path = v.out / "stats.csv"
    try:
        with open(path, "rb") as f:
            f.seek(max(0, path.stat().st_size - 4096))
            last = f.read().decode(errors="replace").splitlines()[-1]
        return f"t = {float(last.split(',')[1]):.3f} s"
    except (OSError, IndexError, ValueError):
        return "starting"


def sweep(scene: str, vary: list[str], dest, sets=(), until=None, steps=None, scheduler: str | None = None,
          workers: int | None = None, compare_runs: bool = True, stream=None, poll: float = 5.0,
          progress=None, quiet: bool = False):
    """Run every combination on Dask; returns (variants, results {out: (rc, wall, message)}).
    ``progress(total)`` makes a tqdm-like bar (update, set_postfix_str, write, close) advanced once per
    finished run; without one, a line per finished run and a "running:" line every ``poll`` s go to
    ``stream``. ``quiet`` prints only failed runs."""
    from ..extras import require

    distributed = require("dask.distributed", "sweep")
    Client, LocalCluster, as_completed = distributed.Client, distributed.LocalCluster, distributed.as_completed

    dest = Path(dest).resolve()
    table = variants(parse_vary(list(vary)), dest)
    for v in table:             # a typo in a key or value fails here, before any run starts
        load_scene(scene, [*sets, *(f"{k}={x}" for k, x in v.values.items())])
    dest.mkdir(parents=True, exist_ok=True)
    end = ((["--until", str(until)] if until is not None else [])
           + (["--steps", str(steps)] if steps is not None else []))
    scene_arg = str(Path(scene).resolve()) if Path(scene).exists() else scene
    cluster = None
    if scheduler:
        client = Client(scheduler)
        threads = 1
    else:
        n = workers or max(1, min(os.cpu_count() or 1, len(table)))
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0")
        client = Client(cluster)
        threads = max(1, (os.cpu_count() or 1) // n)
    stream = sys.stderr if stream is None else stream
    bar = progress(len(table)) if progress is not None and not quiet else None

    def say(line: str, always: bool = False):
        if quiet and not always:
            return
        if bar is not None:
            bar.write(line, file=stream)
        else:
            print(line, file=stream)

    say(f"rankine sweep: {len(table)} runs on {len(client.scheduler_info()['workers'])} Dask workers "
        f"({scheduler or 'local cluster'}) into {dest / 'runs'}")
    results: dict[Path, tuple[int, float, str]] = {}
    try:
        futures = {client.submit(run_variant, scene_arg, str(v.out),
                                 [*sets, *(f"{k}={x}" for k, x in v.values.items())], end, threads,
                                 pure=False): v for v in table}
        pending = set(futures)
        done_iter = as_completed(futures, with_results=False)
        last_report = time.monotonic()
        while pending:
            try:
                fut = next(done_iter) if _ready(pending) else None
            except StopIteration:
                break
            if fut is not None:
                v = futures[fut]
                pending.discard(fut)
                try:
                    rc, wall, msg = fut.result()
                except Exception as exc:          # the worker died or could not start the process
                    rc, wall, msg = -1, 0.0, f"{type(exc).__name__}: {exc}"
                results[v.out] = (rc, wall, msg)
                state = "finished" if rc == 0 else f"FAILED (exit {rc})"
                say(f"[{len(results)}/{len(table)}] {v.label}: {state} in {wall:.1f} s; {msg}", always=rc != 0)
                if bar is not None:
                    bar.update(1)
            elif time.monotonic() - last_report >= poll:
                last_report = time.monotonic()
                running = ", ".join(f"{futures[f].label}: {_progress_of(futures[f])}" for f in pending)
                if bar is not None:
                    bar.set_postfix_str(running, refresh=True)
                else:
                    say(f"  running: {running}")
            else:
                time.sleep(0.2)
    finally:
        if bar is not None:
            bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    _write_table(dest / "sweep.csv", table, results)
    ok = [v.out for v in table if results.get(v.out, (1,))[0] == 0]
    if compare_runs and ok:
        from .compare import compare
        compare(ok, dest / "compare")
        say(f"rankine sweep: comparison of {len(ok)} runs in {dest / 'compare'}")
    return table, results


def _ready(pending) -> bool:
    return any(f.done() for f in pending)


def _write_table(path: Path, table: list[Variant], results) -> None:
    keys = list(table[0].values) if table else []
    with atomic(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["run", *keys, "status", "exit_code", "wall_s", "message"])
        for v in table:
            rc, wall, msg = results.get(v.out, (None, 0.0, "not run"))
            w.writerow([v.out, *(v.values[k] for k in keys), "ok" if rc == 0 else "failed", rc, f"{wall:.1f}", msg])
