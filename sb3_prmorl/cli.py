"""The ``sb3-prmorl`` command line: train, evaluate, adapt, export, collect, info and plot."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from sb3_prmorl.baselines.bcp import BCP
from sb3_prmorl.data.dataset import DatasetError, MODataset
from sb3_prmorl.data.loading import load_dataset
from sb3_prmorl.envs import objective_names
from sb3_prmorl.evaluation import ParetoFrontResult, evaluate_pareto_front
from sb3_prmorl.export import describe_inputs
from sb3_prmorl.metrics import hypervolume, pareto_front, sparsity
from sb3_prmorl.paper import PAPER_SETTINGS
from sb3_prmorl.plotting import plot_fronts
from sb3_prmorl.policies import DiffusionPolicy
from sb3_prmorl.preferences import evaluation_preferences
from sb3_prmorl.prmorl import PRMORL
from sb3_prmorl.settings_from_data import SettingsFromData
from sb3_prmorl.threads import configure_torch_threads

#: The main job's data: single-preference data where imitation is not enough.
MAIN_JOB_DATASET = "embedded:mosb-halfcheetah-medium"
#: The main job's budget of gradient steps.
MAIN_JOB_STEPS = 3000
#: Baselines ``train --baseline`` trains beside PRMORL, by name.
BASELINES = {"bcp": ("BC(P)", BCP)}

POLICIES = {"mse": "MSEPolicy", "cvae": "CVAEPolicy", "diffusion": "DiffusionPolicy", "flow": "FlowPolicy"}
#: Candidate actions per state that the Diffusion policy samples in the command line's evaluations and while it
#: adapts w_bc. Fewer than the model's own 50 keep ``train --policy diffusion --evaluate`` to minutes on a
#: laptop; 10 hold HalfCheetah's Hv (README, "How many candidates the Diffusion policy needs when acting").
EVALUATION_CANDIDATES = 10
ADAPTATION_CANDIDATES = 5
#: An episode step of the Diffusion policy costs about ``count + CANDIDATE_FIXED_COST`` candidates' worth: 10
#: candidates evaluate in a quarter of the time of 50 (README, the same measurement), so the fixed share is 10 / 3.
CANDIDATE_FIXED_COST = 10 / 3
#: Lattice divisions at which ``--evaluate`` adapts w_bc by default, per number of objectives (21 preferences for
#: two): the evaluation grid looks the weights up between them (:class:`~sb3_prmorl.bc_weights.BCWeightTable`
#: interpolates), at a fifth of the cost of adapting at all 101.
ADAPT_DIVISIONS = {2: 20, 3: 6}


class CommandError(Exception):
    """A bad argument or input, reported as one line without a traceback."""


class OneLineParser(argparse.ArgumentParser):
    """An argument parser that reports a bad argument as one line on stderr (exit code 2), without the usage."""

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE`` and exit with code 2."""
        self.exit(2, f"{self.prog}: error: {message}\n")


def _number(kind: Callable[[str], float], name: str, accept: Callable[[float], bool]) -> Callable[[str], float]:
    """An argparse type: ``kind(text)`` where ``accept`` takes it, else an error naming ``name`` and the text."""

    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and accept(value)):
            raise argparse.ArgumentTypeError(f"invalid {name} value: {text!r}")
        return value

    return parse


positive_int = _number(int, "positive int", lambda value: value > 0)
at_least_two = _number(int, "int >= 2", lambda value: value >= 2)
non_negative_int = _number(int, "non-negative int", lambda value: value >= 0)
positive_float = _number(float, "positive float", lambda value: value > 0)
non_negative_float = _number(float, "non-negative float", lambda value: value >= 0)
unit_float = _number(float, "float in [0, 1]", lambda value: 0 <= value <= 1)


def _policy_name(value: str) -> str:
    name = POLICIES.get(value.lower(), value)
    if name not in PRMORL.policy_aliases:
        raise argparse.ArgumentTypeError(f"unknown policy {value!r}; choose from {', '.join(POLICIES)}")
    return name


