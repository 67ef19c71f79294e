"""Does a better-trained or differently-shaped network give advice that transfers better? Tuning folds only.

Issue 13's one unmet target is D2 (tympanotomy): the default NNFB's mean effectiveness over the six evaluation
classifiers must be at least ILP's + 0.05. The advice side (density terms, ensembles, thresholds, β, λ) was tuned
by ``benchmarks/tune_advice.py``; this script varies the *network* only — its width, its optimiser settings, early
stopping, and the training itself (input noise, mixup, label smoothing, class balancing) — and scores the
default NNFB (β 0.1, λ 0, C = 1, the experts' range) on the same tuning folds: each of the tuning novices (N02,
N05, N11; never the protocol's test novices N03, N04, N06, N07, N10) held out in turn, the protocol's own fold
code (:mod:`nnfb.evaluation.steps`). The six evaluation classifiers of a fold are trained once and score every
variant; no variant looks at them (nothing is fitted against the evaluation's classifiers). ILP is scored once
per fold, on the default bundle's forest, as the reference the target is measured against.

Every variant keeps the bundle format: one ReLU hidden layer (``W1, b1, W2, b2``), the hyper-parameters of
:class:`~nnfb.models.network.NetworkParams`. The training-only variants (noise, mixup, smoothing, balancing) are
written here, as a subclass of the trainer whose loop is the library's with one hook per batch; with every option
off it trains exactly the library's network (the script checks this on the first fold).

Rule for adopting a variant as the default: its mean effectiveness over D2's tuning folds must be at least the
default's + 0.02, and its mean over D1's tuning folds no lower than the default's − 0.005; among those that
qualify, the highest D2 mean. Otherwise the default stays.

Usage::

    nice -n 5 .venv/bin/python benchmarks/tune_network.py --data sample_data/tympanotomy.csv \\
        --out benchmarks/results/tune_network.json                           # D2 first (~2 min per variant)
    nice -n 5 .venv/bin/python benchmarks/tune_network.py --data sample_data/mastoidectomy.csv \\
        --variants default,<the D2 candidates> --out /tmp/tune_network_d1.json

It prints one JSON row per (variant, network seed, fold), then a summary table per variant and the rule's choice,
both over the ``--novices``' folds only (every row is saved); ``--merge`` adds earlier outputs' rows, and
``--variants ''`` trains nothing (the summary of merged rows).
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import json
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import torch  # noqa: E402
from torch import nn  # noqa: E402

from nnfb import FeedbackSettings, load_strokes  # noqa: E402
from nnfb.bundle import kinds as bundle_kinds  # noqa: E402
from nnfb.evaluation.parallel import limited_threads  # noqa: E402
from nnfb.evaluation.steps import (  # noqa: E402
    FoldOptions,
    score_targets,
    search_part,
    train_fold_classifiers,
    train_fold_models,
)
from nnfb.methods import get_method  # noqa: E402
from nnfb.models import mlp  # noqa: E402
from nnfb.models.network import NetworkParams, TrainedNetwork, held_out_summary, validation_split  # noqa: E402

# name -> (NetworkParams overrides, training options). Options: noise (std of Gaussian input noise, scaled units:
# every feature spans [0, 1]), mixup (Beta(α, α) mixing of pairs of strokes and their labels), smoothing (label
# smoothing ε), balance (class-weighted loss, each class weighing as much as the other), refit (train again on every
# stroke, the validation split included, for the epochs early stopping chose).
VARIANTS: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "default": ({}, {}),
    "hidden 240": ({"hidden_size": 240}, {}),
    "hidden 480": ({"hidden_size": 480}, {}),
    "hidden 60": ({"hidden_size": 60}, {}),
    "lr 1e-3 + patience 15 + 200 epochs": ({"learning_rate": 1e-3, "patience": 15, "max_epochs": 200}, {}),
    "patience 20 + 200 epochs": ({"patience": 20, "max_epochs": 200}, {}),
    "batch 64": ({"batch_size": 64}, {}),
    "batch 1024 + lr 1e-2": ({"batch_size": 1024, "learning_rate": 1e-2}, {}),
    "input noise 0.02": ({}, {"noise": 0.02}),
    "input noise 0.05": ({}, {"noise": 0.05}),
    "mixup 0.2": ({}, {"mixup": 0.2}),
    "mixup 0.4 + 120 epochs": ({"max_epochs": 120}, {"mixup": 0.4}),
    "mixup 0.4": ({}, {"mixup": 0.4}),
    "mixup 1 + 120 epochs": ({"max_epochs": 120}, {"mixup": 1.0}),
    "mixup 0.4 + 120 epochs + noise 0.01": ({"max_epochs": 120}, {"mixup": 0.4, "noise": 0.01}),
    "mixup 0.4 + 120 epochs + hidden 240": ({"max_epochs": 120, "hidden_size": 240}, {"mixup": 0.4}),
    "mixup 0.4 + 120 epochs + patience 12": ({"max_epochs": 120, "patience": 12}, {"mixup": 0.4}),
    "patience 3": ({"patience": 3}, {}),
    "at most 20 epochs": ({"max_epochs": 20}, {}),
    "refit on all strokes": ({}, {"refit": True}),
    "mixup 0.4 + refit on all strokes": ({}, {"mixup": 0.4, "refit": True}),
    "label smoothing 0.1": ({}, {"smoothing": 0.1}),
    "class balance": ({}, {"balance": True}),
    "validation 0.3": ({"validation_fraction": 0.3}, {}),
}


@dataclass(kw_only=True, eq=False)
class VariantNetwork(mlp.ExpertNetwork):
    """The library's trainer with the training options of :data:`VARIANTS` (all off: the library's network).

    The options change the training batches and the training loss only; early stopping and the temperature use
    the plain cross-entropy on the untouched validation split, as the library does. The trained network records
    the library's hyper-parameters only, so its bundle is an ordinary one.
    """

    noise: float = 0.0
    mixup: float = 0.0
    smoothing: float = 0.0
    balance: bool = False
    refit: bool = False

    def _fit(
        self, X: np.ndarray, y: np.ndarray, groups: np.ndarray | None, progress: Callable[[int, int], None] | None
    ) -> VariantNetwork:
        rng = np.random.default_rng(self.random_state)
        val_idx, train_idx, held = validation_split(y, groups, self.validation_fraction, rng)
        n_val = len(val_idx)
        generator = torch.Generator().manual_seed(int(rng.integers(2**31)))
        module = mlp._build(X.shape[1], self.hidden_size, generator)
        optimiser = mlp.Adam(module.parameters(), lr=self.learning_rate, weight_decay=self.weight_decay)
        loss_fn = nn.CrossEntropyLoss()
        counts = np.bincount(y[train_idx], minlength=2).astype(np.float32)
        weight = torch.from_numpy(counts.sum() / (2 * np.maximum(counts, 1))) if self.balance else None
        train_loss = nn.CrossEntropyLoss(weight=weight, label_smoothing=self.smoothing)
        X_train, y_train = torch.from_numpy(X[train_idx]), torch.from_numpy(y[train_idx])
        X_val, y_val = torch.from_numpy(X[val_idx]), torch.from_numpy(y[val_idx])
        # A second generator for the augmentations, so that the batches' order is the library's whatever they do.
        augment = torch.Generator().manual_seed(int(self.random_state) + 7919)
        mixing = np.random.default_rng([int(self.random_state), 7919])

        def epoch(module: nn.Module, optimiser: mlp.Adam, X_t: torch.Tensor, y_t: torch.Tensor) -> None:
            module.train()
            permutation = torch.randperm(len(X_t), generator=generator)
            for start in range(0, len(X_t), self.batch_size):
                batch = permutation[start : start + self.batch_size]
                xb, yb = X_t[batch], y_t[batch]
                if self.noise > 0:
                    xb = xb + self.noise * torch.randn(xb.shape, generator=augment)
                optimiser.zero_grad()
                if self.mixup > 0:
                    partner = torch.randperm(len(xb), generator=augment)
                    mix = float(mixing.beta(self.mixup, self.mixup))
                    logits = module(mix * xb + (1 - mix) * xb[partner])
                    loss = mix * train_loss(logits, yb) + (1 - mix) * train_loss(logits, yb[partner])
                elif weight is None and self.smoothing == 0:
                    loss = loss_fn(module(xb), yb)
                else:
                    loss = train_loss(module(xb), yb)
                loss.backward()
                optimiser.step()

        best_loss, best_state, stale, best_epoch = np.inf, copy.deepcopy(module.state_dict()), 0, 0
        self.n_epochs_ = 0
        for _epoch in range(self.max_epochs):
            epoch(module, optimiser, X_train, y_train)
            self.n_epochs_ += 1
            if n_val == 0:
                best_state = copy.deepcopy(module.state_dict())
                continue
            module.eval()
            with torch.no_grad():
                val_loss = float(loss_fn(module(X_val), y_val))
            if val_loss < best_loss - 1e-5:
                best_loss, best_state, stale, best_epoch = (
                    val_loss,
                    copy.deepcopy(module.state_dict()),
                    0,
                    self.n_epochs_,
                )
            else:
                stale += 1
                if stale >= self.patience:
                    break
        module.load_state_dict(best_state)
        module.eval()
        first, second = mlp._layers(module)
        W1, b1, W2, b2 = (
            t.detach().numpy().astype(np.float64) for t in (first.weight, first.bias, second.weight, second.bias)
        )
        params = {name: getattr(self, name) for name in NetworkParams.param_names()}
        untempered = TrainedNetwork(W1, b1, W2, b2, params=params, n_epochs=self.n_epochs_)
        summary = held_out_summary(untempered.decision_margin(X[val_idx]), y[val_idx], held)
        if self.refit and n_val and best_epoch:
            # Train again from a fresh start on every stroke, validation split included, for the epochs early
            # stopping chose; the temperature and the held-out figures stay those of the first network.
            module = mlp._build(X.shape[1], self.hidden_size, generator)
            optimiser = mlp.Adam(module.parameters(), lr=self.learning_rate, weight_decay=self.weight_decay)
            X_all, y_all = torch.from_numpy(X), torch.from_numpy(y)
            for _epoch in range(best_epoch):
                epoch(module, optimiser, X_all, y_all)
            module.eval()
            first, second = mlp._layers(module)
            W1, b1, W2, b2 = (
                t.detach().numpy().astype(np.float64) for t in (first.weight, first.bias, second.weight, second.bias)
            )
        self.network_ = TrainedNetwork(
            W1,
            b1,
            W2,
            b2,
            temperature=summary["temperature"],
            params=params,
            n_epochs=self.n_epochs_,
            validation=summary,
        )
        self.module_ = module
        self.n_features_in_ = X.shape[1]
        self.validation_loss_ = float(best_loss) if n_val else None
        return self


@contextlib.contextmanager
def network_trainer(options: dict[str, Any], seed_offset: int = 0) -> Iterator[None]:
    """Train the bundles' network with :class:`VariantNetwork` and ``options`` while the block runs (its seed the
    fold's + ``seed_offset``: another initialisation, split and batch order of the same variant)."""
    kind = bundle_kinds.MODEL_KINDS["nn"]

    def train(X, y, params, random_state, groups=None, progress=None):  # the signature of ModelKind.train
        seed = int(random_state) + seed_offset
        network = VariantNetwork(**{**params, **options, "random_state": seed})
        return network.fit(X, y, groups).network_

    bundle_kinds.MODEL_KINDS["nn"] = replace(kind, train=train)
    try:
        yield
    finally:
        bundle_kinds.MODEL_KINDS["nn"] = kind


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", nargs="+", default=["sample_data/tympanotomy.csv", "sample_data/mastoidectomy.csv"])
    ap.add_argument("--novices", default="N02,N05,N11", help="tuning novices (never the protocol's test novices)")
    ap.add_argument(
        "--variants", default=",".join(VARIANTS), help="comma-separated names of VARIANTS ('': only --merge's rows)"
    )
    ap.add_argument("--seeds", default="0", help="network seed offsets; each variant is trained once per offset")
    ap.add_argument("--merge", nargs="*", default=[], help="earlier outputs whose rows join this one's")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    seeds = [int(v) for v in args.seeds.split(",")]
    names = [v.strip() for v in args.variants.split(",") if v.strip()]
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        ap.error(f"unknown variant {unknown[0]!r}; choose from {list(VARIANTS)}")
    rows: list[dict[str, Any]] = []
    for earlier in args.merge:
        rows += json.loads(Path(earlier).read_text(encoding="utf-8"))["rows"]
    options = FoldOptions(settings=FeedbackSettings(max_changes=1), latency_strokes=0)
    novices = args.novices.split(",")
    for path in args.data if names else []:
        table = load_strokes(ROOT / path, require_labels=True)
        for novice in novices:
            with limited_threads(1):
                classifiers = train_fold_classifiers(table, novice, options)
                for name in names:
                    for offset in seeds:
                        rows += run_variant(table, novice, name, offset, options, classifiers, Path(path).stem)
    scored = [r for r in rows if r["novice"] in novices]  # the summary and the rule: the --novices' folds only
    for line in summary(scored):
        print(line)
    choice = choose(scored)
    print("chosen:", json.dumps(choice))
    if args.out:
        Path(args.out).write_text(json.dumps({"rows": rows, "chosen": choice}, indent=1) + "\n", encoding="utf-8")


