"""The records of a feedback run: scaled targets turned into what an educator reads.

:class:`RecordWriter` gives every searched stroke its changes in original units (derived metrics recomputed and
said as consequences), its sentence with the experts' range, its outcome (``reached_expert`` / ``outcome``), its
drivers (why the stroke is novice-like) and its alternatives; :func:`nnfb.feedback.generate_feedback` runs the
search and hands the targets here. The records are built in whole-array passes (a batch's numbers converted to
Python once), so writing them costs about what the search does.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np

from nnfb.advice import confidence as confidence_of
from nnfb.bundle import ModelBundle
from nnfb.constraints import Constraints, changed_mask
from nnfb.models.network import ROWS_PER_BLOCK
from nnfb.results import (
    HOLDS_BACK_LOG_ODDS,
    NOVICE_THRESHOLD,
    Alternative,
    Change,
    Driver,
    FeedbackResult,
    log_odds,
    reaches_expert,
    worth_coaching,
)
from nnfb.wording import (
    Phrase,
    Wording,
    all_frozen_message,
    expert_message,
    no_improvement_message,
    not_reached_message,
    refused_message,
    sentence,
    smaller_preferred_message,
    with_confidence_after,
)

# single_moves builds at most about this many moved values at a time (16 MB of float64).
_MOVED_VALUES = 1 << 21


def single_moves(probability: Any, X: np.ndarray, to: np.ndarray) -> np.ndarray:
    """``probability`` (n strokes → n values) of each stroke of ``X`` (n, m) with metric j alone set to ``to[j]``:
    shape (m, n), as rating the (m, n, m) array of moved strokes in one call, a slice of rows at a time: that array
    is m²·n values (3.9 GB for 120 strokes of 2,008 metrics). Slices are whole blocks of the network's matrix
    products (:data:`~nnfb.models.network.ROWS_PER_BLOCK` rows) and the last takes the rest, so the network
    computes exactly the products of one call."""
    n, m = X.shape
    total = m * n
    per = ROWS_PER_BLOCK * max(1, _MOVED_VALUES // (ROWS_PER_BLOCK * max(m, 1)))
    starts = list(range(0, total, per))
    if len(starts) > 1 and total - starts[-1] < ROWS_PER_BLOCK // 2:
        del starts[-1]  # a short tail belongs to the block before it, as in one call
    out = np.empty(total, dtype=np.float64)
    for a, b in zip(starts, [*starts[1:], total], strict=True):
        r = np.arange(a, b)
        j, i = np.divmod(r, n)
        block = X[i]
        block[np.arange(len(r)), j] = to[j]
        out[a:b] = probability(block)
    return out.reshape(m, n)


@contextmanager
def collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector paused while a batch's records are built. Building them allocates a few
    dozen small objects per stroke (tuples, lists, dicts, records), and every ~700 allocations start a collection;
    the older generations' collections walk every object the process holds (torch, pandas and Streamlit hold
    ~200,000), which took ~30 % of a 4,000-stroke batch (BENCHMARKS.md "Feedback speed"). Records form no
    reference cycles, so reference counting frees all they drop; the collector's state is restored (it stays off
    if it was off, and a thread that finds it paused leaves it to the thread that paused it)."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


class RecordWriter:
    """Turns scaled targets into records: changes in original units, sentences, drivers and alternatives."""

    def __init__(self, bundle: ModelBundle, constraints: Constraints, model: Any) -> None:
        self.bundle = bundle
        self.constraints = constraints
        self.model = model
        self.names = bundle.feature_names
        self.span = bundle.scaler.span  # computed once: the records unscale thousands of targets
        self.specs = {f.name: f for f in bundle.schema.features}
        ranges = constraints.ranges
        if ranges is not None:
            spreads = dict(zip(self.names, (ranges.expert_upper - ranges.expert_lower).tolist(), strict=True))
            self.experts = {
                n: (float(lo), float(hi))
                for n, lo, hi in zip(self.names, ranges.expert_lower, ranges.expert_upper, strict=True)
            }
            self.custom = any(s in ("educator", "schema", "data") for s in (*ranges.source_lower, *ranges.source_upper))
            # The applied range is said beside the experts' only where it is not theirs (educator, schema, data).
            self.allowed = {
                n: (float(lo), float(hi))
                for n, lo, hi, elo, ehi in zip(
                    self.names, ranges.lower, ranges.upper, ranges.expert_lower, ranges.expert_upper, strict=True
                )
                if lo != elo or hi != ehi
            }
        else:
            spreads = dict(zip(self.names, bundle.scaler.span.tolist(), strict=True))
            self.experts = {}
            self.allowed = {}
            self.custom = True
        self.wording = Wording(self.specs, spreads, bundle.integer_features)
        self.derived = constraints.derived
        self.frozen = ~constraints.mutable & ~self.derived
        self.units = [self.specs[name].unit for name in self.names]
        self._held_of: dict[tuple[tuple[str, ...], tuple[str, ...]], list[str]] = {}
        self.derived_list = self.derived.tolist()
        self.derived_labels = [self.specs[n].label for n, d in zip(self.names, self.derived_list, strict=True) if d]

    # -- changes and sentences -----------------------------------------------------------------------------
    def _unscale(self, x_scaled: np.ndarray, x_orig: np.ndarray, x_base_scaled: np.ndarray) -> np.ndarray:
        """Targets in original units, one row or many (rows of ``x_scaled`` against the same-shaped bases)."""
        target = np.asarray(x_scaled, dtype=np.float64) * self.span + self.bundle.scaler.minimum
        # Unchanged values are copied exactly, so the records show the stroke's own numbers, not a round trip.
        return np.where(changed_mask(x_base_scaled, x_scaled), target, x_orig)

    def _changes(
        self, x_orig: np.ndarray, target: np.ndarray, x_scaled: np.ndarray, t_scaled: np.ndarray
    ) -> tuple[tuple[Change, ...], tuple[Change, ...]]:
        moved = changed_mask(x_scaled, t_scaled)
        return self._changes_of(moved.tolist(), np.asarray(x_orig).tolist(), np.asarray(target).tolist())

    def _changes_of(
        self, moved: Sequence[bool], x_orig: Sequence[float], target: Sequence[float]
    ) -> tuple[tuple[Change, ...], tuple[Change, ...]]:
        """The direct changes and the consequences of one target, from its changed-metric mask and its values as
        Python lists (the batch converts whole arrays once instead of every value on its own)."""
        direct: list[Change] = []
        derived: list[Change] = []
        for j, changed in enumerate(moved):
            if changed:
                change = Change(self.names[j], x_orig[j], target[j], self.units[j])
                (derived if self.derived_list[j] else direct).append(change)
        return tuple(direct), tuple(derived)

    def _phrase(self, changes: Sequence[Change], consequences: Sequence[Change], *, with_from: bool = True) -> str:
        phrases = [
            Phrase(c.feature, c.from_value, c.to_value, self.experts.get(c.feature), self.allowed.get(c.feature))
            for c in changes
        ]
        moved = [Phrase(c.feature, c.from_value, c.to_value) for c in consequences]
        held = self._held(changes, consequences)
        return self.wording.changes(phrases, moved, held, with_from=with_from)

    def _held(self, changes: Sequence[Change], consequences: Sequence[Change]) -> list[str]:
        """The inputs of a consequence's relation that the suggestion leaves as they are ("at the same length")."""
        relations = self.constraints.relations
        if not consequences or relations is None:
            return []
        # It depends on which metrics change and move only: a handful of combinations over a whole batch.
        key = (tuple(c.feature for c in changes), tuple(c.feature for c in consequences))
        held = self._held_of.get(key)
        if held is None:
            changed, moved = set(key[0]), set(key[1])
            held = []
            for target, group in zip(relations.targets, relations.inputs, strict=True):
                if self.names[target] in moved:
                    held += [self.names[i] for i in group if self.names[i] not in changed and self.names[i] not in held]
            self._held_of[key] = held
        return list(held)

    # -- drivers ---------------------------------------------------------------------------------------------
    def drivers(self, X_scaled: np.ndarray, X_orig: np.ndarray) -> list[tuple[Driver, ...]]:
        """Per stroke, every metric ordered by the confidence gained by moving it alone to the experts' median."""
        c = self.constraints
        if c.expert_quantiles is None or len(X_scaled) == 0:
            return [() for _ in range(len(X_scaled))]
        median_scaled = c.expert_quantiles[len(c.expert_quantiles) // 2]
        median_orig = self.bundle.scaler.inverse_transform(median_scaled[None])[0]
        p = single_moves(self.model.expert_probability, X_scaled, median_scaled)
        p0 = self.model.expert_probability(X_scaled)[None]
        effect = p - p0
        gain_log_odds = log_odds(p) - log_odds(p0)
        derived = self.derived
        frozen = ~c.mutable & ~derived
        if c.frozen_derived is not None:
            frozen |= c.frozen_derived
        # Every stroke's order at once (a stable sort per column is the same as one per stroke), and the values as
        # Python numbers in one conversion each.
        orders = np.argsort(-effect, axis=0, kind="stable").T.tolist()
        effects, values = effect.T.tolist(), np.asarray(X_orig, dtype=np.float64).tolist()
        log_odds_list = gain_log_odds.T.tolist()
        medians, frozen_list, derived_list = median_orig.tolist(), frozen.tolist(), derived.tolist()
        names = self.names
        return [
            tuple(
                Driver(
                    names[j],
                    effects[i][j],
                    values[i][j],
                    medians[j],
                    frozen_list[j],
                    derived_list[j],
                    log_odds_list[i][j],
                )
                for j in order
            )
            for i, order in enumerate(orders)
        ]

    # -- records -----------------------------------------------------------------------------------------------
    @collector_paused()
    def results(
        self, table, positions, name, method, X_orig, X_all, X_f, p_before, p_after, seconds, optimal, searched, details
    ) -> list[FeedbackResult]:
        rows = positions.tolist()
        stroke_ids = table.stroke_ids(rows)
        participants = table.column_or_none("participant", rows)
        sessions = table.column_or_none("session", rows)
        params = tuple(sorted(method.applied_params(self.constraints).items()))
        drivers = self.drivers(X_all, X_orig)
        any_mutable = bool(self.constraints.mutable.any())
        # One vectorised pass over every stroke (and every alternative) instead of one small array call each:
        # the records, not the search, were most of a batch's time.
        targets = self._unscale(X_f, X_orig, X_all)
        alternatives_of = self._alternative_targets(details, X_orig, X_all)
        # Python numbers, converted a whole array at a time (per-value conversions were much of the records' cost).
        moved_all = changed_mask(X_all, X_f).tolist()
        orig_all = np.asarray(X_orig, dtype=np.float64).tolist()
        target_all = targets.tolist()
        before_all, after_all = p_before.tolist(), p_after.tolist()
        seconds_all = np.asarray(seconds, dtype=np.float64).tolist()
        out = []
        for i, row in enumerate(rows):
            changes, consequences = self._changes_of(moved_all[i], orig_all[i], target_all[i])
            novice = before_all[i] < NOVICE_THRESHOLD
            outcome, message, alternatives = self._outcome(
                i,
                i in searched,
                changes,
                consequences,
                before_all[i],
                after_all[i],
                details,
                X_orig[i],
                X_all[i],
                any_mutable,
                alternatives_of,
                orig_all[i],
                drivers[i],
            )
            out.append(
                FeedbackResult(
                    method=name,
                    stroke=stroke_ids[i],
                    row=row,
                    participant=participants[i],
                    session=sessions[i],
                    predicted_novice=bool(novice),
                    p_expert_before=before_all[i],
                    p_expert_after=after_all[i],
                    changes=changes,
                    message=message,
                    seconds=seconds_all[i],
                    model=method.model_kind,
                    params=params,
                    target=tuple(target_all[i]),
                    optimal=None if optimal is None or optimal[i] is None else bool(optimal[i]),
                    outcome=outcome,
                    drivers=drivers[i],
                    alternatives=alternatives,
                    consequences=consequences,
                )
            )
        return out

    def _outcome(
        self,
        i,
        searched,
        changes,
        consequences,
        p_before,
        p_after,
        details,
        x_orig,
        x_scaled,
        any_mutable,
        alternatives_of,
        orig_list,
        drivers,
    ) -> tuple[str, str, tuple[Alternative, ...]]:
        """The record's outcome, its sentence and its alternatives."""
        if not searched:
            return "expert", expert_message(p_before), ()
        alternatives = self._alternatives(alternatives_of.get(i, ()), orig_list, p_before)
        if not changes:
            if details is not None and "refused" in details and details["refused"][i]:
                return "no_change", refused_message(p_before, self.derived_labels), alternatives
            message = all_frozen_message() if not any_mutable else no_improvement_message(p_before)
            return "no_change", self._with_unchangeable_driver(message, drivers, any_mutable), alternatives
        advice = self._phrase(changes, consequences)
        outcome = (
            details["outcome"][i]
            if details and "outcome" in details
            else ("reached" if reaches_expert(p_after) else "not_reached")
        )
        if outcome == "reached" or (outcome != "smaller_preferred" and reaches_expert(p_after)):
            return "reached", sentence(advice), alternatives
        if outcome == "smaller_preferred" and details is not None:
            reach = self._target_text(details["reaching"][i], x_orig, x_scaled, with_from=False)
            p_reach = float(confidence_of(details["reaching_margin"][i]))
            return "smaller_preferred", smaller_preferred_message(advice, p_after, reach, p_reach), alternatives
        one_more = None
        if details is not None and "one_more" in details and np.isfinite(details["one_more"][i]).all():
            one_more = self._target_text(details["one_more"][i], x_orig, x_scaled, with_from=False)
        closest = None
        if details is not None and "closest" in details and np.isfinite(details["closest"][i]).all():
            closest_text = self._target_text(details["closest"][i], x_orig, x_scaled, with_from=False)
            closest = (closest_text, float(confidence_of(details["closest_margin"][i])))
        message = not_reached_message(
            advice, p_before, p_after, self.constraints.max_changes, one_more, self.custom, closest
        )
        return "not_reached", self._with_unchangeable_driver(message, drivers, any_mutable), alternatives

    def _with_unchangeable_driver(self, message: str, drivers: Sequence[Driver], any_mutable: bool) -> str:
        """When no allowed change is enough and what holds the stroke back most is a metric the suggestions may
        not change (frozen by the educator or the schema), say so: that is the real advice."""
        top = drivers[0] if drivers else None  # ordered by confidence gained, the log-odds' order too
        if not any_mutable or top is None or not top.frozen or not top.log_odds >= HOLDS_BACK_LOG_ODDS:
            return message
        return f"{message} {self.wording.unchangeable_driver(top.feature, top.value, top.expert_median)}"

    def _target_text(self, t_scaled, x_orig, x_scaled, *, with_from: bool = True) -> str:
        t_scaled = np.asarray(t_scaled, dtype=np.float64)
        target = self._unscale(t_scaled, x_orig, x_scaled)
        changes, consequences = self._changes(x_orig, target, x_scaled, t_scaled)
        return self._phrase(changes, consequences, with_from=with_from)

    def _alternative_targets(self, details, X_orig, X_scaled) -> dict[int, list[tuple[list, list, float]]]:
        """Per stroke, its alternatives as (changed-metric mask, target in original units, confidence), all
        unscaled, compared and rated at once and handed over as Python lists."""
        if not details or "alternatives" not in details:
            return {}
        owners, scaled, margins = [], [], []
        for i, alternatives in enumerate(details["alternatives"]):
            for t_scaled, margin in alternatives:
                owners.append(i)
                scaled.append(t_scaled)
                margins.append(margin)
        if not owners:
            return {}
        owner = np.asarray(owners)
        scaled_all = np.asarray(scaled, dtype=np.float64).reshape(len(owners), -1)
        original = self._unscale(scaled_all, X_orig[owner], X_scaled[owner]).tolist()
        moved = changed_mask(X_scaled[owner], scaled_all).tolist()
        # The selection's own calibrated margins: one more rating per alternative would double the cost.
        p = confidence_of(np.asarray(margins, dtype=np.float64)).tolist()
        out: dict[int, list[tuple[list, list, float]]] = {}
        for k, i in enumerate(owners):
            out.setdefault(i, []).append((moved[k], original[k], p[k]))
        return out

    def _alternatives(self, alternatives, orig_list, p_before: float) -> tuple[Alternative, ...]:
        """The search's alternatives an educator could coach: a change that neither reaches expert nor raises the
        confidence noticeably ("decrease straightness from 0.82 to 0.81; confidence then 0.34" on a stroke at 0.337)
        is left out (:func:`nnfb.results.worth_coaching`)."""
        out = []
        for moved, target, p in alternatives:
            if not worth_coaching(p_before, p):
                continue
            changes, consequences = self._changes_of(moved, orig_list, target)
            if not changes:
                continue
            text = with_confidence_after(self._phrase(changes, consequences), p)
            out.append(Alternative(changes, p, text, consequences))
        return tuple(out)
