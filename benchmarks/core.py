"""
The benchmark core: what the experiments in ``benchmarks/`` share, so that each experiment is a thin definition.

- :func:`provenance` stamps a result with its command, commit, clean or dirty tree, machine, load and UTC time
  (every JSON under :data:`RESULTS` carries it, :func:`stamped_commits` reads it);
  :func:`require_clean_tree` refuses to measure an uncommitted library.
- :class:`CellStore` keeps one JSON file per cell, written atomically (resumable: a cell is read back and
  continued), or exclusively (:meth:`CellStore.create`, for writers that may race).
- :data:`METHODS` is the method registry: PRMORL's regularisers and their variants, and the baselines.
- :data:`DATASETS` is the dataset registry: the regenerated D4MORL-style sets, their preference-gap variants
  (:func:`sb3_prmorl.data.preference_gap_variant`) and the MOSB-style single-preference sets
  (:func:`sb3_prmorl.data.mosb.collect_mosb_datasets`), each with its env, Hv unit and the paper's values.
- :func:`run_cells` runs cells in this process or as Ray tasks on a cluster (``--ray``), storing only here.
- :func:`add_thread_option` is the one ``--threads`` option, and :class:`Timer` the one timer.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch as th

import sb3_prmorl
from sb3_prmorl import PRMORL, paper_settings
from sb3_prmorl._io import write_text_atomic, write_text_exclusive
from sb3_prmorl.baselines import BCP, MOCQL, MORvS
from sb3_prmorl.data import MODataset, collect_d4morl, load_d4rl, load_dataset, preference_gap_variant, save_dataset
from sb3_prmorl.data.mosb import rollout_mosb
from sb3_prmorl.data.preference_gaps import PREFERENCE_GAP_VARIANTS
from sb3_prmorl.evaluation import ParetoFrontResult
from sb3_prmorl.paper import MOSB_BC_SCALE
from sb3_prmorl.precision import bf16_is_fast
from sb3_prmorl.preferences import evaluation_preferences
from sb3_prmorl.version import __version__

# --- provenance -----------------------------------------------------------------------------------------------

#: Where the experiments keep their results: one folder per experiment (``benchmarks/results/README.md`` lists them).
RESULTS = Path(__file__).resolve().parent / "results"


def code_version() -> dict[str, Any]:
    """
    The git commit of the library that runs (the checkout ``sb3_prmorl`` is imported from, which need not be the
    working directory: a benchmark run from a worktree through ``PYTHONPATH``) and whether its ``sb3_prmorl/`` had
    uncommitted changes.
    """
    checkout = Path(sb3_prmorl.__file__).resolve().parent.parent

    def git(*command: str) -> str:
        try:
            return subprocess.run(
                ["git", "-C", str(checkout), *command], capture_output=True, text=True, timeout=30
            ).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""

    return {"commit": git("rev-parse", "HEAD"), "library_changes": git("status", "--porcelain", "sb3_prmorl")}


def cpu_model() -> str:
    """The CPU's model name (Linux's ``/proc/cpuinfo``), else what ``platform`` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info() -> dict[str, Any]:
    """
    The machine a result was measured on, with the precision PRMORL's default ``use_bf16=None`` trains in there
    (``bf16``): bfloat16 only where the CPU has AMX or AVX512-BF16, so one seed's result differs between machines.
    """
    return {
        "node": platform.node(),
        "processor": platform.processor() or platform.machine(),
        "cpu_model": cpu_model(),
        "bf16": bf16_is_fast("cpu"),
        "cpus": os.cpu_count(),
        "pid": os.getpid(),
        "torch_threads": th.get_num_threads(),
        "python": platform.python_version(),
        "torch": th.__version__,
        "sb3_prmorl": __version__,
    }


def provenance() -> dict[str, Any]:
    """Where a result comes from: the command, the code (commit, dirty files), the machine, its load, the time."""
    return {
        "command": shlex.join(["python", *sys.argv]),
        "code": code_version(),
        "machine": machine_info(),
        "load_average": os.getloadavg()[0],
        "started_utc": utc_now(),
    }


def retroactive_provenance(path: Path) -> dict[str, Any]:
    """
    The stamp of a result stored before results carried one: the last commit that added or changed the file's
    content (``git log``, followed through renames), marked ``"stamped_from": "git log"`` because it is the commit
    that stored the result, which need not be the code that measured it.

    :raises ValueError: where git knows no commit that stored ``path``
    """
    stored = subprocess.run(
        ["git", "log", "--follow", "--diff-filter=AM", "--format=%H", "-1", "--", path.name],
        cwd=path.parent, capture_output=True, text=True, timeout=60,
    ).stdout.strip()  # fmt: skip
    if not stored:
        raise ValueError(f"{path}: no commit stored it (is it committed?)")
    return {"code": {"commit": stored, "library_changes": None, "stamped_from": "git log"}}


def stamped_commits(record: Any) -> list[str]:
    """
    The commits that a stored result's stamps name: its own (:func:`provenance` at the top level), else those of
    each of its runs where a file gathers runs stamped one by one (``time_to_b.py``); empty where it carries none.
    """
    if isinstance(record, dict):
        if isinstance(record.get("code"), dict) and record["code"].get("commit"):
            return [record["code"]["commit"]]
        runs = record.get("runs")
        if isinstance(runs, list) and runs and all(stamped_commits(run) for run in runs):
            return [commit for run in runs for commit in stamped_commits(run)]
    return []


