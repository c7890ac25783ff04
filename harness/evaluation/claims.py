"""``harness claims``: the paper's claims checked one by one on run directories, and REPRODUCTION.md.

The paper (its Tables 1 and 2 and the analysis of its Sec. 5.3) makes six claims that a
benchmark run can confirm or contradict; a seventh check isolates the data effect behind one of
them (O2O against O2O-M: the same network, one-occluder against multi-occluder data). Each is
written here as the paired comparisons it rests on, every one of the form "method ``a`` scores
higher than method ``b`` in ``metric`` on ``task`` of ``split``". A comparison is

- *confirmed* when the paired 95% bootstrap interval of ``a - b`` (over scenes, the same scenes
  drawn for both, :func:`harness.evaluation.metrics.paired_bootstrap`) lies above 0,
- *contradicted* when it lies below 0,
- *undecided* when it contains 0, and *not run* when the run lacks either method or the split.

A claim is confirmed when all its comparisons are, contradicted when any is, undecided otherwise
(the counts are printed beside it). The intervals are per comparison, with no correction for the
number of comparisons a claim makes: a reader who wants one should widen them.

Splits: the paper's "pushing" and "pulling" columns are the multi-occluder scenes of test shapes
of the training categories (scenarios/test.yaml, our ``test``); the "(novel)" columns are the
novel categories (scenarios/novel.yaml, our ``novel``). The paper's SMA table has one number per
task and names no split; its SMA comparisons are checked on every split given.

Each comparison is bootstrapped from the run's ``predictions.parquet`` and ``rollouts.parquet``
with its own random stream (scenario seed, split, task, metric, pair), so its interval can differ
from the same pair's in differences.md (which draws all pairs from one stream) in the last digit.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness import seeding
from harness.errors import HarnessError
from harness.evaluation import metrics
from harness.evaluation.leaderboard import Run, compare, read_run
from harness.evaluation.tables import _pct, resolution, sizing
from methods.curves import BUDGET
from methods.registry import METHODS


def _title(name: str) -> str:
    """A method's name in the paper's tables (the registry's title; the name itself for a plugin)."""
    return METHODS[name].title if name in METHODS else name


SPLITS = ("test", "novel")
"""Our names of the paper's two test splits (training categories' test shapes; novel categories)."""

TASKS = ("push", "pull")

PAPER_METHODS = ("w2a", "w2a_r", "o2o", "o2o_m", "ours_no_of", "ours_no_cl", "ours", "rrt_ca")
"""The paper's methods in its table order (their names: :data:`methods.registry.METHODS` titles)."""

LEARNED = ("w2a", "w2a_r", "o2o", "o2o_m", "ours_no_of", "ours_no_cl", "ours")

PAPER_AFFORDANCE: dict[str, dict[tuple[str, str], tuple[float, float]]] = {
    "w2a": {("push", "test"): (64.70, 52.97), ("push", "novel"): (62.80, 47.07),
            ("pull", "test"): (66.42, 37.59), ("pull", "novel"): (60.37, 40.73)},
    "w2a_r": {("push", "test"): (68.66, 71.31), ("push", "novel"): (64.86, 69.55),
              ("pull", "test"): (34.06, 72.56), ("pull", "novel"): (26.79, 73.79)},
    "o2o": {("push", "test"): (65.18, 77.07), ("push", "novel"): (59.04, 72.18),
            ("pull", "test"): (46.03, 74.06), ("pull", "novel"): (43.42, 73.56)},
    "o2o_m": {("push", "test"): (61.06, 67.82), ("push", "novel"): (67.43, 68.54),
              ("pull", "test"): (39.76, 66.42), ("pull", "novel"): (33.29, 61.47)},
    "ours_no_of": {("push", "test"): (64.28, 69.02), ("push", "novel"): (58.31, 66.94),
                   ("pull", "test"): (36.36, 67.19), ("pull", "novel"): (33.33, 64.30)},
    "ours_no_cl": {("push", "test"): (68.59, 74.02), ("push", "novel"): (64.70, 71.62),
                   ("pull", "test"): (65.74, 75.40), ("pull", "novel"): (55.25, 71.92)},
    "ours": {("push", "test"): (77.30, 86.11), ("push", "novel"): (76.11, 83.58),
             ("pull", "test"): (71.28, 75.96), ("pull", "novel"): (61.32, 75.18)},
}  # fmt: skip
"""The paper's Table 2: (F-score, AP) in % per method, task and split."""

PAPER_SMA: dict[str, dict[str, float]] = {
    "push": {"rrt_ca": 23.65, "w2a": 17.80, "o2o": 34.60, "o2o_m": 37.33, "w2a_r": 34.76,
             "ours_no_of": 39.43, "ours_no_cl": 36.63, "ours": 43.52},
    "pull": {"rrt_ca": 10.31, "w2a": 3.82, "o2o": 29.93, "o2o_m": 29.36, "w2a_r": 27.55,
             "ours_no_of": 33.19, "ours_no_cl": 28.02, "ours": 36.19},
}  # fmt: skip
"""The paper's Table 1: SMA in % per task (no split named)."""

VERDICTS = ("confirmed", "undecided", "contradicted", "not run")
"""What a comparison or a claim can come to."""


@dataclass(frozen=True)
class Comparison:
    """One paired comparison a claim rests on: ``a`` is claimed to score higher than ``b``."""

    a: str
    """The method claimed better (a registry name)."""
    b: str
    """The method claimed worse."""
    metric: str
    """``f_score``, ``ap`` or ``sma``."""
    task: str
    """``push`` or ``pull``."""
    split: str
    """``test`` or ``novel``."""

    def paper_delta(self) -> float | None:
        """The paper's ``a - b`` in points (None where the paper has no number)."""
        if self.metric == "sma":
            table = PAPER_SMA[self.task]
            return round(table[self.a] - table[self.b], 2) if self.a in table and self.b in table else None
        col = 0 if self.metric == "f_score" else 1
        pa, pb = PAPER_AFFORDANCE.get(self.a), PAPER_AFFORDANCE.get(self.b)
        if pa is None or pb is None:
            return None
        return round(pa[(self.task, self.split)][col] - pb[(self.task, self.split)][col], 2)


@dataclass(frozen=True)
class Claim:
    """A claim of the paper and the comparisons that decide it."""

    key: str
    """Short identifier (claims.json)."""
    text: str
    """The claim in a sentence, as this benchmark checks it."""
    source: str
    """Where the paper makes it."""
    comparisons: tuple[Comparison, ...]


Names = tuple[str, ...]


def _all(a: str, bs: Names, metrics_: Names, splits: Names) -> list[Comparison]:
    """``a`` above each of ``bs`` in every metric, task and split."""
    return [Comparison(a, b, m, t, s) for s in splits for t in TASKS for m in metrics_ for b in bs if b != a]


def _below(a: str, bs: Names, metrics_: Names, splits: Names) -> list[Comparison]:
    """``a`` below each of ``bs`` in every metric, task and split."""
    return [Comparison(b, a, m, t, s) for s in splits for t in TASKS for m in metrics_ for b in bs if b != a]


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "ours_best_novel",
        "Ours has the highest F-score and AP of the seven learned methods on novel push and pull.",
        "Table 2, (novel) columns; Sec. 5.3",
        tuple(_all("ours", LEARNED, ("f_score", "ap"), ("novel",))),
    ),
    Claim(
        "contrastive_learning",
        "Contrastive learning helps: Ours beats Ours w/o CL in F-score, AP and SMA.",
        "Tables 1 and 2; Sec. 5.3 (Ours w/o CL)",
        tuple(_all("ours", ("ours_no_cl",), ("f_score", "ap", "sma"), SPLITS)),
    ),
    Claim(
        "occlusion_field",
        "The occlusion field helps: Ours beats Ours w/o OF in F-score, AP and SMA.",
        "Tables 1 and 2; Sec. 5.3 (Ours w/o OF)",
        tuple(_all("ours", ("ours_no_of",), ("f_score", "ap", "sma"), SPLITS)),
    ),
    Claim(
        "one_occluder_training",
        "Training on one-occluder scenes (Ours) beats training O2O on multi-occluder scenes (O2O-M) "
        "with as many interactions, in F-score, AP and SMA.",
        "Tables 1 and 2; Sec. 5.3 (O2O-M)",
        tuple(_all("ours", ("o2o_m",), ("f_score", "ap", "sma"), SPLITS)),
    ),
    Claim(
        "one_occluder_data",
        "With the same network, one-occluder data beats multi-occluder data: O2O beats O2O-M in AP "
        "(the paper's F-scores of the two are mixed, so only AP is claimed).",
        "Table 2 (O2O and O2O-M rows)",
        tuple(_all("o2o", ("o2o_m",), ("ap",), SPLITS)),
    ),
    Claim(
        "affordance_beats_planner",
        "The robot-aware affordance methods (all but W2A) beat the planner RRT-CA in SMA.",
        "Table 1; Sec. 5.3 (RRT-CA)",
        tuple(_below("rrt_ca", tuple(m for m in LEARNED if m != "w2a"), ("sma",), SPLITS)),
    ),
    Claim(
        "flying_gripper_worst",
        "W2A, trained with a flying gripper, is the worst: lowest AP of the learned methods and "
        "lowest SMA of all.",
        "Tables 1 and 2; Sec. 5.3 (W2A)",
        tuple(
            _below("w2a", LEARNED, ("ap",), SPLITS) + _below("w2a", (*LEARNED, "rrt_ca"), ("sma",), SPLITS)
        ),
    ),
)
"""The paper's claims this benchmark checks (the reference issue lists them)."""