def _load_model(path: str, dataset: MODataset | None = None) -> PRMORL:
    try:
        return PRMORL.load(path, device="cpu", dataset=dataset)
    except (FileNotFoundError, ValueError) as error:
        raise CommandError(str(error)) from error


def _load_dataset(source: str, env_id: str | None = None) -> MODataset:
    try:
        return load_dataset(source, env_id=env_id)
    except (FileNotFoundError, DatasetError, ValueError) as error:
        raise CommandError(str(error)) from error


def _require_registered(env_id: str) -> None:
    """Refuse an env id that Gymnasium does not know (after this package registers its own)."""
    import gymnasium

    from sb3_prmorl.envs import MO_ENV_SPECS, register_envs

    register_envs()
    if env_id not in gymnasium.registry:
        raise CommandError(
            f"unknown env id {env_id!r}: Gymnasium has no such id (this package registers {', '.join(MO_ENV_SPECS)})"
        )


def _check_env(env_id: str, observation_shape: tuple[int, ...], action_shape: tuple[int, ...], owner: str) -> None:
    """
    Refuse an env that is not registered or whose observation or action shape differs from the data's.

    :param env_id: the Gymnasium id to act in
    :param observation_shape: the shape of one observation of the data or the model
    :param action_shape: the shape of one action
    :param owner: what the shapes belong to, for the message ("dataset", "model")
    """
    from sb3_prmorl.envs import make_env

    _require_registered(env_id)
    env = make_env(env_id)
    try:
        spaces = {"observation": env.observation_space.shape, "action": env.action_space.shape}
    finally:
        env.close()
    for kind, shape in (("observation", tuple(observation_shape)), ("action", tuple(action_shape))):
        if spaces[kind] != shape:
            raise CommandError(
                f"env {env_id} has {kind} shape {spaces[kind]} but the {owner}'s {kind}s have shape {shape}"
            )


def _check_model_env(model: PRMORL, env_id: str) -> None:
    """:func:`_check_env` against a loaded model's spaces."""
    assert model.observation_space.shape is not None and model.action_space.shape is not None
    _check_env(env_id, model.observation_space.shape, model.action_space.shape, "model")


@contextmanager
def _action_candidates(model: PRMORL, count: int) -> Iterator[None]:
    """Let a Diffusion policy sample ``count`` candidate actions per state inside the block (others: no change)."""
    if not isinstance(model.policy, DiffusionPolicy):
        yield
        return
    own = model.n_action_candidates
    model.n_action_candidates = count
    try:
        yield
    finally:
        model.n_action_candidates = own


def format_table(rows: Sequence[tuple[str, float, float, float | None]]) -> str:
    """A plain-text table of (name, Hv, Sp, EU) rows."""
    lines = [f"{'':<24}{'Hv':>14}{'Sp':>14}{'EU':>14}"]
    for name, hv, sp, eu in rows:
        eu_text = f"{eu:>14.4g}" if eu is not None else f"{'-':>14}"
        lines.append(f"{name:<24}{hv:>14.4g}{sp:>14.4g}{eu_text}")
    return "\n".join(lines)


def behaviour_row(dataset: MODataset, ref_point: np.ndarray) -> tuple[str, float, float, None]:
    """The behaviour data's own front ("B" in the paper's tables)."""
    returns = dataset.trajectory_returns()
    return ("behaviour data (B)", hypervolume(returns, ref_point), sparsity(pareto_front(returns)), None)


