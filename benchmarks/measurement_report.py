"""
The reports of the experiments whose results are single JSON files (speed, evaluation speed, time to B, memory,
ONNX latency, the checks against PGMORL and mo-gymnasium): one table per experiment folder, written to
``benchmarks/results/<experiment>/report.md`` from the stored files alone, so the documentation's tables cannot
drift from them (``docs/benchmarks/speed.md`` and ``held_out.md`` include these files).

Usage::

    python benchmarks/measurement_report.py            # every experiment below
    python benchmarks/measurement_report.py speed      # one of them
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
from collections.abc import Callable
from typing import Any

from core import RESULTS

from sb3_prmorl._io import write_text_atomic


def results(experiment: str) -> list[tuple[str, dict[str, Any]]]:
    """The experiment's stored files, by name, each read as JSON."""
    folder = RESULTS / experiment
    return [(path.name, json.loads(path.read_text(encoding="utf-8"))) for path in sorted(folder.glob("*.json"))]


def measured_on(record: dict[str, Any]) -> str:
    """The day a result was measured (its own UTC time), else the day of the commit that stored it."""
    if record.get("started_utc"):
        return record["started_utc"][:10]
    commit = record["code"]["commit"]
    day = subprocess.run(
        ["git", "-C", str(RESULTS), "show", "-s", "--format=%cs", commit], capture_output=True, text=True, timeout=30
    ).stdout.strip()
    return f"{day} (stored)" if day else "-"


def cpu(record: dict[str, Any]) -> str:
    """The CPU a result ran on, as far as it was recorded."""
    machine = record.get("machine", {})
    return machine.get("cpu_model") or machine.get("processor") or "-"


def precision(bf16: bool | None) -> str:
    """The training or acting precision a result records."""
    return "-" if bf16 is None else "bfloat16" if bf16 else "float32"


def table(header: list[str], rows: list[list[Any]]) -> list[str]:
    """A markdown table."""
    return [
        "| " + " | ".join(header) + " |",
        "|" + " --- |" * len(header),
        *("| " + " | ".join(str(cell) for cell in row) + " |" for row in rows),
        "",
    ]


def policy_name(row: dict[str, Any]) -> str:
    """The policy of a ``speed.py`` row, with the Flow policy's Euler steps and residual actor where the row records
    them."""
    details = [f"{row['n_flow_steps']} Euler steps"] if "n_flow_steps" in row else []
    details += ["residual actor"] if row.get("residual") else []
    return f"{row['policy']} ({', '.join(details)})" if details else row["policy"]


def speed_report() -> list[str]:
    """Gradient steps per second (``speed.py``), against the CPU's matrix-multiply floor."""
    rows = []
    for name, record in results("speed"):
        for row in record["results"]:
            delay = row.get("policy_delay", record.get("policy_delay", "-"))
            rows.append([
                name, measured_on(record), cpu(record), record["machine"].get("torch_threads", "-"),
                precision(record.get("bf16")), "yes" if record.get("compile_update") else "no", policy_name(row),
                row["size"], delay, f"{row['steps_per_second']:.1f}", f"{row['gflop_per_step']:.2f}",
                f"{row['efficiency']:.2f}", f"{row['matmul_share']:.2f}" if "matmul_share" in row else "-",
            ])  # fmt: skip
    header = ["file", "measured", "CPU", "threads", "precision", "compiled", "policy", "sizes", "policy_delay",
              "steps/s", "GFLOP/step", "of the floor", "matmul share"]  # fmt: skip
    return [
        "# Training speed",
        "",
        "Made by `python benchmarks/measurement_report.py speed` from the files of `benchmarks/speed.py` here. "
        "Batch 256; steps/s the median of the repeats; 'of the floor': the rate against the CPU's measured "
        "matrix-multiply rate at the step's FLOPs; matmul share (with `--profile`): the part of a step spent in "
        "matrix multiplies.",
        "",
        *table(header, rows),
    ]