def utc_now() -> str:
    """The time in UTC, as every result writes it."""
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def require_clean_tree(allow_dirty: bool) -> None:
    """Stop unless ``sb3_prmorl/`` is committed (a result of an uncommitted tree cannot be reproduced)."""
    if code_version()["library_changes"] and not allow_dirty:
        raise SystemExit("sb3_prmorl/ has uncommitted changes: commit them (or pass --allow-dirty)")


# --- cells ----------------------------------------------------------------------------------------------------


class CellStore:
    """
    One JSON file per cell, ``<folder>/<name>.json``.

    :param folder: where the cell files live
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)

    def path(self, name: str) -> Path:
        """The file of a cell."""
        return self.folder / f"{name}.json"

    def load(self, name: str) -> dict[str, Any] | None:
        """A cell, or ``None`` when it has no file yet."""
        path = self.path(name)
        return json.loads(path.read_text()) if path.is_file() else None

    def save(self, name: str, cell: dict[str, Any]) -> None:
        """Write a cell atomically (a reader sees the old file or the new one, never half of one)."""
        write_text_atomic(self.path(name), json.dumps(cell, indent=1))

    def create(self, name: str, cell: dict[str, Any]) -> bool:
        """Write a cell unless it exists; ``False`` when another writer stored it first (its file is kept)."""
        return write_text_exclusive(self.path(name), json.dumps(cell, indent=1))

    def cells(self) -> list[dict[str, Any]]:
        """Every stored cell, by file name."""
        return [json.loads(path.read_text()) for path in sorted(self.folder.glob("*.json"))]


def made_on_other_data(cell: dict[str, Any] | None, fingerprint: str | None) -> bool:
    """
    Whether a stored cell records a data fingerprint that differs from ``fingerprint`` (a cell older than the
    fingerprints records none, and is taken as made on these data).

    :param cell: a stored cell, or ``None``
    :param fingerprint: :meth:`~sb3_prmorl.data.MODataset.fingerprint` of the data here (``None``: unknown)
    """
    recorded = (cell or {}).get("data_fingerprint")
    return recorded is not None and recorded != fingerprint


#: How often Ray runs a cell's task again after its worker process or node died (not after an error it raised).
RAY_MAX_RETRIES = 3


def run_cells(
    tasks: Sequence[Any],
    datasets: dict[str, MODataset],
    runner: Callable[[Any, MODataset], dict[str, Any]],
    on_result: Callable[[Any, dict[str, Any]], None],
    ray_address: str | None = None,
    modules: Sequence[str] = (),
) -> None:
    """
    Run cells in this process, one after the other, or as Ray tasks on a cluster, and hand each result over.

    The rule that keeps a cell written once and whole however often its task ran: a task returns its result and
    writes nothing; only this process (``on_result``) stores. A task lost to a dead worker process or node is
    run again (:data:`RAY_MAX_RETRIES` times at most); one that raises is not, and the sweep fails after the
    other cells are handed over.

    :param tasks: picklable cells, each with ``name``, ``dataset`` (a key of ``datasets``) and ``threads`` (the
        CPUs its Ray task reserves)
    :param datasets: the training data by name (each put once in Ray's object store)
    :param runner: ``(task, dataset) -> result``; on Ray it runs in the worker
    :param on_result: ``(task, result)``, in this process, as each result arrives
    :param ray_address: a Ray cluster (``"auto"``, ``"host:port"``, ``"ray://host:10001"``) or ``"local"`` (a
        Ray started for this run); ``None``: in this process
    :param modules: the benchmark modules the runner lives in, shipped to the workers by value (workers need
        ``sb3_prmorl``, not ``benchmarks/``)
    :raises SystemExit: Ray is missing, or a task raised or ran out of retries
    """
    if ray_address is None:
        for index, task in enumerate(tasks):
            print(f"[{index + 1}/{len(tasks)}] {task.name} ...", flush=True)
            on_result(task, runner(task, datasets[task.dataset]))
        return
    try:
        import ray
    except ImportError as error:
        raise SystemExit("--ray needs Ray: pip install 'sb3-prmorl[ray]'") from error
    failed = []
    ray.init(address=ray_address)
    try:
        for module in (__name__, *modules):
            if module != "__main__":
                ray.cloudpickle.register_pickle_by_value(sys.modules[module])
        # retry_exceptions=False: a dead worker or node is retried, an error the cell raised is not.
        remote = ray.remote(max_retries=RAY_MAX_RETRIES, retry_exceptions=False)(runner)
        refs = {name: ray.put(datasets[name]) for name in {task.dataset for task in tasks}}
        running = {remote.options(num_cpus=task.threads).remote(task, refs[task.dataset]): task for task in tasks}
        while running:
            (ready,), _ = ray.wait(list(running), num_returns=1)
            task = running.pop(ready)
            try:
                result = ray.get(ready)
            except ray.exceptions.RayError as error:
                print(f"  {task.name} failed: {error}", flush=True)
                failed.append(task.name)
                continue
            on_result(task, result)
    finally:
        ray.shutdown()
    if failed:
        raise SystemExit(f"{len(failed)} cell(s) failed: {', '.join(failed)}")


# --- methods --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Method:
    """
    A method of the benchmarks: a model class and policy, with the constructor arguments that make the variant.

    :param label: its name in tables and plots
    :param model_class: :class:`~sb3_prmorl.PRMORL` or a baseline class
    :param policy: the policy alias
    :param kwargs: constructor arguments beyond the library's defaults and the data's
        (:meth:`BenchmarkData.model_kwargs`)
    :param paper: train with the paper's settings for this regulariser and data
        (:func:`sb3_prmorl.paper_settings`)
    :param base: the method's column in the paper's tables
    :param library_defaults: train with the library's own defaults on every dataset, the settings it chooses from
        the data included (:mod:`sb3_prmorl.settings_from_data`), instead of the benchmark's MOSB settings
    """

    label: str
    model_class: type
    policy: str
    base: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    paper: bool = False
    library_defaults: bool = False

    @property
    def is_prmorl(self) -> bool:
        """Whether it is PRMORL (fixed and adapted w_bc fronts) rather than a baseline (one front)."""
        return self.model_class is PRMORL


def _prmorl(label: str, policy: str, base: str, **kwargs: Any) -> Method:
    return Method(label, PRMORL, policy, base, kwargs)


#: The Flow policy's single-preference defaults until 2026-12-25 were eta 1 with the critic's lambda; the MOSB
#: variants measured on them give that eta explicitly, so that they train as their cells did (an explicit eta keeps
#: the critic's lambda: :func:`sb3_prmorl.settings_from_data.choose_settings`). They ran on single-preference data
#: only, where the pin changes nothing.
FLOW_ETA1: dict[str, Any] = {"bc_scale": 1.0}

#: Method name -> :class:`Method`. Variants are the base method's name with a suffix.
METHODS: dict[str, Method] = {
    "mse": _prmorl("PRMORL MSE", "MSEPolicy", "mse"),
    # What a user gets from PRMORL(policy, env, dataset=...): on MOSB data the settings chosen from the data, where
    # the other variants take the paper's MOSB theta and eta.
    **{
        f"{base}-defaults": Method(f"PRMORL {name}, library defaults", PRMORL, policy, base, library_defaults=True)
        for base, name, policy in (
            ("mse", "MSE", "MSEPolicy"),
            ("cvae", "CVAE", "CVAEPolicy"),
            ("diffusion", "Diffusion", "DiffusionPolicy"),
            ("flow", "Flow", "FlowPolicy"),
        )
    },
    # The critic's value at the first state was a tenth of the discounted return that followed on MOSB Hopper at
    # 5k steps (benchmarks/preference_sweep.py): with tau 0.005 the target network takes about 1 / tau steps per
    # Bellman backup, so 5k steps see some 25 steps ahead, too few to foresee a fall. tau 0.05 backs up 10x faster.
    "flow-defaults-tau0.05": Method(
        "PRMORL Flow, eta 1, tau 0.05", PRMORL, "FlowPolicy", "flow", {"tau": 0.05, **FLOW_ETA1}, library_defaults=True
    ),
    # The same lead through the targets: 10-step returns along the data reach 10x further per backup.
    "flow-defaults-nstep10": Method(
        "PRMORL Flow, eta 1, 10-step targets",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"n_steps": 10, **FLOW_ETA1},
        library_defaults=True,
    ),
    # ReBRAC's layer-normalised critic: features, and so the values extrapolated to actions far from the data, stay
    # bounded.
    "flow-defaults-ln": Method(
        "PRMORL Flow, eta 1, critic LayerNorm",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"policy_kwargs": {"critic_layer_norm": True}, **FLOW_ETA1},
        library_defaults=True,
    ),
    # Flow's single-preference eta (1) was never tuned; MSE's best on MOSB HalfCheetah medium is 0.1.
    "flow-defaults-eta0.1": Method(
        "PRMORL Flow, eta 0.1, the critic's lambda",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"bc_scale": 0.1},
        library_defaults=True,
    ),
    # lambda from the data's discounted returns rather than the critic's values: on Walker2d medium the critic's
    # values doubled from 5k to 10k, lambda halved with them and the actor went back to the falling data. Fixed,
    # lambda stays where the critic's converges (1 / 302 there), and eta 0.1 gives the Q term about the pull the
    # defaults had at 5k, their best front.
    "flow-returns-eta0.1": Method(
        "PRMORL Flow, lambda from the data's returns, eta 0.1",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"lambda_from": "returns", "bc_scale": 0.1},
        library_defaults=True,
    ),
    # One range of trade-offs for every body: Walker2d medium's adapted fronts lie at eta 0.1's w_bc 0.34 to 0.93,
    # an imitation share w_bc eta / (1 - w_bc + w_bc eta) of 0.06 to 0.5, Hopper medium's at eta 1's 0.6 to 1. At
    # eta 1 the share is w_bc itself, so w_bc drawn from U(0.02, 1) trains both ranges evenly, with lambda from the
    # data's returns so that the trade-off does not move as the critic's values grow.
    "flow-returns-wmin0.02": Method(
        "PRMORL Flow, lambda from the data's returns, eta 1, w_bc from 0.02",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"lambda_from": "returns", "bc_weight_min": 0.02, **FLOW_ETA1},
        library_defaults=True,
    ),
    # On MOSB Hopper medium the one-step policy fell at every w_bc (Hv 0.11 to 0.12e7 at 10k) where its own behaviour
    # flow reached the data's front (1.31 to 1.33e7; flow_imitation_end/): the residual actor acts as the flow plus
    # (1 - w_bc) times a learned correction, so adaptation always has the flow itself at w_bc = 1.
    "flow-residual": Method(
        "PRMORL Flow, eta 1, residual on the flow",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"policy_kwargs": {"actor_kwargs": {"residual": True}}, **FLOW_ETA1},
        library_defaults=True,
    ),
    "flow-returns-eta0.1-residual": Method(
        "PRMORL Flow, lambda from the data's returns, eta 0.1, residual on the flow",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"lambda_from": "returns", "bc_scale": 0.1, "policy_kwargs": {"actor_kwargs": {"residual": True}}},
        library_defaults=True,
    ),
    # eta 0.1's Walker2d medium front rose to 1.50 D at 20k and fell by 35k as the critic's values ran away (mean Q
    # 305 at 21k to 4,178 at 35k, the data's discounted return 302): ReBRAC's two critic stabilisers against it.
    "flow-defaults-eta0.1-ln": Method(
        "PRMORL Flow, eta 0.1, the critic's lambda, critic LayerNorm",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"bc_scale": 0.1, "policy_kwargs": {"critic_layer_norm": True}},
        library_defaults=True,
    ),
    "flow-defaults-eta0.1-criticbc0.1": Method(
        "PRMORL Flow, eta 0.1, the critic's lambda, critic penalty 0.1",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"bc_scale": 0.1, "critic_bc_scale": 0.1},
        library_defaults=True,
    ),
    # ReBRAC's critic-side penalty, at its Walker2d-medium beta (0.1): a target action far from the data's next
    # action is worth less, so the values the actor climbs stay near the data's where it would leave them.
    "flow-defaults-criticbc0.1": Method(
        "PRMORL Flow, eta 1, critic penalty 0.1",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"critic_bc_scale": 0.1, **FLOW_ETA1},
        library_defaults=True,
    ),
    # The same pessimism at the default two critics, at 0.83 of the default's steps per second rather than 0.42.
    "flow-defaults-min": Method(
        "PRMORL Flow, eta 1, actor on the critics' min",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"actor_value": "min", **FLOW_ETA1},
        library_defaults=True,
    ),
    # SAC-N's pessimism on the actor's side: five critics, and the actor climbs the lowest member's w . Q, so
    # actions far from the data, where the members disagree, are worth less (the Walker2d medium front fell from 5k
    # to 10k). Ten critics ran at a fifth of the default's steps per second on 2 cores, five at 0.42.
    "flow-defaults-ens5min": Method(
        "PRMORL Flow, eta 1, 5 critics, actor on their min",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"n_critics": 5, "actor_value": "min", **FLOW_ETA1},
        library_defaults=True,
    ),
    # The Walker2d medium front peaked at 5k and fell by 10k with every pessimism tried: the learning rate decayed
    # to 0 along a cosine by 20k (IQL's and ReBRAC's actor schedule) lets the networks settle where they are
    # rather than drift on, at 0.85 of the rate at 5k and half of it at 10k.
    "flow-defaults-cosine20k": Method(
        "PRMORL Flow, eta 1, learning rate cosine to 0 at 20k",
        PRMORL,
        "FlowPolicy",
        "flow",
        {"lr_decay_steps": 20_000, **FLOW_ETA1},
        library_defaults=True,
    ),
    "mse-paper": Method("PRMORL MSE, paper settings", PRMORL, "MSEPolicy", "mse", paper=True),
    # policy_delay 2 was MSE's default when these three were measured.
    "mse-delay2": _prmorl("PRMORL MSE, policy_delay 2 (the paper's)", "MSEPolicy", "mse", policy_delay=2),
    "mse-eta10": _prmorl("PRMORL MSE, eta 10, policy_delay 2", "MSEPolicy", "mse", bc_scale=10.0, policy_delay=2),
    "mse-bf16": _prmorl("PRMORL MSE, bf16, policy_delay 2", "MSEPolicy", "mse", use_bf16=True, policy_delay=2),
    # On single-preference data the paper's eta (0.01 on HalfCheetah) left one seed of three to collapse.
    "mse-eta1": _prmorl("PRMORL MSE, eta 1", "MSEPolicy", "mse", bc_scale=1.0),
    # eta 1 keeps the actor within 0.034 (mean squared action distance) of the data at every w_bc: a middle way.
    "mse-eta0.1": _prmorl("PRMORL MSE, eta 0.1", "MSEPolicy", "mse", bc_scale=0.1),
    # MOSB HalfCheetah medium, eta 0.1: lambda = 1 / mean |w . Q| halves from 5k to 10k as the critic's values grow
    # while their action-dependent part does not (benchmarks/critic_action_sensitivity.py), and the front shrinks;
    # eta 0.05 gives the 10k critic the 5k balance of Q term and imitation. Measured (3 seeds): it does not hold the
    # 5k front either (1.87 at 5k, 1.73e7 at 10k, against eta 0.1's 1.90 and 1.70).
    "mse-eta0.05": _prmorl("PRMORL MSE, eta 0.05", "MSEPolicy", "mse", bc_scale=0.05),
    # MOSB Hopper: eta 0.5 and 0.1 stayed below BC(P), the lower the further, so the probe goes the other way.
    "mse-eta2": _prmorl("PRMORL MSE, eta 2", "MSEPolicy", "mse", bc_scale=2.0),
    # Preference gaps: theta 0 trains only at the data's preferences; 0.005 reaches about +-0.07 in w_1 around each
    # (1 - cos <= 0.01), across the gapped bands, so that the actor is trained, not only interpolated, inside them.
    "mse-theta0.005": _prmorl("PRMORL MSE, theta 0.005", "MSEPolicy", "mse", theta=0.005),
    # What the data-kind check chose on MOSB Hopper medium-replay (multi-preference: each transition at its
    # trajectory's preference, the D4MORL eta), on the other single-agent sets of the bodies that fall.
    "mse-theta0-eta50": _prmorl("PRMORL MSE, theta 0, eta 50", "MSEPolicy", "mse", theta=0.0, bc_scale=50.0),
    # Narrow data (one central band of w_1): with theta 0 the networks never see a preference beyond the band, so
    # the extreme preferences are served by extrapolating the preference input. theta 1 trains every transition at
    # every preference, as on single-preference data, with an eta small enough for the Q term to leave the data.
    # Measured (3 seeds, 10k): eta 1 serves every preference better than BC(P) (EU 2,068 against 2,046) but does not
    # extrapolate the speed, and its front narrows (Hv 4.44 against 4.59e6); eta 0.1 falls over at low w_bc.
    "mse-theta1-eta1": _prmorl("PRMORL MSE, theta 1, eta 1", "MSEPolicy", "mse", theta=1.0, bc_scale=1.0),
    "mse-theta1-eta0.1": _prmorl("PRMORL MSE, theta 1, eta 0.1", "MSEPolicy", "mse", theta=1.0, bc_scale=0.1),
    "cvae": _prmorl("PRMORL CVAE", "CVAEPolicy", "cvae"),
    "cvae-paper": Method("PRMORL CVAE, paper settings", PRMORL, "CVAEPolicy", "cvae", paper=True),
    # MSE gained on held-out data from an actor update at every critic step; CVAE keeps the paper's 2 until measured.
    "cvae-delay1": _prmorl("PRMORL CVAE, policy_delay 1", "CVAEPolicy", "cvae", policy_delay=1),
    # MOSB HalfCheetah: MSE's eta 0.1 (the paper's 0.01 collapsed a seed); the paper gives every regulariser one
    # eta per env, and the CVAE's BC term (reconstruction error + 0.5 KL) is on the MSE term's scale.
    "cvae-eta0.1": _prmorl("PRMORL CVAE, eta 0.1", "CVAEPolicy", "cvae", bc_scale=0.1),
    # At eta 0.1 (seed 0) it stood still at every w_bc, 1 included. A likely cause, not yet tested: the Q term
    # trains the decoder at the prior's latents, the BC term (KL included, weighted by eta w_bc) at the encoder's.
    "cvae-eta1": _prmorl("PRMORL CVAE, eta 1", "CVAEPolicy", "cvae", bc_scale=1.0),
    # At eta 1 the decoder still stopped imitating where it acts (z = 0): the BC term trained it at the collapsed
    # posterior's latents (norm about 3.5), the Q term in the clipped box. Clipping the posterior's samples to the box
    # restored imitation at z = 0 in a 2,000-step diagnostic (squared action error 0.05 against 0.39).
    "cvae-eta1-clipz": _prmorl(
        "PRMORL CVAE, eta 1, posterior latents clipped",
        "CVAEPolicy",
        "cvae",
        bc_scale=1.0,
        policy_kwargs={"actor_kwargs": {"clip_posterior_latents": True}},
    ),
    # The clip at the D4MORL defaults: whether acting at z = 0 gains there too (there the BC term weighs more).
    "cvae-clipz": _prmorl(
        "PRMORL CVAE, posterior latents clipped",
        "CVAEPolicy",
        "cvae",
        policy_kwargs={"actor_kwargs": {"clip_posterior_latents": True}},
    ),
    "diffusion": _prmorl("PRMORL Diffusion", "DiffusionPolicy", "diffusion"),
    # Issue 15's policy_delay 1 against 2 for every regulariser (the Diffusion default is 1).
    "diffusion-delay2": _prmorl("PRMORL Diffusion, policy_delay 2", "DiffusionPolicy", "diffusion", policy_delay=2),
    "diffusion-paper": Method("PRMORL Diffusion, paper settings", PRMORL, "DiffusionPolicy", "diffusion", paper=True),
    "diffusion-theta0": _prmorl("PRMORL Diffusion, theta 0", "DiffusionPolicy", "diffusion", theta=0.0),
    "diffusion-theta0-delay1": _prmorl(
        "PRMORL Diffusion, theta 0, policy_delay 1", "DiffusionPolicy", "diffusion", theta=0.0, policy_delay=1
    ),
    "diffusion-theta0-lr1e-3": _prmorl(
        "PRMORL Diffusion, theta 0, learning rate 1e-3", "DiffusionPolicy", "diffusion", theta=0.0, learning_rate=1e-3
    ),
    "diffusion-theta0-delay1-lr1e-3": _prmorl(
        "PRMORL Diffusion, theta 0, policy_delay 1, learning rate 1e-3",
        "DiffusionPolicy",
        "diffusion",
        theta=0.0,
        policy_delay=1,
        learning_rate=1e-3,
    ),
    "diffusion-theta0-fp32": _prmorl(
        "PRMORL Diffusion, theta 0, float32", "DiffusionPolicy", "diffusion", theta=0.0, use_bf16=False
    ),
    # eta 100 (the paper's) outweighs the normalised Q term 10 to 100 times (eps-loss 0.1 to 1): a screen of less.
    "diffusion-eta10": _prmorl("PRMORL Diffusion, eta 10", "DiffusionPolicy", "diffusion", bc_scale=10.0),
    "diffusion-eta1": _prmorl("PRMORL Diffusion, eta 1", "DiffusionPolicy", "diffusion", bc_scale=1.0),
    # After Flow Q-learning, not in the paper: a behaviour flow distilled into a one-step policy. Its cells (and
    # those of the flow-defaults variants) before the Euler steps' default went from 10 to 5 ran 10.
    "flow": _prmorl("PRMORL Flow", "FlowPolicy", "flow"),
    # Half the Euler steps halve the cost of the distillation target; on trained Flow models (MOSB HalfCheetah and
    # Walker2d medium) the 5-step target is 0.0005 to 0.001 (mean squared action) from the 10-step one, as far as
    # the 20-step one is, and a tenth of the distillation gap. On HalfCheetah amateur (3 seeds) its fronts at 5k
    # and 10k steps were those of 10 steps, and 5 became the default.
    "flow-euler5": _prmorl("PRMORL Flow, 5 Euler steps", "FlowPolicy", "flow", n_flow_steps=5),
    # Time to B on HalfCheetah amateur: with 5 Euler steps a Flow step costs an MSE step, but the front reaches B
    # only after 10k steps (5.50e6 at 10k against B 5.66e6). The Diffusion policy's behaviour model learned faster
    # at 1e-3 than at the paper's 3e-4; the same rate for the flow and its one-step policy.
    "flow-lr1e-3": _prmorl("PRMORL Flow, learning rate 1e-3", "FlowPolicy", "flow", learning_rate=1e-3),
    "bcp": Method("BC(P)", BCP, "MlpPolicy", "bcp"),
    "morvs": Method("MORvS(P)", MORvS, "MlpPolicy", "morvs"),
    "mocql": Method("MO-CQL", MOCQL, "MlpPolicy", "mocql"),
}


# --- datasets -------------------------------------------------------------------------------------------------

#: The paper's Table 1 (D4MORL, Hv in 1e6 for HalfCheetah and 1e4 for Swimmer) and Table 2 (MOSB, Hv in 1e7): the
#: data's own front ("B", "D" in Table 2) and each method's.
PAPER_HV: dict[str, dict[str, float]] = {
    "halfcheetah-amateur": {"B": 5.68, "bcp": 5.42, "mocql": 5.59, "morvs": 5.74, "diffusion": 5.72, "cvae": 5.74,
                            "mse": 5.75},
    "halfcheetah-expert": {"B": 5.79, "bcp": 5.60, "mocql": 5.65, "morvs": 5.75, "diffusion": 5.76, "cvae": 5.75,
                           "mse": 5.76},
    "swimmer-amateur": {"B": 2.11, "bcp": 2.79, "mocql": 2.94, "morvs": 2.79, "diffusion": 3.11, "cvae": 3.14,
                        "mse": 3.02},
    "swimmer-expert": {"B": 3.25, "bcp": 3.18, "mocql": 2.26, "morvs": 3.22, "diffusion": 3.19, "cvae": 3.14,
                       "mse": 3.15},
    "mosb-halfcheetah-medium": {"B": 1.32, "bcp": 1.17, "morvs": 1.17, "mocql": 1.19, "diffusion": 3.56,
                                "cvae": 3.18, "mse": 3.39},
    "mosb-halfcheetah-medium-replay": {"B": 1.21, "bcp": 1.56, "morvs": 1.71, "mocql": 1.59, "diffusion": 3.25,
                                       "cvae": 3.08, "mse": 2.93},
    "mosb-halfcheetah-medium-expert": {"B": 2.70, "bcp": 1.09, "morvs": 2.83, "mocql": 2.88, "diffusion": 3.39,
                                       "cvae": 2.00, "mse": 3.83},
    "mosb-hopper-medium": {"B": 1.19, "bcp": 0.43, "morvs": 0.52, "mocql": 1.28, "diffusion": 1.37, "cvae": 1.42,
                           "mse": 1.25},
    "mosb-hopper-medium-replay": {"B": 1.22, "bcp": 0.64, "morvs": 0.53, "mocql": 1.37, "diffusion": 1.46,
                                  "cvae": 1.06, "mse": 1.27},
    "mosb-hopper-medium-expert": {"B": 1.48, "bcp": 0.93, "morvs": 1.54, "mocql": 1.54, "diffusion": 1.56,
                                  "cvae": 1.52, "mse": 1.48},
    "mosb-walker2d-medium": {"B": 0.95, "bcp": 0.64, "morvs": 0.97, "mocql": 0.80, "diffusion": 1.27, "cvae": 1.66,
                             "mse": 1.17},
    "mosb-walker2d-medium-replay": {"B": 1.02, "bcp": 0.42, "morvs": 0.96, "mocql": 0.37, "diffusion": 1.46,
                                    "cvae": 0.95, "mse": 1.17},
    "mosb-walker2d-medium-expert": {"B": 1.15, "bcp": 1.02, "morvs": 1.29, "mocql": 1.08, "diffusion": 1.46,
                                    "cvae": 0.93, "mse": 1.34},
}  # fmt: skip


#: The committed SAC behaviour policies of the MOSB sets (``<env>_medium_policy.pt``, see
#: :func:`sb3_prmorl.data.mosb.rollout_mosb`).
BEHAVIOUR_POLICIES = Path(__file__).resolve().parent / "behaviour_policies"


@dataclass(frozen=True)
class BenchmarkData:
    """
    A benchmark dataset: how to load it, the env its policies are evaluated in, and how its Hv is reported.

    :param name: e.g. ``"halfcheetah-amateur"``, ``"halfcheetah-amateur-gapped"``, ``"mosb-halfcheetah-medium"``
    :param env_id: the env of the data and of the evaluation
    :param hv_unit: the unit of the paper's Hv for it
    :param paper_data: its kind for :func:`sb3_prmorl.paper_settings` (``"d4morl-amateur"``, ``"mosb:<env>"``)
    :param source: D4MORL: the PGMORL policy folder and the quality; MOSB: the kind (``"medium"``, ...)
    :param gap_variant: the preference-gap variant applied to the base set, if any
    :param ref_point: the hypervolume reference point (``None``: the origin, the paper's); objectives that can be
        negative need one below them, as morl-baselines takes -100 per objective for ``mo-hopper``
    :param bc_scale: PRMORL's eta on this single-preference data where the paper gives none
    :param file_env_id: the env the SAC data were collected in, where it is not ``env_id``: one Hopper-v5 run
        serves ``MO-Hopper-3obj-v5`` and, with the MOSB objectives recomputed, ``MOSB-Hopper-v5`` (same body,
        termination and scalar reward)
    """

    name: str
    env_id: str
    hv_unit: float
    paper_data: str
    source: tuple[str, ...]
    gap_variant: str | None = None
    ref_point: tuple[float, ...] | None = None
    bc_scale: float | None = None
    file_env_id: str | None = None

    def reference(self, n_objectives: int) -> np.ndarray:
        """The reference point as an array (the origin when none is set)."""
        return np.zeros(n_objectives) if self.ref_point is None else np.asarray(self.ref_point, dtype=np.float64)

    @property
    def base(self) -> str:
        """The dataset it is made from (itself without a gap variant)."""
        return self.name.removesuffix(f"-{self.gap_variant}") if self.gap_variant else self.name

    @property
    def is_mosb(self) -> bool:
        """Single-preference (MOSB-style) data."""
        return self.paper_data.startswith("mosb:")

    @property
    def paper_hv(self) -> dict[str, float]:
        """The paper's Hv of the base set (data front under ``"B"``), in :attr:`hv_unit`; empty if none."""
        return PAPER_HV.get(self.base, {})

    def model_kwargs(self, method: Method) -> dict[str, Any]:
        """
        The method's constructor arguments on this data: the paper's settings for a ``paper`` variant, nothing for
        a ``library_defaults`` one (the library chooses from the data), otherwise the library's defaults with, on
        single-preference data, the paper's MOSB settings (theta 1, the paper's eta); then the variant's own
        arguments.
        """
        if not method.is_prmorl or method.library_defaults:
            return dict(method.kwargs)
        if method.paper:
            kwargs = paper_settings(method.policy, self.paper_data)
        elif self.is_mosb:
            eta = self.bc_scale if self.bc_scale is not None else MOSB_BC_SCALE[self.env_id]
            kwargs = {"theta": 1.0, "bc_scale": eta}
        else:
            kwargs = {}
        return {**kwargs, **method.kwargs}

    def load(self, cache: Path, pgmorl: Path | None = None, n_trajectories: int = 1000) -> MODataset:
        """
        Read the data from ``cache``: D4MORL sets collect ``n_trajectories`` with the PGMORL policies in
        ``pgmorl`` when none is cached; MOSB files come from ``benchmarks/make_mosb_datasets.py``, and a missing
        medium file is rolled out from its committed SAC policy in :data:`BEHAVIOUR_POLICIES` where there is one.
        """
        if self.is_mosb:
            collected_in = self.file_env_id or self.env_id
            path = cache / f"{collected_in}_{self.source[0]}.hdf5"
            policy = BEHAVIOUR_POLICIES / f"{collected_in}_medium_policy.pt"
            if not path.is_file() and self.source[0] == "medium" and policy.is_file():
                # The committed SAC policy makes the medium file again in minutes, as PGMORL's make D4MORL's.
                print(f"rolling out {policy} into {path} ...", flush=True)
                rollout_mosb(policy, path)
            if not path.is_file():
                raise SystemExit(
                    f"no {path}: make it with `python benchmarks/make_mosb_datasets.py --env {collected_in} "
                    f"--kinds {self.source[0]} --out {cache}` (see that script for D4RL's budgets)"
                )
            objectives = "mosb" if self.file_env_id else None
            dataset = load_d4rl(path, env_id=self.env_id, objectives=objectives)
        else:
            dataset = load_d4morl_dataset(self.env_id, *self.source, n_trajectories, pgmorl, cache)
        return preference_gap_variant(dataset, self.gap_variant) if self.gap_variant else dataset


def model_kwargs(method: str, data: BenchmarkData, diffusion_candidates: int) -> dict[str, Any]:
    """A method's constructor arguments on the data, with the number of actions the Diffusion policy samples."""
    kwargs = data.model_kwargs(METHODS[method])
    if METHODS[method].policy == "DiffusionPolicy":
        kwargs["n_action_candidates"] = diffusion_candidates
    return kwargs


def _registry() -> dict[str, BenchmarkData]:
    datasets: dict[str, BenchmarkData] = {}
    for task, env_id, unit in (("halfcheetah", "MO-HalfCheetah-v2", 1e6), ("swimmer", "MO-Swimmer-v2", 1e4)):
        for quality in ("amateur", "expert"):
            name, source = f"{task}-{quality}", (f"{env_id.removeprefix('MO-')}", quality)
            datasets[name] = BenchmarkData(name, env_id, unit, f"d4morl-{quality}", source)
            for variant in PREFERENCE_GAP_VARIANTS:
                gapped = f"{name}-{variant}"
                datasets[gapped] = BenchmarkData(gapped, env_id, unit, f"d4morl-{quality}", source, variant)
    for env_id in MOSB_BC_SCALE:
        task = env_id.removeprefix("MOSB-").removesuffix("-v5").lower()
        for kind in ("medium", "medium-replay", "medium-expert"):
            name = f"mosb-{task}-{kind}"
            # The Hopper data come from the three-objective Hopper's SAC run (the same Hopper-v5 agent and data).
            file_env_id = "MO-Hopper-3obj-v5" if task == "hopper" else None
            datasets[name] = BenchmarkData(name, env_id, 1e7, f"mosb:{env_id}", (kind,), file_env_id=file_env_id)
    # Three objectives (mo-gymnasium's mo-hopper-v5: forward speed, jump height, -energy), single-preference SAC
    # data in the MOSB layout; the energy objective is mostly negative, so the reference point is morl-baselines'.
    for kind in ("medium", "medium-replay"):
        name = f"hopper-3obj-{kind}"
        datasets[name] = BenchmarkData(
            name, "MO-Hopper-3obj-v5", 1e9, "mosb:MO-Hopper-3obj-v5", (kind,), ref_point=(-100.0,) * 3, bc_scale=0.1
        )
    return datasets


#: Dataset name -> :class:`BenchmarkData`.
DATASETS: dict[str, BenchmarkData] = _registry()


def cache_path(cache: Path, env_id: str, n_trajectories: int, quality: str) -> Path:
    """The file name a D4MORL-style collection is cached under."""
    return cache / f"{env_id}_{n_trajectories}_{quality}_uniform.h5"


def load_d4morl_dataset(
    env_id: str, folder: str, quality: str, n_trajectories: int, pgmorl: Path | None, cache: Path
) -> MODataset:
    """
    The first ``n_trajectories`` trajectories of the smallest cached collection that holds that many; without
    one, collect ``n_trajectories`` with the PGMORL policies (seed 0) and cache them.
    """
    cached = []
    for path in cache.glob(f"{env_id}_*_{quality}_uniform.h5"):
        size = path.name[len(env_id) + 1 :].split("_", 1)[0]
        if size.isdigit() and int(size) >= n_trajectories:
            cached.append((int(size), path))
    if cached:
        dataset = load_dataset(min(cached)[1])
    else:
        if pgmorl is None:
            raise SystemExit(f"no cached {env_id} {quality} dataset in {cache}: pass --pgmorl to collect one")
        print(f"collecting {n_trajectories} {env_id} {quality} trajectories ...", flush=True)
        dataset = collect_d4morl(env_id, pgmorl / folder, n_trajectories, quality=quality)
        save_dataset(dataset, cache_path(cache, env_id, n_trajectories, quality))
    if dataset.n_trajectories > n_trajectories:
        dataset = dataset.select_trajectories(np.arange(n_trajectories))
    return dataset


# --- results ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class EpisodeOpenings:
    """
    What a value check needs of recorded episodes (``run_episodes(..., record=True)``), one row per episode.

    :param starts: the first observations, ``(n, obs_dim)``
    :param first_actions: the actions taken there, ``(n, act_dim)``
    :param falls: whether the episode ended in a terminal (a fall) rather than the time limit, ``(n,)``
    :param discounted_returns: the discounted vector returns from the first state, ``(n, n_objectives)``
    """

    starts: np.ndarray
    first_actions: np.ndarray
    falls: np.ndarray
    discounted_returns: np.ndarray

    @classmethod
    def of(cls, episodes: Sequence[dict[str, np.ndarray]], gamma: float) -> EpisodeOpenings:
        """Read them off recorded episodes, discounting with ``gamma``."""
        discounts = gamma ** np.arange(max(len(episode["rewards"]) for episode in episodes))
        return cls(
            starts=np.stack([episode["observations"][0] for episode in episodes]),
            first_actions=np.stack([episode["actions"][0] for episode in episodes]),
            falls=np.array([bool(episode["terminals"][-1]) for episode in episodes]),
            discounted_returns=np.stack([discounts[: len(e["rewards"])] @ e["rewards"] for e in episodes]),
        )


def grid_subset(n_objectives: int, n_preferences: int | None, divisions: int | None = None) -> np.ndarray:
    """
    The evaluation grid, or ``n_preferences`` evenly spaced points of it (a cheaper screening protocol).

    :param divisions: the grid's lattice divisions (``None``: the default grid, 101 points for 2 objectives)
    """
    return evenly_spaced(evaluation_preferences(n_objectives, divisions), n_preferences)


def evenly_spaced(points: np.ndarray, n: int | None) -> np.ndarray:
    """``n`` evenly spaced rows of ``points``, first and last included (all of them for ``None`` or ``n >= len``)."""
    if n is None or n >= len(points):
        return points
    return points[np.linspace(0, len(points) - 1, n).round().astype(int)]


def front_metrics(result: ParetoFrontResult) -> dict[str, Any]:
    """A front's Hv, Sp, EU, EUM and per-preference mean returns (rounded), as a cell records them."""
    return {
        "hypervolume": result.hypervolume,
        "sparsity": result.sparsity,
        "expected_utility": result.expected_utility,
        "expected_utility_max": result.expected_utility_max,
        "mean_returns": np.asarray(result.mean_returns).round(3).tolist(),
    }


def format_value(values: Sequence[float], unit: float = 1.0, digits: int = 3) -> str:
    """Mean (and standard deviation over seeds, when there are several) in ``unit``."""
    if not values:
        return "-"
    scaled = np.asarray(values) / unit
    text = f"{scaled.mean():.{digits}g}"
    return text + (f" ± {scaled.std(ddof=1):.2g}" if len(scaled) > 1 else "")


# --- threads and time -----------------------------------------------------------------------------------------


def add_thread_option(parser: argparse.ArgumentParser, default: int = 1) -> None:
    """The one ``--threads`` option: torch threads of the process (1 lets two experiments share two cores)."""
    parser.add_argument("--threads", type=int, default=default, help=f"torch threads (default {default})")


class Timer:
    """
    Wall-clock seconds, summed over every ``with timer:`` block.

    >>> timer = Timer()
    >>> with timer:
    ...     pass
    >>> timer.seconds >= 0
    True
    """

    def __init__(self) -> None:
        self.seconds = 0.0
        self._started = 0.0

    def __enter__(self) -> Timer:
        self._started = time.perf_counter()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.seconds += time.perf_counter() - self._started