def _evaluate_and_report(
    model: PRMORL,
    args: argparse.Namespace,
    output: Path | None,
    dataset: MODataset | None,
    label: str,
    baselines: dict[str, Any] | None = None,
) -> ParetoFrontResult:
    """
    Adapt (if asked), evaluate, print the Hv/Sp/EU table and write the JSON and the plot; ``baselines`` (label to
    model) are evaluated the same way, and their fronts join the table and the plot.
    """
    assert model.n_objectives is not None
    if args.max_steps is None and dataset is not None and dataset.metadata.get("max_steps"):
        # Compare like with like: the behaviour front B holds returns of episodes cut at this length.
        args.max_steps = int(dataset.metadata["max_steps"])
        print(f"evaluating {args.max_steps}-step episodes, the length the dataset was collected with")
    preferences = evaluation_preferences(model.n_objectives, args.divisions)

    def front_of(policy: Any, bc_weight: float | None = None) -> ParetoFrontResult:
        """The front of a model under the command's protocol (preferences, episodes, seed, episode length)."""
        return evaluate_pareto_front(
            policy,
            args.env,
            preferences,
            n_episodes=args.episodes,
            bc_weight=bc_weight,
            seed=args.seed,
            max_steps=args.max_steps,
            progress_bar=args.progress,
        )

    rows = []
    bc_weight = args.bc_weight
    adapting = args.adapt != "none" and bc_weight is None
    if isinstance(model.policy, DiffusionPolicy):
        uses = [(args.diffusion_candidates, "evaluate", "--diffusion-candidates")]
        if adapting:
            uses.append((args.diffusion_adapt_candidates, "adapt w_bc", "--diffusion-adapt-candidates"))
        print(_candidates_note(model, uses))
    if adapting:
        with _action_candidates(model, args.diffusion_candidates):
            fixed = front_of(model)
        rows.append(
            (f"{label}, w_bc={model.default_bc_weight:g}", fixed.hypervolume, fixed.sparsity, fixed.expected_utility)
        )
        started = time.perf_counter()
        adapt_at = _adaptation_preferences(model.n_objectives, args.adapt_divisions, preferences)
        with _action_candidates(model, args.diffusion_adapt_candidates):
            model.adapt_weight(
                args.env,
                adapt_at,
                method=args.adapt,
                seed=args.seed + 1,
                max_steps=args.max_steps,
                progress_bar=args.progress,
            )
        print(f"adapted w_bc at {len(adapt_at)} preferences ({args.adapt}) in {time.perf_counter() - started:.1f} s")
    with _action_candidates(model, args.diffusion_candidates):
        if args.choose_acting_range:
            _choose_acting_range(model, args, preferences)
        result = front_of(model, bc_weight)
    suffix = "adapted w_bc" if adapting else f"w_bc={result.bc_weights[0]:g}"
    rows.append((f"{label}, {suffix}", result.hypervolume, result.sparsity, result.expected_utility))
    fronts = {f"PRMORL ({label}, {suffix})": result}
    for name, baseline in (baselines or {}).items():
        fronts[name] = front_of(baseline)
        rows.append((name, fronts[name].hypervolume, fronts[name].sparsity, fronts[name].expected_utility))
    if dataset is not None and dataset.n_objectives == model.n_objectives:
        rows.append(behaviour_row(dataset, result.ref_point))
        if baselines:
            _print_against_data(rows[-1][1], {name: front.hypervolume for name, front in fronts.items()})
    print(format_table(rows))
    if output is not None:
        _write_fronts(output, fronts, dataset, args.env)
    return result


def _adaptation_preferences(n_objectives: int, divisions: int | None, evaluation: np.ndarray) -> np.ndarray:
    """The lattice ``--adapt-divisions`` names (default :data:`ADAPT_DIVISIONS`), unless the evaluation's is coarser."""
    adapt_at = evaluation_preferences(n_objectives, divisions or ADAPT_DIVISIONS.get(n_objectives))
    return adapt_at if divisions is not None or len(adapt_at) < len(evaluation) else evaluation


