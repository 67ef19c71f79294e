#!/usr/bin/env python
"""Generate the synthetic temporal-bone drilling data set shipped in ``sample_data/``.

The paper this project follows (Ma et al., IJCAI 2017, section 5.1) evaluated on two data sets recorded
on a temporal-bone surgical simulator: 7 expert and 12 novice surgeons performing

* D1, cortical mastoidectomy   -- 60K strokes (28K expert, 32K novice), and
* D2, posterior tympanotomy    -- 14K strokes ( 9K expert,  5K novice),

each stroke described by six skill metrics (stroke length, drill speed, acceleration, duration,
straightness, drill force).  That data is not public, so this script builds a stand-in that is *shaped*
like real simulator data rather than like a textbook two-Gaussian toy problem:

* every participant has a personal style (random effects on every metric and on their variability);
* novices come in several behaviour types (hesitant, aggressive, inconsistent, near-expert), and every
  novice also makes expert-like strokes -- increasingly so over their successive sessions (learning);
* experts are not perfect either: a share of their strokes are novice-like -- slow, careful ones near
  vital structures and fast, hurried ones during bulk removal;
* stroke type switches in runs (a 2-state Markov chain), and speed/force drift slowly within a session
  (fatigue, changing anatomy), so consecutive strokes are correlated as they are in a real recording;
* the metrics are physically coupled: length = mean speed x duration, mean |acceleration| follows from
  speed / duration times a jerkiness factor, straightness falls with speed and jerk (for novices much more
  than for experts) and for very short strokes (hand tremor), force rises with speed;
* lengths, durations, speeds, forces and accelerations are log-normal (right-skewed, strictly positive);
* strokes outside the physical ranges written to ``schema.json`` are redrawn (a truncated distribution,
  as a stroke segmenter produces), values are rounded to the precision a simulator would log and finally
  clipped into the ranges as a safety net.

The class distributions overlap by construction: a leave-one-novice-out MLP recognises roughly 70-90 % of a
held-out novice's strokes as novice (``check_difficulty.py`` measures it; figures in README.md).

Usage::

    python sample_data/generate.py [--seed 2017] [--out sample_data]

Output (deterministic for a given seed; numpy + pandas only):
``mastoidectomy.csv``, ``tympanotomy.csv``, ``schema.json`` and ``sessions/*.csv``.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

# ----------------------------------------------------------------------------------------------------------
# Columns and schema
# ----------------------------------------------------------------------------------------------------------

ID_COLUMNS = ["participant", "session", "stroke", "time", "label"]
FEATURES = ["stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force"]

# Physical ranges in original units.  They are deliberately wider than the data (so the dashboard can
# suggest values the training data never reached) but still meaningful for a hand-held otological drill:
# a stroke below 0.1 mm or 50 ms is not segmented as a stroke at all; 30 mm is about the longest sweep
# that fits in a mastoid cavity; 1.5 N is already enough to plunge through the tegmen or into the sinus.
SCHEMA = {
    "stroke_length": dict(
        unit="mm",
        description="Length of the drill-tip path over one stroke (a continuous motion with no abrupt "
        "change of direction).",
        lower=0.1,
        upper=30.0,
        mutable=True,
        decimals=2,
    ),
    "drill_speed": dict(
        unit="mm/s",
        description="Mean speed of the drill tip over the stroke (path length / duration).",
        lower=0.0,
        upper=100.0,
        mutable=True,
        decimals=2,
        # Physics ties it to the other two: a suggestion changes length or duration, and speed follows.
        derived="stroke_length / duration",
    ),
    "acceleration": dict(
        unit="mm/s²",
        description="Mean magnitude of the drill-tip acceleration over the stroke; high values mean a "
        "jerky, poorly controlled stroke.",
        lower=0.0,
        upper=3000.0,
        mutable=True,
        decimals=1,
    ),
    "duration": dict(
        unit="s",
        description="Time elapsed from the start to the end of the stroke.",
        lower=0.05,
        upper=5.0,
        mutable=True,
        decimals=3,
    ),
    "straightness": dict(
        unit="",
        description="Ratio of the straight-line distance between the stroke's end points to its path "
        "length (1 = perfectly straight).",
        lower=0.0,
        upper=1.0,
        mutable=True,
        decimals=3,
    ),
    "drill_force": dict(
        unit="N",
        description="Mean force applied by the drill tip on the bone during the stroke.",
        lower=0.0,
        upper=1.5,
        mutable=True,
        decimals=3,
    ),
}

# For an ideal minimum-jerk point-to-point movement over time T and distance L the mean |acceleration| is
# 3.75 * L / T^2 = 3.75 * v_mean / T  (integral of |60 t(1-t)(1-2t)| over [0, 1] is 0.0625 * 60).  Real
# strokes are never that smooth, so this is multiplied by a jerkiness factor J >= ~1.
MIN_JERK_CONSTANT = 3.75

# The simulator splits the drill path into strokes wherever the direction changes abruptly, so a single
# stroke cannot curl up on itself: its straightness has a floor.  Straightness is modelled as
# FLOOR + (1 - FLOOR) * logit-normal, and a mode's ``straight`` is the median of the final value.
STRAIGHTNESS_FLOOR = 0.3


# ----------------------------------------------------------------------------------------------------------
# Stroke "modes": the distribution of one kind of stroke
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Mode:
    """Distribution of one kind of stroke, on log (or logit) scales.

    Duration, speed, force and jerkiness are log-normal because they are positive and right-skewed (a few
    long or forceful strokes, many ordinary ones); straightness is logit-normal because it lives in (0, 1)
    and piles up near 1 for skilled strokes.  The coupling coefficients make the metrics depend on each
    other the way a real hand movement does.
    """

    duration: float  # median duration, s
    speed: float  # median mean speed, mm/s
    force: float  # median force, N
    jerk: float  # median jerkiness factor (>= 1; 1 = minimum-jerk movement)
    straight: float  # median straightness
    sd_duration: float = 0.36
    sd_speed: float = 0.32
    sd_force: float = 0.25
    sd_jerk: float = 0.30
    sd_straight: float = 0.55
    speed_on_duration: float = 0.30  # longer strokes reach higher mean speed (more time to accelerate)
    force_on_speed: float = 0.25  # pushing harder goes with moving faster (bone removal rate)
    straight_on_speed: float = 0.30  # logit-straightness lost per unit log-speed above the median
    straight_on_jerk: float = 0.60  # ... and per unit log-jerk above the median
    jerk_on_speed: float = 0.15  # fast strokes are a bit jerkier

    def shifted(self, offsets: dict[str, float], sd_scale: float = 1.0) -> Mode:
        """This mode with multiplicative offsets on the medians (additive on the logit of straightness)
        and all spreads scaled by ``sd_scale`` -- used for participant styles and learning."""
        s = self.straight
        logit = np.log(s / (1 - s)) + offsets.get("straight", 0.0)
        return replace(
            self,
            duration=self.duration * np.exp(offsets.get("duration", 0.0)),
            speed=self.speed * np.exp(offsets.get("speed", 0.0)),
            force=self.force * np.exp(offsets.get("force", 0.0)),
            jerk=1.0 + (self.jerk - 1.0) * np.exp(offsets.get("jerk", 0.0)),
            straight=float(1 / (1 + np.exp(-logit))),
            sd_duration=self.sd_duration * sd_scale,
            sd_speed=self.sd_speed * sd_scale,
            sd_force=self.sd_force * sd_scale,
            sd_jerk=self.sd_jerk * sd_scale,
            sd_straight=self.sd_straight * sd_scale,
        )


def blend(a: Mode, b: Mode, w: float) -> Mode:
    """Geometric interpolation from mode ``a`` (w=0) to ``b`` (w=1): how a novice's bad strokes move
    towards expert strokes as they learn."""

    def g(x, y):
        return float(np.exp((1 - w) * np.log(x) + w * np.log(y)))

    def lg(x, y):
        lx, ly = np.log(x / (1 - x)), np.log(y / (1 - y))
        return float(1 / (1 + np.exp(-((1 - w) * lx + w * ly))))

    fields = {}
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        if name == "straight":
            fields[name] = lg(x, y)
        elif name.startswith("sd_") or name in ("duration", "speed", "force"):
            fields[name] = g(x, y)
        elif name == "jerk":
            fields[name] = 1.0 + g(x - 1.0, y - 1.0)
        else:
            fields[name] = (1 - w) * x + w * y
    return Mode(**fields)


# ----------------------------------------------------------------------------------------------------------
# Procedures: the expert stroke, the novice behaviour types, and sizes
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Procedure:
    name: str
    n_expert: int  # total expert strokes (paper's size)
    n_novice: int  # total novice strokes
    sessions_expert: tuple[int, int]  # inclusive range of sessions per expert
    sessions_novice: tuple[int, int]
    expert: Mode  # a typical expert's typical stroke
    novice_types: dict[str, Mode]  # the "bad" stroke of each novice behaviour type
    gap: float  # median pause between strokes (s)
    careful_scale: float = 1.0  # multiplies each expert's share of novice-like ("off") strokes
    hurried_share: float = 0.5  # share of an expert's off strokes that are hurried, not careful
    off_blend: float = 0.75  # how far an expert's off stroke moves towards a novice's stroke
    good_scale: float = 1.0  # multiplies each novice's share of expert-like strokes
    style_sd: dict[str, float] = field(default_factory=dict)  # between-participant spread of medians


def novice_modes(
    near_expert_spread: dict[str, float], **medians: tuple[float, float, float, float, float]
) -> dict[str, Mode]:
    """A procedure's novice types: the bad stroke of each, with its medians (duration, speed, force, jerk,
    straight) as the procedure gives them, and its spread and coupling from :data:`NOVICE_SPREAD` (the same in
    both procedures), or ``near_expert_spread`` for the near-expert resident (whose spread differs)."""
    spread = {**NOVICE_SPREAD, "near_expert": near_expert_spread}
    return {kind: Mode(*median, **spread[kind]) for kind, median in medians.items()}


# fmt: off
# (The parameter tables below are kept in a compact, aligned layout.)

# How variable a novice type is, and how its metrics couple: part of the behaviour, the same in both procedures
# (what the finer task scales is the medians). The near-expert resident's spread differs between the two.
NOVICE_SPREAD = {
    "hesitant": dict(sd_duration=0.50, sd_speed=0.45, sd_force=0.30, straight_on_speed=0.45),
    "aggressive": dict(sd_speed=0.40, sd_force=0.28, sd_jerk=0.32, straight_on_speed=0.85,
                       straight_on_jerk=0.80, jerk_on_speed=0.35),
    "inconsistent": dict(sd_duration=0.60, sd_speed=0.60, sd_force=0.45, sd_jerk=0.45,
                         sd_straight=0.85, straight_on_speed=0.60),
}
STYLE_SD = dict(duration=0.12, speed=0.12, force=0.12, jerk=0.15, straight=0.20)  # the same in both procedures

# D1, cortical mastoidectomy: removing the cortex and mastoid air cells with a large cutting burr.  Experts
# make long, fast, sweeping, firm and straight strokes ("paint-brush" strokes parallel to the structures).
MASTOID_EXPERT = Mode(duration=0.42, speed=14.0, force=0.50, jerk=1.35, straight=0.93,
                      straight_on_speed=0.15, straight_on_jerk=0.35)
MASTOIDECTOMY = Procedure(
    name="mastoidectomy",
    n_expert=28_000,
    n_novice=32_000,
    sessions_expert=(4, 6),
    sessions_novice=(4, 6),
    expert=MASTOID_EXPERT,
    novice_types=novice_modes(
        #             duration speed force jerk straight: the medians of the type's bad stroke
        # Afraid of the drill: short, slow, light strokes, many small corrections (jerkier than their
        # speed warrants), and long pauses between strokes.
        hesitant=    (0.34,  5.5, 0.20, 2.1, 0.80),
        # Pushes through the bone: fast, forceful, jerky strokes that wander (straightness drops fast with
        # speed -- the defining novice coupling).
        aggressive=  (0.36, 28.0, 0.85, 2.6, 0.78),
        # No settled technique: roughly expert medians but much wider spread in everything.
        inconsistent=(0.40, 10.0, 0.32, 2.2, 0.80),
        # A senior resident: close to expert, but lighter on the drill and a little less smooth.
        near_expert= (0.40, 10.0, 0.30, 2.0, 0.85),
        near_expert_spread=dict(sd_speed=0.45, sd_force=0.30, straight_on_speed=0.40),
    ),
    gap=0.18,
    style_sd=STYLE_SD,
)

# D2, posterior tympanotomy: opening the facial recess between the facial nerve and the chorda tympani
# with a small diamond burr.  Everyone works finer and slower, with less force and very straight strokes;
# an expert's stroke here is shorter and slower than a novice's mastoidectomy stroke.  Novice errors are
# different too: the aggressive type carries mastoidectomy habits (far too fast and forceful next to the
# nerve), and the hesitant type is hard to tell from a careful expert except by force and smoothness.
TYMPAN_EXPERT = Mode(duration=0.55, speed=5.0, force=0.28, jerk=1.30, straight=0.94,
                     sd_duration=0.40, sd_speed=0.35, sd_force=0.22,
                     straight_on_speed=0.10, straight_on_jerk=0.30)
TYMPANOTOMY = Procedure(
    name="tympanotomy",
    n_expert=9_000,
    n_novice=5_000,
    sessions_expert=(2, 3),
    sessions_novice=(2, 3),
    expert=TYMPAN_EXPERT,
    # The same four behaviour types, scaled to the finer task.  Small errors in force and smoothness
    # matter more here, so every novice type is clearly lighter (or, if aggressive, heavier) and less
    # smooth and straight than an expert -- even the near-expert resident.
    novice_types=novice_modes(
        #             duration speed force jerk straight
        hesitant=    (0.42,  2.0, 0.08, 2.6, 0.76),
        aggressive=  (0.42, 13.0, 0.60, 2.6, 0.77),
        inconsistent=(0.50,  3.4, 0.13, 2.7, 0.76),
        near_expert= (0.52,  3.4, 0.11, 2.8, 0.76),
        near_expert_spread=dict(sd_speed=0.40, sd_force=0.28, straight_on_speed=0.40),
    ),
    gap=0.30,
    # Next to the facial nerve even experts spend more of their time in careful, slow strokes (1.8 x the
    # share they have in the mastoidectomy) ...
    careful_scale=1.8,
    # ... but they rarely hurry there: fast, rough strokes next to the facial nerve are a novice's error.
    hurried_share=0.2,
    # An expert's careful stroke here is still clearly better than a novice's (70 % of the way, not 75 %).
    off_blend=0.70,
    # A novice manages far fewer expert-level strokes than in the (easier) mastoidectomy, where they have
    # also had more practice: 0.25 x their mastoidectomy share at the start, plus what they learn.
    good_scale=0.25,
    style_sd=STYLE_SD,
)

# fmt: on

PROCEDURES = {p.name: p for p in (MASTOIDECTOMY, TYMPANOTOMY)}

# ----------------------------------------------------------------------------------------------------------
# The cohort: 7 experts, 12 novices (the paper's), each novice with a fixed behaviour type
# ----------------------------------------------------------------------------------------------------------

N_EXPERTS = 7
# Types are assigned, not drawn, so every seed has a mix of behaviours (and some novices that are easy to
# recognise and some that are not).
# fmt: off
NOVICE_TYPES = ["hesitant", "aggressive", "inconsistent", "near_expert",
                "hesitant", "aggressive", "inconsistent", "hesitant",
                "aggressive", "near_expert", "inconsistent", "hesitant"]
# fmt: on


@dataclass
class Participant:
    pid: str
    label: str  # "expert" / "novice"
    kind: str  # "expert" or a novice type
    offsets: dict[str, dict[str, float]]  # per procedure: random effects on the medians
    sd_scale: dict[str, float]  # per procedure: personal consistency
    p_good: float  # novices: share of expert-like strokes in the first session
    learn: float  # novices: how fast they improve per session (0..1 scale)
    p_off: float  # experts: share of novice-like (careful or hurried) strokes
    weight: float  # relative amount of data (some people simply drilled more)


def make_cohort(rng: np.random.Generator) -> list[Participant]:
    """Draw the 19 participants' personal styles (shared by both procedures, plus a procedure-specific
    part, because the same surgeons did both in the paper)."""
    people = []
    for i in range(N_EXPERTS + len(NOVICE_TYPES)):
        expert = i < N_EXPERTS
        pid = f"E{i + 1:02d}" if expert else f"N{i - N_EXPERTS + 1:02d}"
        # Personal style: a person-level effect common to both procedures plus a procedure-level one.
        # Novices differ more from each other than experts do (experts converge on a technique).
        scale = 1.0 if expert else 1.3
        common = {k: rng.normal(0, 0.7 * s * scale) for k, s in MASTOIDECTOMY.style_sd.items()}
        offsets = {}
        for proc in PROCEDURES.values():
            offsets[proc.name] = {k: common[k] + rng.normal(0, 0.7 * s * scale) for k, s in proc.style_sd.items()}
        people.append(
            Participant(
                pid=pid,
                label="expert" if expert else "novice",
                kind="expert" if expert else NOVICE_TYPES[i - N_EXPERTS],
                offsets=offsets,
                # Some people are simply more consistent than others.
                sd_scale={p: float(np.exp(rng.normal(0, 0.10))) for p in PROCEDURES},
                # Novices start with a few to ~30 % expert-like strokes (beta(1.5, 10), mean 13 %: most are
                # low, a few are already fairly good) and improve over sessions at individual rates (+1.5 to
                # +5 points per session).
                p_good=float(rng.beta(1.5, 10.0)) if not expert else 1.0,
                learn=float(rng.uniform(0.015, 0.05)) if not expert else 0.0,
                # Experts: 8-18 % novice-looking strokes (more in the tympanotomy, see careful_scale).
                p_off=float(rng.uniform(0.08, 0.18)) if expert else 0.0,
                weight=float(rng.lognormal(0, 0.25)),
            )
        )
    return people


# ----------------------------------------------------------------------------------------------------------
# Sampling strokes
# ----------------------------------------------------------------------------------------------------------


def markov_states(rng: np.random.Generator, n: int, p_bad: float, mean_run: float = 4.0) -> np.ndarray:
    """Boolean "bad stroke" sequence from a 2-state Markov chain with stationary share ``p_bad``.

    Trainees do not alternate good and bad strokes at random: they have runs of good and bad strokes
    (a difficult region, losing confidence, regaining it).  With switching probabilities proportional to
    the stationary shares, the lag-1 correlation of the state is 1 - 1/mean_run."""
    p_bad = float(np.clip(p_bad, 0.0, 1.0))
    total = 1.0 / mean_run
    to_bad, to_good = p_bad * total, (1 - p_bad) * total
    u = rng.random(n)
    states = np.empty(n, dtype=bool)
    state = rng.random() < p_bad
    for i in range(n):
        states[i] = state
        state = (u[i] >= to_good) if state else (u[i] < to_bad)
    return states


def ar1(rng: np.random.Generator, n: int, sd: float, phi: float = 0.985) -> np.ndarray:
    """Slow within-session drift (fatigue, warming up, moving to a harder region): an AR(1) process with
    stationary standard deviation ``sd``."""
    eps = rng.normal(0, sd * np.sqrt(1 - phi**2), n)
    out = np.empty(n)
    x = rng.normal(0, sd)
    for i in range(n):
        x = phi * x + eps[i]
        out[i] = x
    return out


def sample_strokes(rng: np.random.Generator, modes: list[Mode], which: np.ndarray) -> pd.DataFrame:
    """Draw one stroke per entry of ``which`` (index into ``modes``), with the physical couplings."""
    n = len(which)

    def per(attr):
        return np.array([getattr(m, attr) for m in modes])[which]

    z = rng.standard_normal((5, n))
    # Duration first (log-normal); then speed, which rises with duration: a longer stroke has more time
    # at cruising speed, so its mean speed is higher.
    log_t = np.log(per("duration")) + per("sd_duration") * z[0]
    log_v = np.log(per("speed")) + per("speed_on_duration") * (log_t - np.log(per("duration"))) + per("sd_speed") * z[1]
    dev_v = log_v - np.log(per("speed"))
    # Length is not an independent metric: path length = mean speed x duration.  The small multiplicative
    # noise stands for segmentation and sampling error of the simulator (speed is averaged per frame).
    duration = np.exp(log_t)
    speed = np.exp(log_v)
    length = speed * duration * np.exp(rng.normal(0, 0.04, n))
    # Force goes up with speed (removing more bone per second needs more pressure).
    force = np.exp(np.log(per("force")) + per("force_on_speed") * dev_v + per("sd_force") * z[2])
    # Jerkiness >= 1 (1 = minimum-jerk movement); faster strokes are somewhat jerkier.
    jerk = 1.0 + (per("jerk") - 1.0) * np.exp(per("jerk_on_speed") * dev_v / 0.4 + per("sd_jerk") * z[3])
    dev_j = np.log(jerk - 1.0) - np.log(per("jerk") - 1.0)
    # Straightness (logit-normal) drops with speed and jerk -- strongly for novices, mildly for experts --
    # and for very short strokes, where hand tremor (~0.1 mm) is large relative to the chord.
    s0 = (per("straight") - STRAIGHTNESS_FLOOR) / (1 - STRAIGHTNESS_FLOOR)
    logit_s = (
        np.log(s0 / (1 - s0))
        - per("straight_on_speed") * dev_v
        - per("straight_on_jerk") * dev_j
        - 0.35 * np.clip(np.log(1.5 / length), 0, None)
        + per("sd_straight") * z[4]
    )
    straightness = STRAIGHTNESS_FLOOR + (1 - STRAIGHTNESS_FLOOR) / (1 + np.exp(-logit_s))
    # Mean |acceleration| of a stroke follows from its kinematics: minimum-jerk value 3.75 v / T, times the
    # jerkiness, plus the centripetal part of a wandering (non-straight) path.
    acceleration = MIN_JERK_CONSTANT * speed / duration * jerk * (1 + 1.5 * (1 - straightness))
    return pd.DataFrame(
        {
            "stroke_length": length,
            "drill_speed": speed,
            "acceleration": acceleration,
            "duration": duration,
            "straightness": straightness,
            "drill_force": force,
        }
    )


def session_modes(proc: Procedure, person: Participant, progress: float) -> tuple[list[Mode], float]:
    """The stroke modes of ``person`` in a session -- [good, bad] for a novice, [good, careful, hurried]
    for an expert -- and the share of strokes that are not "good".

    ``progress`` is how far a novice has come (0 at the first session).  Learning shows up twice: more
    expert-like strokes, and bad strokes that are less bad.  The participant's style offsets apply to
    both modes -- a heavy-handed person is heavy-handed in good and bad strokes alike."""
    off = person.offsets[proc.name]
    sd = person.sd_scale[proc.name]
    good = proc.expert.shifted(off, sd)
    if person.label == "expert":
        # An expert's off strokes are part-way between their own stroke and a novice's: slow and light
        # near the sinus, dura or facial nerve ("careful", towards hesitant), or fast and rough during
        # bulk removal or a repositioning sweep ("hurried", towards aggressive).  Part-way, because an
        # expert slowing down still keeps more force and control than a novice.
        careful = blend(good, proc.novice_types["hesitant"].shifted(off, sd), proc.off_blend)
        hurried = blend(good, proc.novice_types["aggressive"].shifted(off, sd), proc.off_blend)
        return [good, careful, hurried], person.p_off * proc.careful_scale
    bad_type = proc.novice_types[person.kind].shifted(off, sd)
    bad = blend(bad_type, good, min(0.6, 0.5 * progress))
    p_good = min(0.85, person.p_good * proc.good_scale + progress)
    return [good, bad], 1.0 - p_good


def simulate_session(
    rng: np.random.Generator,
    proc: Procedure,
    person: Participant,
    session_no: int,
    n_strokes: int,
    progress: float,
    sid: str | None = None,
) -> pd.DataFrame:
    modes, p_bad = session_modes(proc, person, progress)
    bad = markov_states(rng, n_strokes, p_bad)
    which = bad.astype(int)
    if len(modes) == 3:
        # An expert's off stroke is careful or hurried; which one depends on the moment, not on a run.
        which[bad & (rng.random(n_strokes) < proc.hurried_share)] = 2
    # Slow drift of speed and force within the session, shared by good and bad strokes.
    drift_v = ar1(rng, n_strokes, 0.08)
    drift_f = ar1(rng, n_strokes, 0.06)

    def draw(idx: np.ndarray) -> pd.DataFrame:
        out = sample_strokes(rng, modes, which[idx])
        out["drill_speed"] *= np.exp(drift_v[idx])
        out["stroke_length"] *= np.exp(drift_v[idx])  # keeps length = speed x duration
        out["acceleration"] *= np.exp(drift_v[idx])
        out["drill_force"] *= np.exp(drift_f[idx])
        return out.set_index(idx)

    strokes = draw(np.arange(n_strokes))
    # Strokes outside the physical ranges are redrawn, not clipped: the simulator's segmenter splits an
    # over-long motion and drops a too-short one, so the recorded metrics are a *truncated* distribution.
    # Redrawing the whole stroke keeps its metrics consistent with each other (clipping only the length
    # would break length = speed x duration) and avoids piles of values at the bounds.
    for _ in range(50):
        out = np.zeros(n_strokes, dtype=bool)
        for name, spec in SCHEMA.items():
            out |= (strokes[name] < spec["lower"]).to_numpy() | (strokes[name] > spec["upper"]).to_numpy()
        if not out.any():
            break
        strokes.loc[out] = draw(np.flatnonzero(out))
    strokes = strokes.reset_index(drop=True)
    # Timing: strokes follow each other with a short log-normal gap; hesitant novices pause longer, and
    # everyone occasionally stops for several seconds (repositioning, irrigating, looking at the view).
    # (We do not emit a stroke per 15 Hz frame: strokes are segmented motions, so a stroke starts after
    # the previous one ended.)
    gap_median = proc.gap * (2.0 if person.kind == "hesitant" else 1.0)
    gaps = rng.lognormal(np.log(gap_median), 0.6, n_strokes)
    pauses = rng.random(n_strokes) < 0.02
    gaps[pauses] += rng.uniform(2.0, 15.0, pauses.sum())
    start = rng.uniform(2.0, 10.0)  # setting up before the first stroke
    times = start + np.concatenate([[0.0], np.cumsum(strokes["duration"].to_numpy() + gaps)[:-1]])
    head = pd.DataFrame(
        {
            "participant": person.pid,
            "session": sid or f"{person.pid}-S{session_no}",
            "stroke": np.arange(1, n_strokes + 1),
            "time": times,
            "label": person.label,
        }
    )
    return pd.concat([head, strokes], axis=1)


def finalize(df: pd.DataFrame) -> pd.DataFrame:
    """Round to logged precision, clip into the schema's ranges (a safety net: out-of-range strokes were
    already redrawn) and check that no NaNs slipped in."""
    df = df.copy()
    for name, spec in SCHEMA.items():
        df[name] = df[name].clip(spec["lower"], spec["upper"]).round(spec["decimals"])
    df["time"] = df["time"].round(3)
    df["stroke"] = df["stroke"].astype(int)
    assert not df.isna().any().any(), "generator produced NaNs"
    return df[ID_COLUMNS + FEATURES]


def split_counts(rng: np.random.Generator, total: int, weights: np.ndarray) -> np.ndarray:
    """Integer counts proportional to ``weights`` summing exactly to ``total``."""
    raw = total * weights / weights.sum()
    counts = np.floor(raw).astype(int)
    rest = total - counts.sum()
    counts[np.argsort(raw - counts)[::-1][:rest]] += 1
    return counts


def simulate_procedure(rng: np.random.Generator, proc: Procedure, cohort: list[Participant]) -> pd.DataFrame:
    frames = []
    for label, total, srange in (
        ("expert", proc.n_expert, proc.sessions_expert),
        ("novice", proc.n_novice, proc.sessions_novice),
    ):
        group = [p for p in cohort if p.label == label]
        per_person = split_counts(rng, total, np.array([p.weight for p in group]))
        for person, n_person in zip(group, per_person, strict=False):
            n_sessions = int(rng.integers(srange[0], srange[1] + 1))
            # Sessions differ in length (some runs are cut short).
            per_session = split_counts(rng, n_person, rng.uniform(0.6, 1.4, n_sessions))
            for s, n in enumerate(per_session, start=1):
                progress = person.learn * (s - 1)
                frames.append(simulate_session(rng, proc, person, s, int(n), progress))
    return finalize(pd.concat(frames, ignore_index=True))


# ----------------------------------------------------------------------------------------------------------
# Single-session files for upload (NOT part of the training CSVs)
# ----------------------------------------------------------------------------------------------------------


def make_sessions(rng: np.random.Generator, cohort: list[Participant]) -> dict[str, pd.DataFrame]:
    """Sessions recorded *after* the training data: a new trainee, N13, over four weekly sessions
    (clear improvement), a later session of a known expert, and N13's first tympanotomy.

    They are kept out of the training CSVs so that a model trained on ``mastoidectomy.csv`` sees them as
    genuinely new data -- the paper's "unknown novice" scenario."""
    # The new trainee is a typical aggressive beginner (no personal offsets, so the demo tells a clear
    # story) who learns steadily over four weekly sessions.
    n13 = Participant(
        pid="N13",
        label="novice",
        kind="aggressive",
        offsets={p: {k: 0.0 for k in PROCEDURES[p].style_sd} for p in PROCEDURES},
        sd_scale={p: 1.0 for p in PROCEDURES},
        p_good=0.08,
        learn=0.0,
        p_off=0.0,
        weight=1.0,
    )
    out = {}
    for s, (n, progress) in enumerate([(320, 0.0), (300, 0.15), (280, 0.30), (260, 0.45)], start=1):
        out[f"novice13_session{s}.csv"] = simulate_session(rng, MASTOIDECTOMY, n13, s, n, progress)
    # The latest session has not been labelled yet: the simulator exports it without a label column.
    out["novice13_session4.csv"] = out["novice13_session4.csv"].drop(columns="label")
    expert = next(p for p in cohort if p.pid == "E03")
    last = 7  # E03 has at most 6 sessions in the training data
    out["expert03_session7.csv"] = simulate_session(rng, MASTOIDECTOMY, expert, last, 300, 0.0)
    out["tympanotomy_novice13_session1.csv"] = simulate_session(rng, TYMPANOTOMY, n13, 1, 200, 0.0)
    return {k: finalize_session(v) for k, v in out.items()}


