"""The sentences a trainee hears: one change, rounded to fit the metric, with the experts' range alongside.

``Increase duration from 0.34 s to 0.45 s (experts: 0.23–0.53 s); at the same stroke length, drill speed then
becomes 19 mm/s.`` When the stroke's value is already inside the experts' range, the sentence says so: ``Decrease
acceleration from 470 mm/s² to 160 mm/s² (experts: 100–630 mm/s²; yours is within it, but with your other metrics
experts use less)``. Values are rounded to steps of about a hundredth of the experts' spread (a 0.3 s spread shows
hundredths, a 20 mm/s spread whole numbers, a 1,000 mm/s² spread tens); the experts' range is the one the advice
was kept in by default. Where it was kept in another range (an educator's bound, the schema's advice range, the
data's range), that range follows: ``Decrease acceleration from 730 mm/s² to 180 mm/s² (experts: 100–630 mm/s²;
allowed: 0–3000 mm/s²)``. Sentences are plain text: callers render them as text, never as Markdown.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass

from nnfb.results import rounds_up_to_threshold
from nnfb.schema import FeatureSpec
from nnfb.text import range_words, with_unit

# A confidence is shown with two decimals (see confidence: "0.50" must not read as reached when it is 0.496).
_CONFIDENCE_DECIMALS = 2


@dataclass(frozen=True)
class Rounding:
    """How one feature's values are written: ``decimals`` (may be negative: round to tens) and the unit."""

    decimals: int
    unit: str = ""

    @classmethod
    def for_spread(cls, spread: float, unit: str = "", whole: bool = False) -> Rounding:
        """The largest power-of-ten step that divides ``spread`` (the experts' range width) into at least 10
        (1/10 to 1/100 of it: 100–630 mm/s² in tens, 0.21–0.72 s in hundredths), at most 6 decimals; a
        ``whole``-number metric (a count, a zoom step) never shows decimals."""
        if not math.isfinite(spread) or spread <= 0:
            return cls(0 if whole else 2, unit)
        decimals = int(min(6, 2 - math.ceil(math.log10(spread))))
        return cls(min(decimals, 0) if whole else decimals, unit)

    def number(self, value: float) -> str:
        if not math.isfinite(value):
            return str(value)
        if self.decimals >= 0:
            text = f"{value:.{self.decimals}f}"
            # "Decrease force to 0.0 N" would tell a trainee to press nothing: a value that rounds to 0 keeps two
            # digits, unless it is under a twentieth of a step (float noise around a true 0).
            if float(text) == 0 and abs(value) >= 0.05 * 10.0**-self.decimals:
                text = f"{value:.2g}"
        else:
            rounded = round(value, self.decimals)
            # Never round a non-zero value to 0: keep its own leading digits instead, unless it is float noise
            # around a true 0 (under a twentieth of a step, as above): "to -2.7e-14 mm/s²" was a target of 0.
            keep_digits = rounded == 0 and abs(value) >= 0.05 * 10.0**-self.decimals
            text = f"{value:.2g}" if keep_digits else f"{rounded:.0f}"
        # A value a hair below zero rounds to "-0.00"; nobody should be told to reach minus zero.
        return text[1:] if text.startswith("-") and float(text) == 0 else text

    def quantity(self, value: float) -> str:
        return with_unit(self.number(value), self.unit)

    def span(self, low: float, high: float) -> str:
        """``0.23–0.53 s``; one value when both ends round alike (every expert uses 3: ``3``); ``−3.3 to 1.5 mm``
        when an end is negative, where a dash would read as a minus sign."""
        return with_unit(range_words(self.number(low), self.number(high)), self.unit)


@dataclass(frozen=True)
class Phrase:
    """One change to say: ``feature`` from ``old`` to ``new``; ``experts`` is the (low, high) shown alongside.

    ``allowed`` is the advice range the change was kept in, given only where it is not the experts' range (an
    educator's or the schema's bound, or the data's range): a target outside the experts' range then says why it
    may be there."""

    feature: str
    old: float
    new: float
    experts: tuple[float, float] | None = None
    allowed: tuple[float, float] | None = None

    @property
    def direction(self) -> str:
        return "increase" if self.new > self.old else "decrease"

    @property
    def starts_inside(self) -> bool:
        """Whether the stroke's own value already lies inside the experts' range shown alongside."""
        return self.experts is not None and self.experts[0] <= self.old <= self.experts[1]