def paired(
    run: Run, a: str, b: str, task: str, metric: str, rng: np.random.Generator, *, n: int
) -> dict[str, Any] | None:
    """``a - b`` in ``metric`` on ``task`` of one run, bootstrapped over the scenes both are defined on."""
    return compare([(None, run)], [(None, run)], a, b, task, metric, rng, n=n)


def seeds_of(runs: list[Run], name: str, task: str) -> list[tuple[int | None, Run]]:
    """(training seed, run) of every seed of ``name`` on ``task`` among ``runs``, by seed; a method without
    a checkpoint (seed None) once, from the first run that has it; a seed twice: its first run."""
    from harness.evaluation.leaderboard import train_seed

    found: dict[int | None, Run] = {}
    for run in runs:
        m = run.results["metrics"].get(name, {}).get(task)
        if m is None or m.get("missing"):
            continue
        found.setdefault(train_seed(run, name, task), run)
    return sorted(found.items(), key=lambda kv: (kv[0] is not None, kv[0] or 0))


def _per_seed_pairs(side_a, side_b):
    """The single-seed comparisons behind one over seeds: seed with seed where both sides have it, each
    seed of one side with the other's only run where that side has no checkpoint (RRT-CA)."""
    if side_b and side_b[0][0] is None:
        return [(k, [(k, r)], side_b) for k, r in side_a]
    if side_a and side_a[0][0] is None:
        return [(k, side_a, [(k, r)]) for k, r in side_b]
    b = dict(side_b)
    return [(k, [(k, r)], [(k, b[k])]) for k, r in side_a if k in b]