def _print_against_data(data_hv: float, hypervolumes: dict[str, float]) -> None:
    """One line: each front's Hv as a multiple of the data's own front B, and PRMORL's over the baselines'."""
    (prmorl, prmorl_hv), *others = hypervolumes.items()
    ratios = ", ".join(f"{name} {hv / data_hv:.2f} B" for name, hv in hypervolumes.items())
    versus = ", ".join(f"{prmorl_hv / hv:.2f}x {name}'s" for name, hv in others if hv > 0)
    print(f"Hv against the data's front B: {ratios}; PRMORL's is {versus}")


def _write_fronts(output: Path, fronts: dict[str, ParetoFrontResult], dataset: MODataset | None, env: str) -> None:
    """``front.json`` (PRMORL's), ``front_<baseline>.json`` for each baseline, and ``front.png`` with every front."""
    output.mkdir(parents=True, exist_ok=True)
    (_, result), *others = fronts.items()
    paths = [output / "front.json"]
    paths += [output / f"front_{''.join(c for c in name.lower() if c.isalnum())}.json" for name, _ in others]
    for path, front in zip(paths, fronts.values(), strict=True):
        front.to_json(path)
        print(f"wrote {path}")
    try:
        if others:
            names = objective_names(env)
            plot_fronts(
                {name: front.mean_returns for name, front in fronts.items()},
                dataset_returns=None if dataset is None else dataset.trajectory_returns(),
                path=output / "front.png",
                objective_names=None if names is None else list(names),
            )
        else:
            result.plot(output / "front.png", dataset=dataset)
        print(f"wrote {output / 'front.png'}")
    except ImportError as error:
        print(f"no plot: {error}")


def cmd_train(args: argparse.Namespace) -> None:
    """Train PRMORL on a dataset; optionally evaluate the front."""
    from stable_baselines3.common.logger import configure

    if args.env is not None:
        _require_registered(args.env)  # before the loader, which may read the env's dt from the id
    dataset = _load_dataset(args.dataset, env_id=args.env)
    if args.evaluate:
        args.env = args.env or dataset.env_id
        if args.env is None:
            raise CommandError("the dataset names no env id: pass --env to evaluate")
    if args.env is not None:
        _check_env(args.env, dataset.observation_space.shape, dataset.action_space.shape, "dataset")
    output = Path(args.output)
    settings = dict(PAPER_SETTINGS) if args.paper_settings else {}
    # An explicit flag wins over the paper's setting; left out, each takes the policy's default.
    settings.update({key: value for key, value in (("learning_rate", args.learning_rate),
                     ("policy_delay", args.policy_delay)) if value is not None})  # fmt: skip
    model = PRMORL(
        args.policy,
        dataset=dataset,
        batch_size=args.batch_size,
        theta=args.theta,
        bc_scale=args.bc_scale,
        seed=args.seed,
        device=args.device,
        verbose=args.verbose,
        use_bf16=args.bf16,
        compile_update=args.compile,
        **settings,
    )
    formats = ["csv"] + (["stdout"] if args.verbose else [])
    model.set_logger(configure(str(output), formats))
    if model.settings_from_data is not None:
        print(f"settings from the data: {SettingsFromData(**model.settings_from_data).summary()}")
    print(
        f"training {args.policy} on {dataset} for {args.steps} gradient steps, {args.torch_threads[0]} torch "
        f"thread(s) ({args.torch_threads[1]}), {'bfloat16' if model.bf16_enabled else 'float32'}"
    )
    _learn(model, args.steps, args, output / "model.zip")
    baselines = {}
    if args.evaluate and args.baseline != "none":
        label, baseline_class = BASELINES[args.baseline]
        baseline = baseline_class(dataset=dataset, seed=args.seed, device=args.device)
        baseline.set_logger(configure(str(output / args.baseline), ["csv"]))
        print(f"training the baseline {label} for the same {args.steps} gradient steps")
        _learn(baseline, args.steps, args, output / f"{args.baseline}.zip")
        baselines[label] = baseline
    if args.evaluate:
        _evaluate_and_report(model, args, output, dataset, args.policy, baselines)
        model.save(output / "model.zip")  # now with the adapted weights