class Wording:
    """Writes feedback sentences for one schema; ``spreads`` = experts' range width per feature (original units)."""

    def __init__(
        self, specs: Mapping[str, FeatureSpec], spreads: Mapping[str, float], whole: Collection[str] = ()
    ) -> None:
        """``whole`` names the whole-number metrics (counts, zoom steps), written without decimals."""
        self.specs = dict(specs)
        whole = set(whole)
        self.rounding = {
            name: Rounding.for_spread(spreads.get(name, math.nan), spec.unit, name in whole)
            for name, spec in self.specs.items()
        }
        self._labels: dict[str, str] = {}
        self._spans: dict[tuple[str, float, float], str] = {}
        self._quantities: dict[tuple[str, float], str] = {}

    # Sentences are written for thousands of strokes per call: the look-ups below build their defaults only when
    # a name is missing, and the experts' range of a feature (the same in every sentence) is written once.
    def _spec(self, name: str) -> FeatureSpec:
        spec = self.specs.get(name)
        return FeatureSpec(name) if spec is None else spec

    def _label(self, name: str) -> str:
        label = self._labels.get(name)
        if label is None:
            label = self._labels[name] = self._spec(name).label
        return label

    def _round(self, name: str) -> Rounding:
        rounding = self.rounding.get(name)
        return Rounding(2, self._spec(name).unit) if rounding is None else rounding

    def _span(self, name: str, rounding: Rounding, low: float, high: float) -> str:
        key = (name, low, high)
        text = self._spans.get(key)
        if text is None:
            text = self._spans[key] = rounding.span(low, high)
        return text

    def value(self, name: str, value: float) -> str:
        """``0.45 s``: a value of ``name`` as the sentences write it."""
        return self._round(name).quantity(value)

    def unchangeable_driver(self, name: str, value: float, expert_median: float) -> str:
        """Said when the metric that holds a stroke back most is one the suggestions may not change."""
        return (
            f"What holds it back most is {self._label(name)} ({self.value(name, value)}; experts' median "
            f"{self.value(name, expert_median)}), which the suggestions may not change."
        )

    def expert_span(self, name: str, low: float, high: float) -> str:
        return self._round(name).span(low, high)

    def _quantity(self, name: str, rounding: Rounding, value: float) -> str:
        # Targets come from a few grid values per metric, so most are written before: look them up.
        key = (name, value)
        text = self._quantities.get(key)
        if text is None:
            if len(self._quantities) > 100_000:
                self._quantities.clear()
            text = self._quantities[key] = rounding.quantity(value)
        return text

    def change(self, phrase: Phrase, *, with_from: bool = True) -> str:
        """``increase duration from 0.34 s to 0.45 s (experts: 0.23–0.53 s)`` (lower case; callers capitalise)."""
        rounding = self._round(phrase.feature)
        old = rounding.quantity(phrase.old)
        new = self._quantity(phrase.feature, rounding, phrase.new)
        extra = 1
        while old == new and extra <= 6:  # a precise change that rounds away: show just enough digits to see it
            precise = Rounding(rounding.decimals + extra, rounding.unit)
            old, new = precise.quantity(phrase.old), precise.quantity(phrase.new)
            extra += 1
        text = f"{phrase.direction} {self._label(phrase.feature)}"
        text += f" from {old} to {new}" if with_from else f" to {new}"
        notes = []
        span = None
        if phrase.experts is not None:
            span = self._span(phrase.feature, rounding, *phrase.experts)
            if with_from and phrase.starts_inside:
                # The value is one experts use; what makes it novice-like is the combination with the stroke's
                # other metrics. Saying so keeps "decrease from 470 to 160 (experts: 100–630)" from reading as a
                # contradiction.
                more = "more" if phrase.new > phrase.old else "less"
                notes.append(f"experts: {span}; yours is within it, but with your other metrics experts use {more}")
            else:
                notes.append(f"experts: {span}")
        if phrase.allowed is not None:
            allowed = self._span(phrase.feature, rounding, *phrase.allowed)
            if allowed != span:  # the same range written twice says nothing
                notes.append(f"allowed: {allowed}")
        if notes:
            text += f" ({'; '.join(notes)})"
        return text

    def changes(
        self,
        phrases: Sequence[Phrase],
        consequences: Sequence[Phrase] = (),
        held: Sequence[str] = (),
        *,
        with_from: bool = True,
    ) -> str:
        """The whole advice: changes joined by "and", then what a relation moves as a consequence."""
        if not phrases:
            return ""
        text = " and ".join(self.change(p, with_from=with_from) for p in phrases)
        if consequences:
            held_text = " and ".join(self._label(h) for h in held)
            moved = " and ".join(
                f"{self._label(c.feature)} then becomes {self._round(c.feature).quantity(c.new)}" for c in consequences
            )
            text += f"; at the same {held_text}, {moved}" if held_text else f"; {moved}"
        return text


