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
from nnfb.evaluation import steps  # noqa: E402  (the protocol's own fold steps)
from nnfb.evaluation.parallel import limited_threads  # noqa: E402
from nnfb.methods import get_method  # noqa: E402
from nnfb.models import mlp  # noqa: E402
from nnfb.models.network import NetworkParams, TrainedNetwork, validation_split  # noqa: E402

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

    The options change the training batches' loss only (:meth:`_batch_loss`, the library trainer's step for it);
    early stopping and the temperature use the plain cross-entropy on the untouched validation split, as the
    library does. The trained network records the library's hyper-parameters only, so its bundle is an ordinary one.
    """

    noise: float = 0.0
    mixup: float = 0.0
    smoothing: float = 0.0
    balance: bool = False
    refit: bool = False

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The library's hyper-parameters only: what the bundle records."""
        return {name: getattr(self, name) for name in NetworkParams.param_names()}

    def _fit(
        self, X: np.ndarray, y: np.ndarray, groups: np.ndarray | None, progress: Callable[[int, int], None] | None
    ) -> VariantNetwork:
        # The library's own split (the same seeded draw as its _fit's first), for the class weights.
        _, train_idx, _ = validation_split(
            y, groups, self.validation_fraction, np.random.default_rng(self.random_state)
        )
        counts = np.bincount(y[train_idx], minlength=2).astype(np.float32)
        weight = torch.from_numpy(counts.sum() / (2 * np.maximum(counts, 1))) if self.balance else None
        self._train_loss = nn.CrossEntropyLoss(weight=weight, label_smoothing=self.smoothing)
        self._plain = weight is None and self.smoothing == 0
        # Generators of their own for the augmentations, so that the batches' order is the library's whatever they do.
        self._augment = torch.Generator().manual_seed(int(self.random_state) + 7919)
        self._mixing = np.random.default_rng([int(self.random_state), 7919])
        super()._fit(X, y, groups, progress)
        if self.refit and self.validation_loss_ is not None and self.best_epoch_:
            # Train again from a fresh start on every stroke, validation split included, for the epochs early
            # stopping chose (the shuffling generator goes on where training left it); the temperature and the
            # held-out figures stay those of the first network.
            module = mlp.build_module(X.shape[1], self.hidden_size, self._generator)
            optimiser = mlp.Adam(module.parameters(), lr=self.learning_rate, weight_decay=self.weight_decay)
            X_all, y_all = torch.from_numpy(X), torch.from_numpy(y)
            for _epoch in range(self.best_epoch_):
                self._train_epoch(module, optimiser, X_all, y_all, self._generator)
            module.eval()
            W1, b1, W2, b2 = mlp.weights_of(module)
            self.network_ = replace(self.network_, W1=W1, b1=b1, W2=W2, b2=b2)
            self.module_ = module
        return self

    def _train_epoch(
        self, module: nn.Module, optimiser: mlp.Adam, X: torch.Tensor, y: torch.Tensor, generator: torch.Generator
    ) -> None:
        self._generator = generator  # the library's shuffling generator, for the refit
        super()._train_epoch(module, optimiser, X, y, generator)

    def _batch_loss(self, module: nn.Module, X: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        if self.noise > 0:
            X = X + self.noise * torch.randn(X.shape, generator=self._augment)
        if self.mixup > 0:
            partner = torch.randperm(len(X), generator=self._augment)
            mix = float(self._mixing.beta(self.mixup, self.mixup))
            logits = module(mix * X + (1 - mix) * X[partner])
            return mix * self._train_loss(logits, y) + (1 - mix) * self._train_loss(logits, y[partner])
        return super()._batch_loss(module, X, y) if self._plain else self._train_loss(module(X), y)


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
    options = steps.FoldOptions(settings=FeedbackSettings(max_changes=1), latency_strokes=0)
    novices = args.novices.split(",")
    for path in args.data if names else []:
        table = load_strokes(ROOT / path, require_labels=True)
        for novice in novices:
            with limited_threads(1):
                classifiers = steps.train_fold_classifiers(table, novice, options)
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
    table: Any, novice: str, name: str, offset: int, options: steps.FoldOptions, classifiers: Any, data: str
) -> list[dict[str, Any]]:
    """One variant (network seed offset ``offset``) on one fold: its bundle, NNFB's targets scored by the fold's
    classifiers (and ILP's, for the default at offset 0)."""
    nnfb, ilp = get_method("nnfb"), get_method("ilp")
    overrides, training = VARIANTS[name]
    fold_options = replace(options, model_params={"nn": overrides})
    started = time.perf_counter()
    methods = [nnfb, ilp] if (name, offset) == ("default", 0) else [nnfb]
    if (name, offset) == ("default", 0):  # the library's own trainer
        models = steps.train_fold_models(table, novice, methods, fold_options)
        if not _checked:  # the variant trainer with every option off is the library's, bit for bit
            with network_trainer({}):
                again = steps.train_fold_models(table, novice, [nnfb], fold_options)
            mine, theirs = (b.model("nn").arrays() for b in (models.bundle, again.bundle))  # type: ignore[attr-defined]
            if not all(np.array_equal(mine[k], theirs[k]) for k in mine):
                raise SystemExit("VariantNetwork with every option off differs from ExpertNetwork")
            _checked.append(True)
    else:
        with network_trainer(training, offset):
            models = steps.train_fold_models(table, novice, methods, fold_options)
    trained = time.perf_counter() - started
    network = models.bundle.model("nn")
    assert isinstance(network, TrainedNetwork)
    rows = []
    for method in methods:
        part = steps.search_part(models, method, 0, models.n_evaluated)
        scores = steps.score_targets(models, classifiers, method, [part], options)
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