def _learn(model: Any, steps: int, args: argparse.Namespace, path: Path) -> None:
    """Train for ``steps`` gradient steps, save to ``path`` and say how fast it went."""
    started = time.perf_counter()
    model.learn(steps, log_interval=args.log_interval, progress_bar=args.progress)
    elapsed = time.perf_counter() - started
    model.save(path)
    print(f"trained in {elapsed:.1f} s ({steps / elapsed:.1f} steps/s); wrote {path}")


def cmd_evaluate(args: argparse.Namespace) -> None:
    """Evaluate a saved model over the preference grid."""
    model = _load_model(args.model)
    args.env = args.env or model.env_id
    if args.env is None:
        raise CommandError("the model knows no env id: pass --env")
    _check_model_env(model, args.env)
    dataset = _load_dataset(args.dataset, env_id=args.env) if args.dataset else None
    _evaluate_and_report(model, args, Path(args.output) if args.output else None, dataset, Path(args.model).stem)


def _choose_acting_range(model: PRMORL, args: argparse.Namespace, preferences: np.ndarray) -> None:
    """Set ``act_within_data_preferences`` from its own episodes (seeded two above the evaluation's)."""
    try:
        choice = model.choose_acting_range(
            args.env, preferences, seed=args.seed + 2, max_steps=args.max_steps, progress_bar=args.progress
        )
    except ValueError as error:  # a model without a recorded data range
        raise CommandError(f"--choose-acting-range: {error}") from error
    if choice.n_beyond == 0:
        print("acting range: no preference lies beyond the data's, nothing to choose")
        return
    mode = "within the data's preferences" if choice.within_data else "at the preferences given"
    print(
        f"acting range: {mode} (mean utility beyond the data's range: given {choice.utility_as_given:.4g}, "
        f"within {choice.utility_within:.4g}, {choice.n_beyond} preferences x {choice.n_trajectories} episodes)"
    )


def cmd_adapt(args: argparse.Namespace) -> None:
    """Adapt w_bc per preference and save the model with the weights."""
    model = _load_model(args.model)
    env = args.env or model.env_id
    if env is None:
        raise CommandError("the model knows no env id: pass --env")
    _check_model_env(model, env)
    assert model.n_objectives is not None
    preferences = evaluation_preferences(model.n_objectives, args.divisions)
    gradient = {"n_iterations": args.iterations, "n_trajectories": args.trajectories}
    if isinstance(model.policy, DiffusionPolicy):
        print(_candidates_note(model, [(args.diffusion_candidates, "adapt w_bc", "--diffusion-candidates")]))
    with _action_candidates(model, args.diffusion_candidates):
        weights = model.adapt_weight(
            env,
            preferences,
            method=args.method,
            seed=args.seed,
            max_steps=args.max_steps,
            progress_bar=args.progress,
            **(gradient if args.method == "gradient" else {}),
        )
        if args.choose_acting_range:
            _choose_acting_range(model, args, preferences)
    output = args.output or args.model
    model.save(output)
    print(
        f"adapted w_bc at {len(weights)} preferences: min {weights.min():.3f}, mean {weights.mean():.3f}, "
        f"max {weights.max():.3f}; wrote {output}"
    )


def _candidates_note(model: PRMORL, uses: Sequence[tuple[int, str, str]]) -> str:
    """
    One line on the Diffusion policy's candidate counts in this command and what the model's own would cost.

    :param model: the model, with its own ``n_action_candidates``
    :param uses: ``(count, task, flag)`` for each use, e.g. ``(10, "evaluate", "--diffusion-candidates")``
    """
    own = model.n_action_candidates
    counts = ", ".join(f"{count} to {task} ({flag})" for count, task, flag in uses)
    costs = " and ".join(
        f"{(own + CANDIDATE_FIXED_COST) / (count + CANDIDATE_FIXED_COST):.1f}x" for count, _, _ in uses
    )
    return f"diffusion: candidate actions per state {counts}; the model's own {own} would take about {costs} the time"