def verdict_of(d: dict[str, Any] | None) -> str:
    """A comparison's verdict from its paired difference (``a - b``)."""
    if d is None or not d.get("ci"):
        return "not run"
    lo, hi = d["ci"]
    return "confirmed" if lo > 0 else "contradicted" if hi < 0 else "undecided"


def claim_verdict(verdicts: list[str]) -> str:
    """A claim's verdict from its comparisons': all confirmed, any contradicted, else undecided."""
    if not verdicts or all(v == "not run" for v in verdicts):
        return "not run"
    if "contradicted" in verdicts:
        return "contradicted"
    return "confirmed" if all(v == "confirmed" for v in verdicts) else "undecided"


def check(runs: dict[str, Run | list[Run]], bootstrap: dict[str, int]) -> dict[str, Any]:
    """Every claim's comparisons on the runs given per split (``{"test": Run or [Run, ...], ...}``: several
    runs of a split are its training seeds), each bootstrapped with that split's ``bootstrap``
    resamples (its scenario's ``evaluation.bootstrap``).

    Each comparison is decided over the seeds both methods have (:func:`compare`); beside it, how each
    seed alone decides it (``per_seed``), and each claim's verdict with Holm's correction over its
    comparisons (``holm_verdict``) and per seed (``per_seed_verdicts``).
    """
    unknown = sorted(set(runs) - set(SPLITS))
    if unknown:
        raise HarnessError(f"unknown split(s) {', '.join(unknown)}: the splits are {', '.join(SPLITS)}")
    lists = {split: found if isinstance(found, list) else [found] for split, found in runs.items()}
    out: dict[str, Any] = {"claims": []}
    for claim in CLAIMS:
        found = []
        for c in claim.comparisons:
            members = lists.get(c.split)
            d, per_seed, seeds, calibrated = None, [], [[], []], None
            if members:
                seed = int(members[0].results["scenario"]["seed"])
                stream = f"claims/{c.split}/{c.task}/{c.metric}/{c.a}/{c.b}"
                side_a, side_b = seeds_of(members, c.a, c.task), seeds_of(members, c.b, c.task)
                seeds = [[k for k, _ in side_a], [k for k, _ in side_b]]
                d = compare(side_a, side_b, c.a, c.b, c.task, c.metric, seeding.rng(seed, stream),
                            n=bootstrap[c.split])  # fmt: skip
                if c.metric == "f_score":  # the same comparison at each checkpoint's calibrated threshold
                    rng = seeding.rng(seed, f"{stream}/calibrated")
                    calibrated = compare(side_a, side_b, c.a, c.b, c.task, "f_cal", rng, n=bootstrap[c.split])
                if len(side_a) > 1 or len(side_b) > 1:
                    for k, one_a, one_b in _per_seed_pairs(side_a, side_b):
                        rng = seeding.rng(seed, f"{stream}/seed{k}")
                        e = compare(one_a, one_b, c.a, c.b, c.task, c.metric, rng, n=bootstrap[c.split])
                        e = e or {}
                        one = {"seed": k, "delta": e.get("delta"), "ci": e.get("ci")}
                        per_seed.append({**one, "verdict": verdict_of(e or None)})
            found.append(
                {
                    "a": c.a,
                    "b": c.b,
                    "metric": c.metric,
                    "task": c.task,
                    "split": c.split,
                    "paper_delta": c.paper_delta(),
                    "delta": None if d is None else d["delta"],
                    "ci": None if d is None else d["ci"],
                    "p": None if d is None else d.get("p"),
                    "scenes": None if d is None else d["scenes"],
                    "seeds": seeds,
                    "verdict": verdict_of(d),
                    "per_seed": per_seed,
                    # F comparisons: the verdict at the calibrated thresholds (None without them).
                    "calibrated": None
                    if calibrated is None
                    else {
                        "delta": calibrated["delta"],
                        "ci": calibrated["ci"],
                        "verdict": verdict_of(calibrated),
                    },
                }
            )
        verdicts = [f["verdict"] for f in found]
        kept = metrics.holm([f["p"] if f["verdict"] != "not run" else None for f in found])
        holm_verdicts = [
            f["verdict"] if f["verdict"] == "not run" else (f["verdict"] if keep else "undecided")
            for f, keep in zip(found, kept, strict=True)
        ]
        by_seed: dict[str, list[str]] = {}
        for f in found:
            for one in f["per_seed"]:
                by_seed.setdefault(str(one["seed"]), []).append(one["verdict"])
        out["claims"].append(
            {
                "key": claim.key,
                "text": claim.text,
                "source": claim.source,
                "verdict": claim_verdict(verdicts),
                "counts": {v: verdicts.count(v) for v in VERDICTS},
                "holm_verdict": claim_verdict(holm_verdicts),
                "per_seed_verdicts": {k: claim_verdict(v) for k, v in sorted(by_seed.items())},
                # Point estimates on the paper's side of 0, intervals aside: how an undecided claim leans.
                "paper_direction": sum(1 for f in found if f["delta"] is not None and f["delta"] > 0),
                "comparisons": found,
            }
        )
    return out