def finalize_session(df: pd.DataFrame) -> pd.DataFrame:
    has_label = "label" in df.columns
    if not has_label:
        df = df.assign(label="novice")
    df = finalize(df)
    return df if has_label else df.drop(columns="label")


# ----------------------------------------------------------------------------------------------------------
# Main
# ----------------------------------------------------------------------------------------------------------


def write_schema(path: Path) -> None:
    features = {
        name: {k: spec[k] for k in ("unit", "description", "lower", "upper", "mutable", "derived") if k in spec}
        for name, spec in SCHEMA.items()
    }
    path.write_text(
        json.dumps({"version": 2, "features": features}, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
    )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=2017, help="random seed (default 2017)")
    ap.add_argument(
        "--out",
        type=Path,
        default=Path(__file__).resolve().parent,
        help="output directory (default: the directory of this script)",
    )
    args = ap.parse_args(argv)

    out = args.out
    (out / "sessions").mkdir(parents=True, exist_ok=True)
    # One independent stream per output so that changing one part does not reshuffle the others.
    cohort_rng, d1_rng, d2_rng, sess_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(args.seed).spawn(4)
    )
    cohort = make_cohort(cohort_rng)
    for proc, rng in ((MASTOIDECTOMY, d1_rng), (TYMPANOTOMY, d2_rng)):
        df = simulate_procedure(rng, proc, cohort)
        df.to_csv(out / f"{proc.name}.csv", index=False)
        counts = df["label"].value_counts()
        print(
            f"{proc.name}.csv: {len(df)} strokes ({counts.get('expert', 0)} expert, "
            f"{counts.get('novice', 0)} novice), {df['session'].nunique()} sessions"
        )
    write_schema(out / "schema.json")
    for name, df in make_sessions(sess_rng, cohort).items():
        df.to_csv(out / "sessions" / name, index=False)
        print(f"sessions/{name}: {len(df)} strokes")
    print("novice types: " + ", ".join(f"{p.pid}={p.kind}" for p in cohort if p.label == "novice"))


if __name__ == "__main__":
    main()
