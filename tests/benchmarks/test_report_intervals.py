"""The learning-curve report's section across datasets: Hv / B and the probability of improvement over BC(P),
with stratified bootstrap intervals, over the datasets BC(P) ran on."""

from __future__ import annotations

from curve_report import interval_lines


def _cell(dataset: str, method: str, seed: int, hv: float, eu: float, step: int = 10_000) -> dict:
    variant = "front" if method == "bcp" else "adapted"
    front = {"hypervolume": hv, "sparsity": 0.0, "expected_utility": eu, "expected_utility_max": eu}
    point = {"step": step, "train_seconds": 1.0, variant: front}
    return {"dataset": dataset, "method": method, "seed": seed, "label": method, "checkpoints": [point]}


BEHAVIOUR = {"halfcheetah-amateur": 100.0, "swimmer-amateur": 10.0, "halfcheetah-amateur-gapped": 50.0}


def _table(lines: list[str], title: str) -> list[str]:
    start = lines.index(title) + 4
    return lines[start : lines.index("", start)]


def test_a_method_ahead_on_every_run_has_improvement_one_and_its_hv_over_b() -> None:
    cells = []
    for seed in range(3):
        for dataset, b in (("halfcheetah-amateur", 100.0), ("swimmer-amateur", 10.0)):
            cells.append(_cell(dataset, "bcp", seed, hv=b * (1.0 + seed / 100), eu=1.0 + seed))
            # MSE: 1.1 B on every run, and more EU than every BC(P) run on swimmer, less on halfcheetah.
            eu = 10.0 if dataset == "swimmer-amateur" else 0.0
            cells.append(_cell(dataset, "mse", seed, hv=1.1 * b, eu=eu, step=20_000))
    lines = interval_lines(cells, {name: BEHAVIOUR[name] for name in ("halfcheetah-amateur", "swimmer-amateur")})
    rows = _table(lines, "### whole data: halfcheetah-amateur, swimmer-amateur")
    # BC(P): 1.00, 1.01 and 1.02 B on each dataset; a resample's mean lies between the smallest and the largest.
    label, steps, iqm, mean, *improvement = rows[0].strip("| ").split(" | ")
    assert (label, steps, improvement) == ("BC(P)", "10000", ["-", "-"])
    for interval in (iqm, mean):
        value, low, high = (float(x) for x in interval.replace("[", "").replace("]", "").replace(",", "").split())
        assert value == 1.01 and 1.0 <= low < value < high <= 1.02
    # Hv: ahead on every pair; EU: ahead on every swimmer pair, behind on every halfcheetah pair, so 0.5.
    ratios, improvement = "1.100 [1.100, 1.100]", "1.00 [1.00, 1.00] | 0.50 [0.50, 0.50]"
    assert rows[1] == f"| PRMORL MSE | 20000 | {ratios} | {ratios} | {improvement} |"


def test_a_method_missing_a_dataset_is_left_out_and_gap_variants_are_their_own_group() -> None:
    cells = []
    for seed in range(2):
        for dataset in BEHAVIOUR:
            cells.append(_cell(dataset, "bcp", seed, hv=BEHAVIOUR[dataset], eu=1.0))
        cells.append(_cell("halfcheetah-amateur", "cvae", seed, hv=100.0, eu=1.0))  # not on swimmer
        cells.append(_cell("halfcheetah-amateur-gapped", "mse", seed, hv=25.0 * (1 + seed), eu=float(seed)))
    cells.append(_cell("swimmer-amateur", "cvae", 0, hv=10.0, eu=1.0))  # one seed is too few
    lines = interval_lines(cells, BEHAVIOUR)
    whole = _table(lines, "### whole data: halfcheetah-amateur, swimmer-amateur")
    assert [row.split(" | ")[0] for row in whole] == ["| BC(P)"]
    gapped = _table(lines, "### preference-gap variants: halfcheetah-amateur-gapped")
    assert gapped[1].startswith("| PRMORL MSE | 10000 | 0.750 [0.500, 1.000] | 0.750 [0.500, 1.000] | 0.25 ")