_checked: list[bool] = []


def run_variant(
    table: Any, novice: str, name: str, offset: int, options: FoldOptions, classifiers: Any, data: str
) -> list[dict[str, Any]]:
    """One variant (network seed offset ``offset``) on one fold: its bundle, NNFB's targets scored by the fold's
    classifiers (and ILP's, for the default at offset 0)."""
    nnfb, ilp = get_method("nnfb"), get_method("ilp")
    overrides, training = VARIANTS[name]
    fold_options = replace(options, model_params={"nn": overrides})
    started = time.perf_counter()
    methods = [nnfb, ilp] if (name, offset) == ("default", 0) else [nnfb]
    if (name, offset) == ("default", 0):  # the library's own trainer
        models = train_fold_models(table, novice, methods, fold_options)
        if not _checked:  # the variant trainer with every option off is the library's, bit for bit
            with network_trainer({}):
                again = train_fold_models(table, novice, [nnfb], fold_options)
            mine, theirs = (b.model("nn").arrays() for b in (models.bundle, again.bundle))  # type: ignore[attr-defined]
            if not all(np.array_equal(mine[k], theirs[k]) for k in mine):
                raise SystemExit("VariantNetwork with every option off differs from ExpertNetwork")
            _checked.append(True)
    else:
        with network_trainer(training, offset):
            models = train_fold_models(table, novice, methods, fold_options)
    trained = time.perf_counter() - started
    network = models.bundle.model("nn")
    assert isinstance(network, TrainedNetwork)
    rows = []
    for method in methods:
        part = search_part(models, method, 0, models.n_evaluated)
        scores = score_targets(models, classifiers, method, [part], options)
        row = {
            "data": data,
            "novice": novice,
            "variant": name if method is nnfb else "ilp (reference)",
            "seed": offset,
            "mean": scores.mean_effectiveness,
            **scores.effectiveness,
            "own": scores.own_share_expert,
            "plausibility": scores.plausibility,
            "edge": scores.share_on_edge,
            "size": scores.median_change_iqr,
            "val_accuracy": (network.validation or {}).get("accuracy") if method is nnfb else None,
            "epochs": network.n_epochs if method is nnfb else None,
            "train_seconds": round(trained, 1),
        }
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def fold_means(rows: list[dict[str, Any]], data: str, variant: str) -> float | None:
    values = [r["mean"] for r in rows if r["data"] == data and r["variant"] == variant]
    return float(np.mean(values)) if values else None


