"""
Check that a sweep of benchmark cells on a Ray cluster of two nodes loses nothing when a worker process and then
a whole node die in the middle of it.

The script starts a Ray head node (1 CPU) and a second node (1 CPU) on this machine with ``ray start``, runs
tiny cells of ``d4morl_benchmark.py`` (the embedded dataset, a few dozen gradient steps, 1 episode per
preference) with ``run_cells(..., ray_address=<head>)``, and from a second thread

1. kills (SIGKILL) the worker process of the second node while it runs a cell, then
2. kills the second node's raylet while it runs another cell, which takes the node and its workers down.

It then runs the same cells one after the other in this process and checks that the sweep stored every cell
exactly once, that each killed cell was run again (and the attempt that stored it is not a killed one), and that
every cell's results (all but ``metadata``: timings, pids) are identical to the serial run's. Finally it stops
Ray with ``ray stop --force``, which ends every Ray process of this user on this machine (run it where no other Ray
runs), and writes ``--out`` (default ``benchmarks/results/ray_cluster_check.json``); it exits 1 if a check failed.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/ray_cluster_check.py
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import secrets
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import ray

sys.path.insert(0, str(Path(__file__).resolve().parent))

from core import code_version  # noqa: E402
from d4morl_benchmark import METHODS, CellSpec, run_cell, run_cells  # noqa: E402

from sb3_prmorl import load_dataset  # noqa: E402
from sb3_prmorl._io import write_text_atomic  # noqa: E402
from sb3_prmorl.data import MODataset  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


def logged_runner(log: Path) -> Callable[[CellSpec, MODataset], dict[str, dict[str, Any]]]:
    """:func:`run_cell` that appends a start and an end line (cell, pid, Ray node) per attempt to ``log``."""

    def run_logged_cell(spec: CellSpec, dataset: MODataset) -> dict[str, dict[str, Any]]:
        def event(kind: str) -> None:
            line = {
                "event": kind,
                "cell": spec.name,
                "pid": os.getpid(),
                "time": time.time(),
                "node": ray.get_runtime_context().get_node_id(),
            }
            with open(log, "a", encoding="utf-8") as file:  # one short append per line: lines do not interleave
                file.write(json.dumps(line) + "\n")

        event("start")
        results = run_cell(spec, dataset)
        event("end")
        return results

    return run_logged_cell


def read_events(log: Path) -> list[dict[str, Any]]:
    """The attempt log's lines."""
    return [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []


def raylet(node_manager_port: int) -> tuple[int, str]:
    """The pid and Ray node id of the raylet listening on ``node_manager_port``."""
    for proc in Path("/proc").iterdir():
        try:
            args = (proc / "cmdline").read_bytes().decode().split("\0")
        except (OSError, ValueError):
            continue
        if args[0].endswith("/raylet") and f"--node_manager_port={node_manager_port}" in args:
            node_id = next(arg.split("=", 1)[1] for arg in args if arg.startswith("--node_id="))
            return int(proc.name), node_id
    raise RuntimeError(f"no raylet on node manager port {node_manager_port}")


def kill_mid_cell(
    log: Path, node_id: str, raylet_pid: int, done: threading.Event, kills: list[dict[str, Any]], delay: float
) -> None:
    """
    Kill the worker that runs a cell on node ``node_id`` ``delay`` seconds into the cell, then the node's raylet
    ``delay`` seconds into a cell started there after that; each only while that cell still runs.
    """
    targets = [("worker process", None), ("raylet of node 2", raylet_pid)]
    while targets and not done.is_set():
        events = read_events(log)
        ended = {(e["cell"], e["pid"]) for e in events if e["event"] == "end"}
        after = kills[-1]["time"] if kills else 0.0
        running = [
            e
            for e in events
            if e["event"] == "start" and e["node"] == node_id and e["time"] > after
            and (e["cell"], e["pid"]) not in ended and time.time() - e["time"] >= delay
        ]  # fmt: skip
        if running:
            start = running[0]
            what, pid = targets.pop(0)
            pid = start["pid"] if pid is None else pid
            os.kill(pid, signal.SIGKILL)
            now = time.time()
            kills.append({"killed": what, "pid": pid, "while_running": start["cell"], "worker_pid": start["pid"],
                          "time": now, "seconds_into_cell": now - start["time"]})  # fmt: skip
            print(f"killed the {what} (pid {pid}) while it ran {start['cell']}", flush=True)
        time.sleep(0.2)


def tiny_specs(steps: int, seeds: list[int], methods: list[str]) -> list[CellSpec]:
    """One cell per method x seed on the embedded dataset, 1 episode per preference cut at 30 steps, 1 thread."""
    specs = []
    for method in methods:
        _, model_class, policy = METHODS[method]
        for seed in seeds:
            specs.append(
                CellSpec(
                    name=f"embedded_{method}_steps{steps}_s{seed}",
                    dataset="embedded",
                    method=method,
                    model_class=model_class,
                    policy=policy,
                    model_kwargs={},
                    env_id="MO-HalfCheetah-v2",
                    steps=steps,
                    seed=seed,
                    n_episodes=1,
                    max_steps=30,
                    torch_threads=1,
                    metadata={"benchmark": "ray_cluster_check"},
                )
            )
    return specs


def results_without_metadata(spec: CellSpec, out: Path) -> dict[str, dict[str, Any]]:
    """A stored cell's JSON per variant, less ``metadata`` (timings, pids, machine)."""
    stored = {variant: json.loads(spec.result_path(out, variant).read_text()) for variant in spec.variants}
    return {variant: {k: v for k, v in result.items() if k != "metadata"} for variant, result in stored.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--port", type=int, default=6390, help="the head's GCS port (default 6390)")
    parser.add_argument("--node-manager-port", type=int, default=6391, help="node 2's raylet port (default 6391)")
    parser.add_argument("--steps", type=int, default=60, help="gradient steps per cell (default 60)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--methods", nargs="+", choices=list(METHODS), default=["bcp", "morvs", "mse"])
    parser.add_argument("--kill-delay", type=float, default=2.0, help="seconds into a cell to kill (default 2)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/ray_cluster_check.json"))
    args = parser.parse_args()

    work = Path(tempfile.mkdtemp(prefix="prmorl_ray_", dir="/tmp"))
    token = work / "token"
    token.write_text(secrets.token_hex(32))
    # The cluster's processes and this driver share one token, kept in the work folder instead of ~/.ray.
    os.environ.update(
        RAY_AUTH_TOKEN_PATH=str(token),
        RAY_USAGE_STATS_ENABLED="0",
        OMP_NUM_THREADS="1",
        PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
    )
    ray_cli = str(Path(sys.executable).parent / "ray")
    head = f"127.0.0.1:{args.port}"
    # Both nodes reserve 1 CPU: the cells' torch threads (1) make them run one cell each at a time.
    commands = [
        [ray_cli, "start", "--head", "--port", str(args.port), "--num-cpus", "1", "--include-dashboard=false",
         "--temp-dir", str(work / "ray"), "--disable-usage-stats"],
        [ray_cli, "start", "--address", head, "--num-cpus", "1", "--node-manager-port", str(args.node_manager_port),
         "--disable-usage-stats"],
    ]  # fmt: skip
    specs = tiny_specs(args.steps, args.seeds, args.methods)
    dataset = {"embedded": load_dataset("embedded")}
    log = work / "attempts.jsonl"
    kills: list[dict[str, Any]] = []
    stores: list[str] = []
    report: dict[str, Any] = {
        "command": shlex.join(["python", *sys.argv]),
        "cluster_commands": [shlex.join(["ray", *command[1:]]) for command in commands],
        "cells": [spec.name for spec in specs],
    }
    try:
        for command in commands:
            subprocess.run(command, check=True, capture_output=True, text=True)
        raylet_pid, node_id = raylet(args.node_manager_port)
        done = threading.Event()
        killer = threading.Thread(target=kill_mid_cell, args=(log, node_id, raylet_pid, done, kills, args.kill_delay))
        killer.start()
        started = time.perf_counter()
        try:
            run_cells(specs, dataset, work / "cluster", lambda: stores.append("stored"), head, logged_runner(log))
        finally:
            done.set()
            killer.join()
        report["cluster_seconds"] = time.perf_counter() - started
    finally:
        stop = subprocess.run([ray_cli, "stop", "--force"], capture_output=True, text=True)
        report["ray_stop"] = stop.stdout.strip().splitlines()[-1:] + stop.stderr.strip().splitlines()[-1:]

    started = time.perf_counter()
    run_cells(specs, dataset, work / "serial", lambda: None)
    report["serial_seconds"] = time.perf_counter() - started

    events = read_events(log)
    killed_pids = {kill["worker_pid"] for kill in kills}
    cells = {}
    for spec in specs:
        starts = [e for e in events if e["event"] == "start" and e["cell"] == spec.name]
        stored = json.loads(spec.result_path(work / "cluster", spec.variants[-1]).read_text())
        cluster = results_without_metadata(spec, work / "cluster")
        serial = results_without_metadata(spec, work / "serial")
        cells[spec.name] = {
            "attempts": [{"pid": e["pid"], "node": "node 2" if e["node"] == node_id else "head"} for e in starts],
            "stored_by_pid": stored["metadata"]["machine"]["pid"],
            "stored_by_a_killed_worker": stored["metadata"]["machine"]["pid"] in killed_pids,
            "files": [path.name for path in spec.stored_files(work / "cluster")],
            "identical_to_serial": cluster == serial,
            **{key: cluster[spec.variants[-1]][key] for key in ("hypervolume", "sparsity", "expected_utility")},
        }
    rerun = all(
        len(cells[kill["while_running"]]["attempts"]) > 1
        and not cells[kill["while_running"]]["stored_by_a_killed_worker"]
        for kill in kills
    )
    leftovers = sorted(p.name for p in (work / "cluster" / "cells").iterdir() if p.name.startswith("."))
    report.update(
        kills=kills,
        retries=sum(len(cell["attempts"]) - 1 for cell in cells.values()),
        every_killed_cell_run_again=rerun,
        stores=len(stores),
        temporary_files_left=leftovers,
        every_cell_stored_once=len(stores) == len(specs) and all(spec.is_done(work / "cluster") for spec in specs),
        all_identical_to_serial=all(cell["identical_to_serial"] for cell in cells.values()),
        results=cells,
        machine={"node": platform.node(), "cpus": os.cpu_count(), "load_average_end": list(os.getloadavg())},
        ray=ray.__version__,
        code=code_version(),
        finished_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    )
    write_text_atomic(args.out, json.dumps(report, indent=1))
    keys = ("kills", "retries", "stores", "every_cell_stored_once", "every_killed_cell_run_again",
            "all_identical_to_serial")  # fmt: skip
    print(json.dumps({key: report[key] for key in keys}, indent=1))
    shutil.rmtree(work)
    ok = report["every_cell_stored_once"] and report["all_identical_to_serial"] and len(kills) == 2 and rerun
    ok = ok and not leftovers
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