def _pct_ci(m: dict[str, Any] | None, key: str) -> str:
    """``m[key]`` in % with its interval ``m[key + "_ci"]`` (a run's metrics entry)."""
    return _pct(m.get(key), m.get(f"{key}_ci")) if m else "–"


def _provenance(split: str, run: Run) -> list[str]:
    res = run.results
    sc = res["scenario"]
    lines = [
        f"- **{split}**: `{run.directory}`: scenario `{sc['name']}` v{sc['version']} ({sc['file']}), seed "
        f"{sc['seed']}, world version {sc.get('world_version')}, {sc['scenes']} scenes, git "
        f"{str(res.get('git', '?'))[:12]}, command `{res.get('command', '?')}`. Widest paired AP half-width: "
        f"{resolution(res)}."
    ]
    needed = sizing(res)
    if needed:
        lines.append(f"  - Wider than the reference's ±3 points: {needed} (1/sqrt(n) estimate).")
    return lines


def _checkpoints(runs: dict[str, Run]) -> dict[tuple[str, str], dict[str, Any]]:
    """Every (method, task) checkpoint entry the runs record (the first run's where several do)."""
    found: dict[tuple[str, str], dict[str, Any]] = {}
    for run in (r for runs_ in runs.values() for r in (runs_ if isinstance(runs_, list) else [runs_])):
        for name, per_task in run.results.get("checkpoints", {}).items():
            if name == "directory" or not isinstance(per_task, dict):
                continue
            for task, ck in per_task.items():
                if isinstance(ck, dict):
                    found.setdefault((name, task), ck)
    return found