def cmd_export(args: argparse.Namespace) -> None:
    """Write a saved model's deterministic acting as an ONNX graph."""
    model = _load_model(args.model)
    output = Path(args.output) if args.output else Path(args.model).with_suffix(".onnx")
    path = model.export_onnx(output)
    print(f"wrote {path}: {type(model.policy).__name__}, float32, inputs {describe_inputs(model)}, output action")


def cmd_collect(args: argparse.Namespace) -> None:
    """Regenerate a D4MORL-style dataset with the PGMORL behaviour policies."""
    from sb3_prmorl.data.collect import collect_d4morl
    from sb3_prmorl.data.hdf5 import save_dataset

    started = time.perf_counter()
    try:
        dataset = collect_d4morl(
            args.env, args.pgmorl, args.n_trajectories, quality=args.quality, seed=args.seed, progress_bar=args.progress
        )
    except FileNotFoundError as error:
        raise CommandError(str(error)) from error
    path = save_dataset(dataset, args.output)
    print(f"collected {dataset} in {time.perf_counter() - started:.1f} s; wrote {path}")


def cmd_info(args: argparse.Namespace) -> None:
    """Print a dataset's summary."""
    if args.env is not None:
        _require_registered(args.env)
    dataset = _load_dataset(args.dataset, env_id=args.env)
    summary = dataset.summary()
    ref = np.zeros(dataset.n_objectives)
    summary["behaviour_front_hypervolume"] = hypervolume(dataset.trajectory_returns(), ref)
    print(json.dumps(summary, indent=2, default=str))


def cmd_plot(args: argparse.Namespace) -> None:
    """Plot a saved evaluation result over a dataset's trajectory returns."""
    try:
        result = ParetoFrontResult.from_json(args.result)
    except (FileNotFoundError, ValueError, KeyError) as error:
        raise CommandError(f"{args.result}: {error}") from error
    dataset = _load_dataset(args.dataset) if args.dataset else None
    result.plot(args.output, dataset=dataset)
    print(f"wrote {args.output}")


def _add_threads_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--threads",
        type=positive_int,
        help="torch threads (default: OMP_NUM_THREADS if set, else the CPUs that the load average leaves free)",
    )


def _add_evaluation_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--env", help="Gymnasium env id (default: the model's or dataset's)")
    parser.add_argument("--episodes", type=positive_int, default=5, help="episodes per preference (default 5)")
    parser.add_argument(
        "--divisions", type=positive_int, help="preference lattice divisions (default: 101 points for 2 obj.)"
    )
    parser.add_argument(
        "--bc-weight", type=unit_float, help="a fixed w_bc in [0, 1] for every preference (skips adaptation)"
    )
    parser.add_argument(
        "--adapt",
        choices=["gradient", "oracle", "none"],
        default="gradient",
        help="adapt w_bc per preference before evaluating (default: gradient, Algorithm 2)",
    )
    parser.add_argument(
        "--adapt-divisions",
        type=positive_int,
        help="adapt w_bc on this coarser preference lattice, interpolated between its points (default: 20 "
        "divisions, 21 preferences, for 2 objectives; 6 for 3)",
    )
    parser.add_argument(
        "--max-steps", type=positive_int, help="cut episodes after this many steps (default: the env's)"
    )
    parser.add_argument(
        "--diffusion-candidates",
        type=positive_int,
        default=EVALUATION_CANDIDATES,
        help=f"candidate actions per state of the Diffusion policy in the evaluation (default {EVALUATION_CANDIDATES}; "
        "the model keeps its own count, 50 unless set)",
    )
    parser.add_argument(
        "--diffusion-adapt-candidates",
        type=positive_int,
        default=ADAPTATION_CANDIDATES,
        help=f"the same while adapting w_bc (default {ADAPTATION_CANDIDATES})",
    )
    _add_acting_range_argument(parser)