def summary(rows: list[dict[str, Any]]) -> list[str]:
    """A markdown table: per variant, D2's mean, classifiers and change size, and D1's mean where measured."""
    out = [
        "| variant | D2 mean of 6 | Δ vs default | per seed | NB | KNN | RF | own | median change (IQR) | D1 mean of 6 | Δ |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    d2, d1 = "tympanotomy", "mastoidectomy"
    base2, base1 = fold_means(rows, d2, "default"), fold_means(rows, d1, "default")
    for variant in dict.fromkeys(r["variant"] for r in rows):
        at = [r for r in rows if r["data"] == d2 and r["variant"] == variant]
        m2, m1 = fold_means(rows, d2, variant), fold_means(rows, d1, variant)

        def avg(key: str, at: list[dict[str, Any]] = at) -> str:
            return f"{np.mean([r[key] for r in at]):.2f}" if at else "–"

        def delta(m: float | None, base: float | None) -> str:
            return "–" if m is None or base is None else f"{m - base:+.3f}"

        per_seed: dict[int, list[float]] = {}
        for r in at:
            per_seed.setdefault(r.get("seed", 0), []).append(r["mean"])
        seeds = " / ".join(f"{np.mean(v):.3f}" for _, v in sorted(per_seed.items())) if len(per_seed) > 1 else "–"
        out.append(
            f"| {variant} | {'–' if m2 is None else f'{m2:.3f}'} | {delta(m2, base2)} | {seeds} | {avg('NB')} | {avg('KNN')} | "
            f"{avg('RF')} | {avg('own')} | {avg('size')} | {'–' if m1 is None else f'{m1:.3f}'} | {delta(m1, base1)} |"
        )
    return out


def choose(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The rule of the module's docstring: +0.02 on D2's tuning folds, no loss (−0.005) on D1's; else default."""
    base2 = fold_means(rows, "tympanotomy", "default")
    base1 = fold_means(rows, "mastoidectomy", "default")
    if base2 is None:
        return {"variant": "default", "reason": "no default rows for D2"}
    qualified = []
    for variant in dict.fromkeys(r["variant"] for r in rows):
        if variant in ("default", "ilp (reference)"):
            continue
        m2, m1 = fold_means(rows, "tympanotomy", variant), fold_means(rows, "mastoidectomy", variant)
        if m2 is None or m2 < base2 + 0.02:
            continue
        if base1 is None or m1 is None:
            qualified.append((m2, variant, "D1 not measured yet"))
        elif m1 >= base1 - 0.005:
            qualified.append((m2, variant, "qualifies"))
    if not qualified:
        return {"variant": "default", "reason": "no variant gains +0.02 on D2's tuning folds without losing on D1"}
    m2, variant, reason = max(qualified)
    return {"variant": variant, "d2_mean": m2, "reason": reason}


if __name__ == "__main__":
    main()