def _training(runs: dict[str, Run]) -> list[str]:
    """One line per (method, task) checkpoint: profile, iterations, samples, data, validation AP."""
    lines = []
    for (name, task), ck in _checkpoints(runs).items():
        val = ck.get("val_ap") or []
        cells = [
            _title(name),
            task,
            ck.get("profile", "?"),
            ck.get("iterations", "?"),
            (ck.get("data_info") or {}).get("n_train", "?"),
            ", ".join(ck.get("data", []) or []) or "–",
            _pct(val[-1] if val else None),
            f"`{str(ck.get('sha256', ''))[:12]}`",
        ]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    if not lines:
        return ["No checkpoint information in the runs."]
    return [
        "| method | task | profile | iterations | training samples | data | last validation AP | sha256 |",
        "|---|---|---|---|---|---|---|---|",
        *lines,
    ]


def _budget() -> list[str]:
    """What the learning curves decided, in a sentence (the checkpoints' budget comes from there)."""
    from harness.provenance import ROOT

    path = ROOT / BUDGET
    if not path.is_file():
        return [f"No learning curves (`{BUDGET}`): the budget was not chosen by measurement."]
    b = json.loads(path.read_text())
    gains = "; ".join(
        f"{key}: " + ", ".join(f"{step} {100 * g:+.1f}" for step, g in per.items())
        for key, per in (b.get("gain_per_doubling") or {}).items()
    )
    if not b.get("decided"):
        state = f"not decided ({b.get('runs_finished')} runs finished)"
    else:
        state = "decided" if b.get("reference_grid") else "decided on a grid smaller than the reference one"
    how = "the first doubling that added under 1 AP point" if b.get("flattened") else "the largest measured"
    return [
        f"Budget ({BUDGET}, {state}): {b.get('budget_iterations')} iterations of 30 samples, {how}, on the "
        f"grid {', '.join(b.get('methods', []))} x {', '.join(b.get('tasks', []))} x seeds "
        f"{', '.join(str(s) for s in b.get('seeds', []))}. Validation AP gained per doubling, in points: "
        f"{gains or '–'}. The paper trained 100 epochs."
    ]