def _add_acting_range_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--choose-acting-range",
        action="store_true",
        help="after adapting, choose whether to act within the data's preferences from 10 episodes per preference "
        "beyond them in each mode (PRMORL.choose_acting_range)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = OneLineParser(prog="sb3-prmorl", description=__doc__)
    parser.add_argument("--no-progress", dest="progress", action="store_false", help="hide progress bars")
    parser.add_argument("--debug", action="store_true", help="show an error's full traceback, not one line")
    commands = parser.add_subparsers(dest="command", required=True)

    train = commands.add_parser("train", help="train PRMORL on a dataset")
    train.add_argument(
        "--dataset",
        default=MAIN_JOB_DATASET,
        help=f"dataset file, minari:<id>, or embedded:<name> (default {MAIN_JOB_DATASET}; 'embedded' is the "
        "D4MORL-style MO-HalfCheetah-v2 sample)",
    )
    train.add_argument("--policy", type=_policy_name, default="MSEPolicy", help="mse, cvae, diffusion or flow")
    train.add_argument(
        "--steps", type=positive_int, default=MAIN_JOB_STEPS, help=f"gradient steps (default {MAIN_JOB_STEPS})"
    )
    train.add_argument("--batch-size", type=positive_int, default=256)
    train.add_argument(
        "--theta", type=non_negative_float, help="PrefID threshold (default: chosen from the data, 1 or 0)"
    )
    train.add_argument("--bc-scale", type=non_negative_float, help="eta (default: chosen from the data and the policy)")
    train.add_argument(
        "--baseline",
        choices=[*sorted(BASELINES), "none"],
        default="bcp",
        help="with --evaluate, also train this baseline for the same steps and evaluate it beside PRMORL (default "
        "bcp: BC(P), imitation conditioned on the behaviour preference; none: PRMORL alone)",
    )
    train.add_argument("--learning-rate", type=positive_float, help="Adam rate (default: the policy's, e.g. MSE 3e-4)")
    train.add_argument(
        "--policy-delay", type=positive_int, help="critic updates per actor update (default: the policy's, MSE 1)"
    )
    train.add_argument(
        "--paper-settings",
        action="store_true",
        help="the paper's w_hat input, learning rate 3e-4 on a cosine over 1e6 steps, policy_delay 2 (PAPER_SETTINGS)",
    )
    precision = train.add_mutually_exclusive_group()
    precision.add_argument(
        "--fp32", dest="bf16", action="store_false", default=None,
        help="train and act in float32 (default: bfloat16 autocast where the hardware runs it fast)",
    )  # fmt: skip
    precision.add_argument("--bf16", dest="bf16", action="store_true", help="bfloat16 autocast even where it is slow")
    train.add_argument(
        "--compile",
        action="store_true",
        help="compile the update with torch.compile (compile_update=True): Diffusion about 1.2x faster on a CPU, "
        "after a one-off compilation of about 30 s",
    )
    train.add_argument("--seed", type=non_negative_int, default=0)
    train.add_argument("--device", default="auto")
    train.add_argument(
        "--log-interval",
        type=non_negative_int,
        default=1000,
        help="steps between rows of progress.csv, and one at the end (0: none)",
    )
    train.add_argument("--verbose", type=non_negative_int, default=0)
    train.add_argument("--output", default="runs/prmorl", help="folder for model.zip, progress.csv, front.json/png")
    train.add_argument("--evaluate", action="store_true", help="evaluate the front after training")
    _add_evaluation_arguments(train)
    _add_threads_argument(train)
    train.set_defaults(func=cmd_train)

    evaluate = commands.add_parser("evaluate", help="evaluate a saved model's Pareto front")
    evaluate.add_argument("model", help="model .zip")
    evaluate.add_argument("--dataset", help="dataset for the behaviour column B and the plot background")
    evaluate.add_argument("--seed", type=non_negative_int, default=0)
    evaluate.add_argument("--output", help="folder for front.json and front.png")
    _add_evaluation_arguments(evaluate)
    _add_threads_argument(evaluate)
    evaluate.set_defaults(func=cmd_evaluate)

    adapt = commands.add_parser("adapt", help="adapt w_bc per preference (Algorithm 2) and save the model")
    adapt.add_argument("model", help="model .zip")
    adapt.add_argument("--env")
    adapt.add_argument("--method", choices=["gradient", "oracle"], default="gradient")
    adapt.add_argument("--iterations", type=positive_int, default=3, help="iterations N of the gradient method")
    adapt.add_argument("--trajectories", type=at_least_two, default=10, help="trajectories K per preference (gradient)")
    adapt.add_argument("--divisions", type=positive_int)
    adapt.add_argument("--max-steps", type=positive_int)
    adapt.add_argument("--seed", type=non_negative_int, default=0)
    adapt.add_argument(
        "--diffusion-candidates",
        type=positive_int,
        default=ADAPTATION_CANDIDATES,
        help=f"candidate actions per state of the Diffusion policy while adapting (default {ADAPTATION_CANDIDATES})",
    )
    adapt.add_argument("--output", help="where to save the adapted model (default: overwrite MODEL)")
    _add_acting_range_argument(adapt)
    _add_threads_argument(adapt)
    adapt.set_defaults(func=cmd_adapt)

    export = commands.add_parser("export", help="write a saved model's acting as an ONNX graph (the onnx extra)")
    export.add_argument("model", help="model .zip")
    export.add_argument("--output", help="the .onnx file to write (default: MODEL with the suffix .onnx)")
    export.set_defaults(func=cmd_export)

    collect = commands.add_parser("collect", help="regenerate a D4MORL-style dataset from PGMORL policies")
    collect.add_argument("--env", default="MO-HalfCheetah-v2")
    collect.add_argument("--pgmorl", required=True, help="folder of EP_policy_*.pt, EP_env_params_*.pkl, objs.txt")
    collect.add_argument("--quality", choices=["expert", "amateur"], default="expert")
    collect.add_argument("--n-trajectories", type=positive_int, default=1000)
    collect.add_argument("--seed", type=non_negative_int, default=0)
    collect.add_argument("--output", required=True, help="the .h5 file to write")
    _add_threads_argument(collect)
    collect.set_defaults(func=cmd_collect)

    info = commands.add_parser("info", help="summarise a dataset")
    info.add_argument("dataset", nargs="?", default="embedded")
    info.add_argument("--env", help="the env the data belong to (a D4RL-style file that names none needs it for dt)")
    info.set_defaults(func=cmd_info)

    plot = commands.add_parser("plot", help="plot a front.json over a dataset's trajectory returns")
    plot.add_argument("result", help="front.json written by evaluate or train --evaluate")
    plot.add_argument("--dataset")
    plot.add_argument("--output", default="front.png")
    plot.set_defaults(func=cmd_plot)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        if hasattr(args, "threads"):
            args.torch_threads = configure_torch_threads(args.threads)
        args.func(args)
    except (CommandError, ValueError, ImportError) as error:  # ImportError: an optional extra that is missing
        if args.debug:
            raise
        print(f"sb3-prmorl {args.command}: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a file that cannot be read or written: the user's to fix, not a bug
        if args.debug:
            raise
        print(f"sb3-prmorl {args.command}: error: {_os_error_text(error)}", file=sys.stderr)
        return 2
    return 0


def _os_error_text(error: OSError) -> str:
    """``FILE: problem`` for an OS error, without the errno prefix."""
    problem = error.strerror or str(error)
    return f"{error.filename}: {problem}" if error.filename else problem


if __name__ == "__main__":
    sys.exit(main())