def eval_speed_report() -> list[str]:
    """Environment steps per second of the batched 101 x 5 evaluation against one preference at a time."""
    rows = []
    for name, record in results("eval_speed"):
        rates, seconds = record["env_steps_per_second_median"], statistics.median(record["seconds"]["batched"])
        rows.append([
            name, measured_on(record), record.get("policy") or "linear (no network)", precision(record.get("bf16")),
            record.get("torch_threads", "-"), record["max_steps"], f"{seconds:.2f}",
            f"{rates['batched']:,.0f}", f"{rates['one_preference_at_a_time']:,.0f}", f"{record['speedup_median']:.2f}",
        ])  # fmt: skip
    header = ["file", "measured", "policy", "precision", "threads", "max steps", "batched s", "batched env steps/s",
              "one preference at a time", "speed-up"]  # fmt: skip
    return [
        "# Evaluation speed",
        "",
        "Made by `python benchmarks/measurement_report.py eval_speed` from the files of `benchmarks/eval_speed.py` "
        "here. MO-HalfCheetah-v2, 101 preferences x 5 episodes of up to 'max steps' steps; medians over the repeats.",
        "",
        *table(header, rows),
    ]


def deployment_speed_report() -> list[str]:
    """The 101 x 5 evaluation and the 101-preference adaptation per regulariser in one run (deployment_speed.py)."""
    lines = [
        "# Deployment speed per regulariser",
        "",
        "Made by `python benchmarks/measurement_report.py deployment_speed` from the files of "
        "`benchmarks/deployment_speed.py` here. Untrained networks of SPEC's sizes on MO-HalfCheetah-v2, episodes "
        "cut at 'max steps' (both costs grow with it); the Flow column's ratio is the policy's seconds over Flow's, "
        "in the same run. Load: the load average after the run (other jobs on the same cores slow every row alike).",
        "",
    ]
    for name, record in results("deployment_speed"):
        flow = record["variants"].get("FlowPolicy")
        rows = []
        for variant, row in record["variants"].items():
            rows.append([
                variant, f"{row['evaluation_seconds']:.1f}",
                f"{row['evaluation_seconds'] / flow['evaluation_seconds']:.1f}" if flow else "-",
                f"{row['adaptation_seconds']:.1f}",
                f"{row['adaptation_seconds'] / flow['adaptation_seconds']:.1f}" if flow else "-",
            ])  # fmt: skip
        lines += [
            f"## {name}",
            "",
            f"Measured {measured_on(record)} on {cpu(record)}, {record['torch_threads']} thread(s), max steps "
            f"{record['max_steps']}, load {record['load_average_after'][0]:.1f}.",
            "",
            *table(["policy", "evaluation s", "/ Flow", "adaptation s", "/ Flow"], rows),
        ]
    return lines


def time_to_b_report() -> list[str]:
    """Wall-clock from construction to an adapted front with Hv >= B (``time_to_b.py``), per seed."""
    rows = []
    for name, record in results("time_to_b"):
        seconds = [run["seconds_to_b"] for run in record["runs"]]
        median = record["median_seconds_to_b"]
        rows.append([
            name, measured_on({**record, **record["runs"][0]}), record["policy"], precision(record.get("bf16")),
            record.get("threads", "-"), record["every"], "yes" if record.get("compile_update") else "no",
            record.get("learning_rate", "default"),
            ", ".join("not reached" if s is None else f"{s:,.0f}" for s in seconds),
            "-" if median is None else f"{median:,.0f}",
        ])  # fmt: skip
    header = ["file", "measured", "policy", "precision", "threads", "check every", "compiled", "learning rate",
              "seconds to B per seed", "median s"]  # fmt: skip
    return [
        "# Time to B",
        "",
        "Made by `python benchmarks/measurement_report.py time_to_b` from the files of `benchmarks/time_to_b.py` "
        "here. HalfCheetah amateur; every check (adapting w_bc and evaluating the front) counts; a seed that does "
        "not reach B counts as the slowest in the median.",
        "",
        *table(header, rows),
    ]


def memory_report() -> list[str]:
    """Peak resident memory of training on one million transitions (``memory.py``)."""
    rows = [
        [name, measured_on(record), record["policy"], f"{record['transitions']:,}", f"{record['peak_rss_mb']:,.0f}"]
        for name, record in results("memory")
    ]
    return [
        "# Memory",
        "",
        "Made by `python benchmarks/measurement_report.py memory` from the files of `benchmarks/memory.py` here.",
        "",
        *table(["file", "measured", "policy", "transitions", "peak RSS MB"], rows),
    ]