NOISE = "results/reference/noise/spread.csv"
"""The training-noise study's spread table (``harness noise``), read into the Training section."""


def _noise() -> list[str]:
    """How far runs of one method land apart (the noise study), in a sentence, or nothing without it."""
    import pandas as pd

    from harness.provenance import ROOT

    path = ROOT / NOISE
    if not path.is_file():
        return []
    table = pd.read_csv(path)
    table = table[(table["threads"] == 1) & table["ap_sd"].notna()]
    cells = [
        f"{_title(r.method)} {r.task} {r.weights} on {r.set} {100 * r.ap_sd:.1f}"
        for r in table.sort_values(["method", "weights", "set"]).itertuples(index=False)
    ]
    return [
        "Training noise ([noise/noise.md](noise/noise.md), `harness noise`): between-run sd of AP in "
        f"points over {int(table['runs'].max())} seeds, {'; '.join(cells)}. A verdict below rests on the "
        "checkpoints of the Runs above: where each method has one seed, another seed can move a difference "
        "by that much."
    ]


def _data(runs: dict[str, Run]) -> list[str]:
    """One line per dataset the checkpoints trained on, from its manifest where it is on this disk."""
    from harness.provenance import ROOT

    dirs = sorted({d for ck in _checkpoints(runs).values() for d in ck.get("data", []) or []})
    lines = []
    for d in dirs:
        path = Path(d) if Path(d).is_absolute() else ROOT / d
        if not (path / "manifest.json").is_file():
            lines.append(f"| `{d}` | not on this disk | | | | |")
            continue
        m = json.loads((path / "manifest.json").read_text())
        c, q = m.get("counts", {}), m.get("quotas", {})
        agent = "flying gripper" if m.get("gripper") else "Panda at R"
        cells = [
            f"`{d}`",
            f"{m.get('scenario_file', '?')}, {m.get('task', '?')}, {agent}",
            f"{c.get('successes', '?')} / {q.get('successes', '?')}",
            f"{c.get('failures', '?')} / {q.get('failures', '?')}",
            c.get("records", "?"),
            m.get("units_done", "?"),
        ]
        if m.get("limit"):
            cells[1] += f"; stopped at {m['limit']} anchors (--limit)"
        lines.append("| " + " | ".join(str(x) for x in cells) + " |")
    if not lines:
        return ["No dataset named by the checkpoints."]
    return [
        "| dataset | scenario, task, agent | successes / quota | failures / quota | records | scenes |",
        "|---|---|---|---|---|---|",
        *lines,
    ]


def _merged_metrics(runs: list[Run], task: str) -> dict[str, dict[str, Any]]:
    """Each method's metrics on ``task`` over the runs of a split: one run's own, or the mean over the
    training seeds the runs hold, with the seed-and-scene interval (the leaderboard's rows)."""
    from harness.evaluation.leaderboard import _rows

    found: dict[str, dict[str, Any]] = {}
    for row in _rows(runs, task):
        found.setdefault(row["name"], {**row["metrics"], "seeds": [m["seed"] for m in row["members"]]})
    return found


def _seed_cells(c: dict[str, Any]) -> str:
    return ", ".join(f"s{k}: {v}" for k, v in c["per_seed_verdicts"].items()) or "– (one seed)"