def sentence(text: str) -> str:
    """Capitalise the first letter and end with a full stop."""
    if not text:
        return text
    text = text[0].upper() + text[1:]
    return text if text.endswith(".") else text + "."


def confidence_text(p: float) -> str:
    """A confidence as every sentence, table and report writes it: two decimals ("0.44"), never rounded up to the
    novice threshold (a novice stroke at 0.4996 reads "0.499", not "0.50" beside "novice below 0.5"); one that
    would read "0.00" keeps one significant digit ("0.0003", "0.004"), so that a change from 0.0002 to 0.004
    (twenty times the odds) does not read "0.00 → 0.00", as if it did nothing; below 0.0001, "< 0.0001"."""
    if rounds_up_to_threshold(p):
        return f"{math.floor(p * 1000) / 1000:.3f}"
    if p <= 0 or p >= 0.005:
        return f"{p:.{_CONFIDENCE_DECIMALS}f}"
    if p < 0.0001:
        return "< 0.0001"
    return f"{p:.1g}"  # 0.0003, 0.004, 0.00096 → 0.001 (fixed-point down to 1e-4)


def with_confidence_after(advice: str, p_after: float) -> str:
    """An alternative's sentence: the advice, then the confidence it would give ("…; confidence then 0.44.")."""
    return sentence(f"{advice}{_confidence_after(p_after)}")


def without_confidence_after(message: str, p_after: float) -> str:
    """The inverse of :func:`with_confidence_after`, for a table that shows the confidence in its own column."""
    ending = _confidence_after(p_after) + "."
    return message[: -len(ending)] + "." if message.endswith(ending) else message


def _confidence_after(p_after: float) -> str:
    return f"; confidence then {confidence_text(p_after)}"


def expert_message(p_expert: float) -> str:
    return f"Expert-like stroke (confidence {confidence_text(p_expert)}): no change needed."


def all_frozen_message() -> str:
    return "Every metric is frozen, so no change can be suggested; unfreeze a metric to get feedback."


def no_improvement_message(p_expert: float) -> str:
    return (
        f"No change within the allowed ranges makes this stroke more expert-like (confidence stays "
        f"{confidence_text(p_expert)}); widen the ranges, unfreeze a metric or allow more changes."
    )


def refused_message(p_expert: float, derived: Sequence[str]) -> str:
    """A method's change that a relation would carry outside the allowed ranges (``derived``: the labels of the
    metrics relations move), so none is given — a method that rates changes without their consequences (the
    forest baselines, the paper's NNFB) can choose one."""
    moved = " or ".join(derived) if derived else "a derived metric"
    return (
        f"This method's change would move {moved} outside its allowed range, so it is not given (confidence stays "
        f"{confidence_text(p_expert)})."
    )


def not_reached_message(
    advice: str,
    p_before: float,
    p_after: float,
    max_changes: int,
    one_more: str | None,
    custom_range: bool,
    closest: tuple[str, float] | None = None,
) -> str:
    """No allowed change reaches expert: say so, give the advice (the closest attempt, or — when the preference
    for small changes chose a smaller step — that step and then the ``closest`` attempt with its confidence), and
    what one more change would do."""
    count = "single change" if max_changes == 1 else f"change of up to {max_changes} metrics"
    where = "the allowed ranges" if custom_range else "the experts' range"
    if closest is None:
        text = (
            f"No {count} within {where} makes this stroke expert-like; the closest is to {advice} "
            f"(confidence {confidence_text(p_before)} → {confidence_text(p_after)})."
        )
    else:
        closest_text, p_closest = closest
        text = (
            f"No {count} within {where} makes this stroke expert-like; as the preference for small changes asks, "
            f"a smaller step is to {advice} (confidence {confidence_text(p_before)} → {confidence_text(p_after)}); the "
            f"closest is to {closest_text} (confidence {confidence_text(p_closest)})."
        )
    if one_more:
        text += f" Changing {max_changes + 1} metrics would: {one_more}."
    return text


def smaller_preferred_message(chosen: str, p_after: float, reaching: str, p_reaching: float) -> str:
    """λ chose a smaller change that does not reach expert although one that does exists."""
    return (
        f"{sentence(chosen)[:-1]}: the preference for small changes chose this smaller change, which leaves the "
        f"stroke novice-like (confidence {confidence_text(p_after)}); to make it expert-like, {reaching} "
        f"(confidence {confidence_text(p_reaching)})."
    )
