"""The segmentation's parameters: :class:`SegmentationParams` in seconds, mm and degrees (checked when made), and
:class:`SampleWindows`, the same windows as sample counts for one sample interval, so that one set of parameters
serves 15-100 Hz. :func:`decision_delay` and :func:`smoothing_samples` follow from them.

What each parameter does is in :mod:`nnfb.trajectory.segment`, and how the defaults were chosen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from nnfb.errors import InputError
from nnfb.text import quote

ACCEL_NOISE = 100.0  # mm/s²: the sensor noise the metrics' smoothing allows in an acceleration
# The fastest sampling whose windows are counted in samples (the metrics' smoothing grows with the rate's square;
# past this its interval squared underflows). ``python -m nnfb strokes/stream --rate`` take the same range.
MAX_RATE = 100_000.0  # Hz


def check_sample_rate(rate: object) -> float:
    """``rate`` as a float if it is a sample rate the segmentation can use (a number in (0, MAX_RATE] Hz), else
    :class:`InputError` saying so.

    >>> check_sample_rate(30)
    30.0
    """
    if isinstance(rate, (int, float)) and not isinstance(rate, bool) and math.isfinite(rate) and 0 < rate <= MAX_RATE:
        return float(rate)
    raise InputError(
        f"The sample rate {rate!r} must be a positive number of samples per second (Hz), at most {MAX_RATE:,.0f}."
    )


@dataclass(frozen=True)
class SegmentationParams:
    """Segmentation settings, in seconds, mm and degrees (see the module docstring for what each does).

    >>> SegmentationParams().replace(turn_angle=60.0).turn_angle
    60.0
    """

    rest_speed: float = 1.5  # mm/s
    rest_window: float = 0.13  # s
    rest_spread: float = 0.12  # mm (RMS)
    turn_angle: float = 80.0  # degrees
    velocity_window: float = 0.09  # s
    fit_window: float = 0.05  # s
    search: float = 0.05  # s
    max_gap: float = 0.25  # s
    min_samples: int = 3
    min_duration: float = 0.05  # s
    min_distance: float = 0.15  # mm
    sensor_noise: float = 0.05  # mm: sets how much the metrics average positions (see SampleWindows.of)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f"segmentation parameter {f.name}={value!r} must be a finite number.")
        positive = ("rest_speed", "rest_window", "rest_spread", "velocity_window", "fit_window", "search", "max_gap")
        for name in positive:
            if getattr(self, name) <= 0:
                raise InputError(f"segmentation parameter {name}={getattr(self, name)!r} must be positive.")
        for name in ("min_duration", "min_distance", "sensor_noise"):
            if getattr(self, name) < 0:
                raise InputError(f"segmentation parameter {name}={getattr(self, name)!r} must be zero or positive.")
        if not 0 < self.turn_angle < 180:
            raise InputError(
                f"segmentation parameter turn_angle={self.turn_angle!r} must be between 0 and 180 degrees."
            )
        if int(self.min_samples) != self.min_samples or self.min_samples < 3:
            raise InputError(
                f"segmentation parameter min_samples={self.min_samples!r} must be a whole number of at "
                "least 3 (a stroke's acceleration needs three samples)."
            )

    def replace(self, **changes: Any) -> SegmentationParams:
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            raise InputError(
                f"unknown segmentation parameter {quote(unknown[0])}; known: {[f.name for f in fields(self)]}."
            )
        return SegmentationParams(**{**{f.name: getattr(self, f.name) for f in fields(self)}, **changes})


@dataclass(frozen=True)
class SampleWindows:
    """Parameters as sample counts for one sample interval."""

    params: SegmentationParams
    interval: float
    k: int  # velocity window
    kr: int  # rest window
    w: int  # moving side of the boundary fit
    span: int  # search half-width
    m: int  # metric smoothing half-width (samples)
    cos_turn: float

    @classmethod
    def of(cls, params: SegmentationParams, interval: float) -> SampleWindows:
        if not (isinstance(interval, (int, float)) and math.isfinite(interval) and interval > 0):
            raise InputError(f"sample interval {interval!r} must be a positive number of seconds (1 / rate).")
        if interval < 1.0 / MAX_RATE:
            check_sample_rate(1.0 / interval)

        def count(seconds: float, least: int) -> int:
            return max(least, int(seconds / interval + 0.5))

        return cls(
            params,
            float(interval),
            count(params.velocity_window, 1),
            count(params.rest_window, 2),
            count(params.fit_window, 1),
            count(params.search, 1),
            # The metrics' moving average: about sensor_noise / (100 mm/s² x interval²) samples each side,
            # the least that keeps the noise of a second difference near 100 mm/s² (0 up to ~40 Hz at
            # 0.05 mm, 1 at 60 Hz, 5 at 100 Hz); chosen by measurement (benchmarks, "metrics").
            int(params.sensor_noise / (ACCEL_NOISE * interval * interval) + 1e-9),
            math.cos(math.radians(params.turn_angle)),
        )

    @property
    def lag(self) -> int:
        """Samples after a stroke's last sample by which its end is certainly decided (an upper bound)."""
        return self.kr + 2 * self.k + 2 * self.span + max(self.kr, self.w) + 4


def smoothing_samples(params: SegmentationParams, sample_rate: float) -> int:
    """Half-width (samples) of the moving average the metrics apply at ``sample_rate``."""
    return SampleWindows.of(params, 1.0 / sample_rate).m


def decision_delay(params: SegmentationParams, sample_rate: float) -> float:
    """The longest time (s) from a stroke's last sample until :class:`StreamSegmenter` can emit it."""
    return SampleWindows.of(params, 1.0 / sample_rate).lag / sample_rate