def _calibrated_cell(f: dict[str, Any]) -> str:
    """An F comparison read at each checkpoint's calibrated threshold: its difference and whether its
    verdict agrees with F at 0.5's ("–" for other metrics or without thresholds)."""
    cal = f.get("calibrated")
    if not cal or cal["delta"] is None:
        return "–"
    ci = f" [{100 * cal['ci'][0]:+.1f}, {100 * cal['ci'][1]:+.1f}]" if cal.get("ci") else ""
    agrees = "agrees" if cal["verdict"] == f["verdict"] else f"differs: {cal['verdict']}"
    return f"{100 * cal['delta']:+.2f}{ci}, {agrees}"


def render(runs: dict[str, Run | list[Run]], checked: dict[str, Any], command: str) -> str:
    """REPRODUCTION.md: our numbers beside the paper's, then the verdict of every claim."""
    runs = {split: found if isinstance(found, list) else [found] for split, found in runs.items()}
    merged = {split: {t: _merged_metrics(found, t) for t in TASKS} for split, found in runs.items()}
    several = any(len(found) > 1 for found in runs.values())
    parts = [
        "# Reproduction: the paper's tables and claims on this benchmark",
        "",
        f"Generated by `{command}`; never edited by hand. Values in %, 95% bootstrap intervals over scenes "
        "in brackets. Our scenes, assets and simulator are not the paper's, so compare orderings and "
        "margins, not raw values. Each comparison is bootstrapped with its own random stream, so its "
        "interval can differ from the same pair's in a run's differences.md in the last digit.",
        "",
        "## Runs",
        "",
    ]
    for split in SPLITS:
        if split in runs:
            for run in runs[split]:
                parts += _provenance(split, run)
        else:
            parts.append(f"- **{split}**: not given; its comparisons are *not run*.")
    parts += ["", "## Data", "", *_data(runs), "", "## Training", "", *_budget(), "", *_training(runs), ""]
    noise = _noise()
    if noise:
        parts += [*noise, ""]
    for split in SPLITS:
        title = "test shapes of the training categories" if split == "test" else "novel categories"
        parts += [
            f"## F-score / AP beside the paper's Table 2: {split} ({title})",
            "",
            "| method | push: paper F / AP | push: ours F | push: ours AP | pull: paper F / AP "
            "| pull: ours F | pull: ours AP |",
            "|---|---|---|---|---|---|---|",
        ]
        for name in LEARNED:
            cells = []
            for t in TASKS:
                f, ap = PAPER_AFFORDANCE[name][(t, split)]
                m = merged[split][t].get(name) if split in runs else None
                cells += [f"{f:.2f} / {ap:.2f}", _pct_ci(m, "f_score"), _pct_ci(m, "ap")]
            parts.append(f"| {_title(name)} | " + " | ".join(cells) + " |")
        parts.append("")
    parts += [
        "## SMA beside the paper's Table 1 (the paper names no split)",
        "",
        "| method | push: paper | push: ours test | push: ours novel | pull: paper | pull: ours test "
        "| pull: ours novel |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in PAPER_METHODS:
        cells = []
        for t in TASKS:
            cells.append(f"{PAPER_SMA[t][name]:.2f}")
            for split in SPLITS:
                m = merged[split][t].get(name) if split in runs else None
                cells.append(_pct_ci(m, "sma"))
        parts.append(f"| {_title(name)} | " + " | ".join(cells) + " |")
    parts += [
        "",
        "## The claims",
        "",
        "A comparison is *confirmed* when the paired 95% interval of the difference lies above 0, "
        "*contradicted* when it lies below, *undecided* otherwise; a claim is confirmed when all its "
        "comparisons are and contradicted when any is: the verdict, with no correction for the number "
        "of comparisons. *With Holm's correction*: the same rule after Holm's step-down correction of "
        "the claim's comparisons (bootstrap p-values, family-wise 5%): a comparison it does not keep "
        "counts as undecided.",
        "",
        "*Point estimate on the paper's side* counts the comparisons whose difference is above 0, "
        "whatever its interval: how an undecided claim leans.",
        *(
            [
                "",
                "Where a split has runs of several training seeds, each comparison is decided over the "
                "seeds both methods have (mean over seeds, 95% interval from a bootstrap over seeds and "
                "scenes, seed paired with seed); *each seed alone* is the verdict the claim would get "
                "from that seed's runs, so a reader sees which verdicts hold across seeds.",
            ]
            if several
            else []
        ),
        "",
        "| claim | verdict | confirmed | undecided | contradicted | not run "
        "| point estimate on the paper's side | with Holm's correction | each seed alone |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in checked["claims"]:
        n = c["counts"]
        run = len(c["comparisons"]) - n["not run"]
        cells = [
            c["text"],
            f"**{c['verdict']}**",
            *(n[v] for v in VERDICTS),
            f"{c['paper_direction']} of {run}",
            c["holm_verdict"],
            _seed_cells(c),
        ]
        parts.append("| " + " | ".join(str(x) for x in cells) + " |")
    names = {"f_score": "F", "ap": "AP", "sma": "SMA"}
    # The calibrated column appears once any checkpoint of the runs keeps its validation threshold.
    calibrated_any = any(f.get("calibrated") for c in checked["claims"] for f in c["comparisons"])
    for c in checked["claims"]:
        parts += [
            "",
            f"### {c['text']}",
            "",
            f"Verdict: **{c['verdict']}**. Source: {c['source']}.",
            "",
            "| comparison | split | task | metric | paper a − b | ours a − b [95%] | scenes | seeds "
            "| verdict | each seed alone |" + (" F at val. thresholds |" if calibrated_any else ""),
            "|---|---|---|---|---|---|---|---|---|---|" + ("---|" if calibrated_any else ""),
        ]
        for f in c["comparisons"]:
            ours = "–"
            if f["delta"] is not None:
                ours = f"{100 * f['delta']:+.2f}"
                if f["ci"]:
                    ours += f" [{100 * f['ci'][0]:+.1f}, {100 * f['ci'][1]:+.1f}]"
            paper = "–" if f["paper_delta"] is None else f"{f['paper_delta']:+.2f}"
            pair = f"{_title(f['a'])} − {_title(f['b'])}"
            cells = [
                pair,
                f["split"],
                f["task"],
                names[f["metric"]],
                paper,
                ours,
                f["scenes"] or "–",
                " / ".join(str(len([k for k in side if k is not None]) or "–") for side in f["seeds"])
                if f["seeds"][0] or f["seeds"][1]
                else "–",
                f["verdict"],
                ", ".join(f"s{one['seed']}: {one['verdict']}" for one in f["per_seed"]) or "–",
            ]
            if calibrated_any:
                cells.append(_calibrated_cell(f))
            parts.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(parts) + "\n"


def write(runs: dict[str, str | Path | list[str | Path]], out: str | Path, command: str) -> dict[str, Any]:
    """Check the claims on the run directories given per split (one, or one per training seed, the
    first holding every method); write ``out`` and claims.json beside it."""
    if not runs:
        raise HarnessError("no run directory given: pass --test DIR and/or --novel DIR (harness run --out)")
    from harness.evaluation.leaderboard import group_runs
    from harness.evaluation.report import open_run

    lists = {split: ds if isinstance(ds, list) else [ds] for split, ds in runs.items()}
    read = {split: [read_run(d) for d in ds] for split, ds in lists.items()}
    for found in read.values():
        if len(group_runs(found)) > 1:
            raise HarnessError(f"{found[0].directory}: the runs of one split must be runs of one benchmark")
    bootstrap = {split: open_run(ds[0])[2].evaluation.bootstrap for split, ds in lists.items()}
    checked = check(read, bootstrap)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(render(read, checked, command))
    (out.parent / "claims.json").write_text(json.dumps(checked, indent=1) + "\n")
    return checked