def onnx_latency_report() -> list[str]:
    """The exported graph in onnxruntime against ``predict`` (``onnx_latency.py``), one state and 505."""
    rows = []
    for _, record in results("onnx_latency"):
        for row in record["results"]:
            median, difference = row["median_ms"], row.get("max_abs_difference_to_torch_float32")
            rows.append([
                row["policy"], row["batch"], f"{median['torch_float32']:.3g}", f"{median['torch_default']:.3g}",
                f"{median['onnxruntime']:.3g}", f"{difference:.1e}" if difference is not None else "-",
            ])  # fmt: skip
    header = ["policy", "states", "predict float32 ms", "predict default precision ms", "onnxruntime ms",
              "largest difference"]  # fmt: skip
    return [
        "# ONNX latency",
        "",
        "Made by `python benchmarks/measurement_report.py onnx_latency` from `onnx_latency.json` "
        "(`benchmarks/onnx_latency.py`): median milliseconds per call at one thread, and the largest absolute "
        "difference of the graph's actions from `predict` in float32 (the Diffusion policy's, which samples, is "
        "compared given the same noise in the tests instead).",
        "",
        *table(header, rows),
    ]


def reference_checks_report() -> list[str]:
    """Our environments against PGMORL's stored returns and against mo-gymnasium's."""
    pgmorl = dict(results("reference_checks"))["check_envs_vs_pgmorl.json"]["results"]
    rows = [
        [row["env_id"], row.get("n_policies", "-"), "on" if row["solver_warmstart"] else "off",
         " / ".join(f"{100 * e:.2f} %" for e in row["mean_vector_relative_error"]),
         " / ".join(f"{100 * e:.2f} %" for e in row["per_policy_relative_error_median"])]
        for row in pgmorl
        if "skipped" not in row
    ]  # fmt: skip
    gym = dict(results("reference_checks"))["check_envs_vs_mo_gymnasium.json"]
    return [
        "# Checks against the references",
        "",
        "Made by `python benchmarks/measurement_report.py reference_checks` from the files here.",
        "",
        "## Our environments against PGMORL's `objs.txt`",
        "",
        "Each PGMORL policy rolled out once, deterministically, for 500 steps (`benchmarks/check_envs_vs_pgmorl.py`); "
        "the relative error of the mean return vector and the median per-policy error, per objective.",
        "",
        *table(["env", "policies", "solver warm start", "mean-vector error", "median per-policy error"], rows),
        "## Our environments against mo-gymnasium",
        "",
        f"`{gym['env']}` against {gym['reference']} (`benchmarks/check_envs_vs_mo_gymnasium.py`): "
        f"{gym['episodes']} episodes, {gym['steps']:,} steps, {gym['terminations']} terminations of which "
        f"{gym['mismatched_terminations']} differ; largest reward difference {gym['max_abs_reward_difference']:.1e}, "
        f"largest observation difference {gym['max_abs_observation_difference']:.1e}.",
        "",
    ]


#: Each experiment folder and the function that writes its report.
REPORTS: dict[str, Callable[[], list[str]]] = {
    "speed": speed_report,
    "eval_speed": eval_speed_report,
    "deployment_speed": deployment_speed_report,
    "time_to_b": time_to_b_report,
    "memory": memory_report,
    "onnx_latency": onnx_latency_report,
    "reference_checks": reference_checks_report,
}


def report_text(experiment: str) -> str:
    """The report of one experiment, as ``report.md`` holds it."""
    return "\n".join(REPORTS[experiment]()).rstrip("\n") + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("experiments", nargs="*", help=f"any of {', '.join(REPORTS)} (default: all)")
    experiments = parser.parse_args().experiments or list(REPORTS)
    if unknown := sorted(set(experiments) - set(REPORTS)):
        parser.error(f"no report for {', '.join(unknown)}")
    for experiment in experiments:
        path = RESULTS / experiment / "report.md"
        write_text_atomic(path, report_text(experiment))
        print(path)


if __name__ == "__main__":
    main()
