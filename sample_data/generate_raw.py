#!/usr/bin/env python
"""Generate synthetic raw simulator logs (drill-tip samples) whose strokes follow the sample data's distributions.

``generate.py`` draws stroke *metrics* (length, speed, acceleration, duration, straightness, force) for each
participant and session. This script turns the strokes of a session into the trajectory a simulator would log:
time, x, y, z (mm), force (N), drill on/off and a magnification context column, sampled at 15-100 Hz with sensor
noise, together with the true stroke boundaries. It reuses ``generate.py``'s cohort, procedures and
``simulate_session`` unchanged (the stroke tables it writes stay byte for byte the same).

How a stroke is drawn (every choice, and why):

* **Speed.** The drill leaves rest with a short speed-up (a raised-cosine ramp of 5-15 ms) to its cruising speed
  and stops the same way: a drilling stroke is a deliberate sweep, not a slow bell-shaped reach. The true start
  and end of a stroke are the middles of its ramps (where the motion, seen as straight pieces, leaves and
  reaches rest). On the cruise the speed wobbles, ``1 + alpha sin(2 pi n t / T)``, tapered to zero near the ends
  (corrections happen mid-stroke); jerkier strokes wobble more and faster (3-12 Hz, but at most a quarter of the
  log's rate: a 15 Hz log cannot carry a 12 Hz correction, so the stroke tables' acceleration, which such logs
  report, must come from motion they can follow).
* **Path.** The heading turns steadily along the path by the angle that gives the stroke its straightness
  (a circular arc: chord / arc = sin(phi / 2) / (phi / 2)), plus a slow sideways weave for jerky strokes. The
  stroke lies in the session's drilling plane, tilted out of it by a few degrees.
* **Acceleration.** The wobble and weave amplitude is solved per stroke so that the mean |acceleration| of the
  noise-free path *as the log records it* (sampled at the log's rate on its own time grid, averaged as
  ``nnfb.trajectory.metrics`` averages at that rate) matches the stroke's value; where even the largest wobble
  falls short (the jerkiest novice strokes) the stroke keeps the largest. (Matching the 1 kHz path instead, as
  an earlier version did, put most of the acceleration into motion the log cannot show: the metric then read
  0.34 / 0.57 / 0.75 of the drawn value at 15 / 30 / 100 Hz, and a model trained on the tables rated most
  novice strokes expert-like.) The truth file's ``path_acceleration`` is that recorded value.
* **Between strokes.** The gap before the next stroke comes from the stroke table. A gap under ``min_pause``
  (0.15 s) is not a visible pause at 15-30 Hz, so it becomes a *reversal*: the drill stops for an instant and goes
  on in a direction at least ``min_corner`` (90 degrees) away. A share ``p_turn`` of boundaries are *turns*: the
  drill slows to 25-60 % of its speed and changes direction by at least ``min_corner`` without stopping. Longer
  gaps are *pauses* at rest; the next stroke sweeps back (paint-brush strokes) or heads somewhere else in the
  cavity. Direction changes are measured between the 60 ms of path before and after the boundary.
* **Drill and context.** In pauses over ``long_pause`` (1 s) the drill is usually switched off; while it is off
  the tip may be moved to another part of the cavity and the magnification may change. Without a drill column
  (``drill_column=False``) the tip rests through every pause, since then nothing in the log could tell such a
  move from a stroke.
* **Force** is the stroke's force with a slow +-10 % swing, a third of it while resting, 0 with the drill off.
* **Sensor.** Gaussian noise of ``noise_mm`` (0.05 mm, a haptic device's resolution) on each coordinate and
  0.01 N on the force; samples at exactly 1 / rate, times rounded to 0.1 ms.

Usage::

    python sample_data/generate_raw.py [--seed 2017] [--out sample_data/raw]

writes the small committed sample logs (``<name>.csv``) and their true boundaries (``<name>.truth.csv``).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(1, str(Path(__file__).resolve().parents[1]))
import generate as G  # noqa: E402  (the stroke-table generator next to this file)

from nnfb.trajectory import SegmentationParams, smoothing_samples  # noqa: E402  (the metrics' averaging)

DENSE_HZ = 1000.0  # the noise-free path is built at 1 kHz and sampled from there
J_GRID = np.linspace(0.0, 1.0, 9)  # jerkiness amplitude grid (0: smooth, 1: largest wobble)
PHI_GRID = np.linspace(0.0, 1.95 * np.pi, 64)  # total heading change of the arc
ALPHA_MAX, BETA_MAX = 0.6, 0.3  # largest speed wobble (relative) and sideways weave (rad)
WOBBLE_HZ = 12.0  # highest wobble frequency (the log's rate may bound it lower)
CORNER_WINDOW = 0.06  # s of path on each side over which a boundary's change of direction is measured
FEATURES = list(G.FEATURES)


@dataclass(frozen=True)
class RawSettings:
    """How a session's strokes become a raw log (see the module docstring)."""

    rate: float = 30.0  # Hz
    noise_mm: float = 0.05  # sensor noise, standard deviation per coordinate
    force_noise: float = 0.01  # N
    drill_column: bool = True
    context: bool = True  # a magnification column
    p_turn: float = 0.2
    min_corner_deg: float = 90.0
    min_pause: float = 0.15  # s
    long_pause: float = 1.0  # s
    p_drill_off: float = 0.8
    cavity_mm: float = 12.0
    ramp_ms: tuple[float, float] = (5.0, 15.0)


# ----------------------------------------------------------------------------------------------------------
# One stroke's noise-free path
# ----------------------------------------------------------------------------------------------------------


def _envelope(tau: np.ndarray, T: float, ramp: float, r0: float, r1: float) -> np.ndarray:
    """Relative speed: raised-cosine ramps of ``ramp`` s from r0 (start) and to r1 (end); 1 in between."""
    up = np.clip(tau * T / ramp, 0, 1)
    down = np.clip((1 - tau) * T / ramp, 0, 1)
    return np.minimum(
        r0 + (1 - r0) * (0.5 - 0.5 * np.cos(np.pi * up)), r1 + (1 - r1) * (0.5 - 0.5 * np.cos(np.pi * down))
    )


def _taper(tau: np.ndarray, frac: float = 0.2) -> np.ndarray:
    u = np.clip(np.minimum(tau, 1 - tau) / frac, 0, 1)
    return 0.5 - 0.5 * np.cos(np.pi * u)


def _heading(
    u: np.ndarray, phi: np.ndarray | float, beta: np.ndarray | float, phase: float, cycles: int = 1
) -> np.ndarray:
    """Heading (rad) along the normalised path length u: an arc of total turn phi plus a weave of size beta."""
    return phi * (u - 0.5) + beta * (np.sin(2 * np.pi * cycles * u + phase) - np.sin(phase))


def _arc_turn(S: float, beta: np.ndarray, phase: float, cycles: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """For each weave size, the arc turn giving straightness S (and whether S is reachable at all)."""
    u = np.linspace(0.0, 1.0, 129)
    psi = _heading(u[None, None, :], PHI_GRID[None, :, None], beta[:, None, None], phase, cycles)
    chord = np.abs(np.trapezoid(np.exp(1j * psi), u, axis=-1))  # (J, PHI): chord / path length
    phi = np.zeros(len(beta))
    ok = chord[:, 0] >= S
    for j in np.flatnonzero(ok):
        below = np.flatnonzero(chord[j] < S)
        if below.size == 0:
            phi[j] = PHI_GRID[-1]
            continue
        i = below[0]
        frac = (chord[j, i - 1] - S) / (chord[j, i - 1] - chord[j, i])
        phi[j] = PHI_GRID[i - 1] + frac * (PHI_GRID[i] - PHI_GRID[i - 1])
    return phi, ok


def _paths(
    T: float,
    L: float,
    jerk: np.ndarray | float,
    phi: np.ndarray | float,
    env: np.ndarray,
    tau: np.ndarray,
    phases: np.ndarray,
    cycles: int = 1,
) -> np.ndarray:
    """Noise-free planar paths (one per jerk value) at DENSE_HZ: positions (J, m, 2)."""
    jerk = np.atleast_1d(jerk)
    phi = np.atleast_1d(phi)
    wobble = ALPHA_MAX * jerk[:, None] * _taper(tau)[None, :] * np.sin(2 * np.pi * cycles * tau + phases[0])
    speed = env[None, :] * (1 + wobble)
    s = np.concatenate([np.zeros((len(jerk), 1)), np.cumsum(0.5 * (speed[:, 1:] + speed[:, :-1]), axis=1)], axis=1)
    u = s / s[:, -1:]
    psi = _heading(u, phi[:, None], BETA_MAX * jerk[:, None], phases[1], 1)
    ds = np.diff(u, axis=1) * L
    step = 0.5 * (np.exp(1j * psi[:, 1:]) + np.exp(1j * psi[:, :-1])) * ds
    z = np.concatenate([np.zeros((len(jerk), 1)), np.cumsum(step, axis=1)], axis=1)
    return np.stack([z.real, z.imag], axis=2)


def _mean_abs_acceleration(xy: np.ndarray, dt: float) -> np.ndarray:
    a = np.diff(xy, n=2, axis=1) / dt**2
    return np.sqrt((a * a).sum(axis=2)).mean(axis=1)


def stroke_shape(
    rng: np.random.Generator,
    T: float,
    L: float,
    S: float,
    A: float,
    r0: float,
    r1: float,
    ramp: float,
    observe=None,
    max_hz: float = np.inf,
) -> tuple[np.ndarray, np.ndarray, float]:
    """The noise-free path of one stroke: times (s, from 0), planar positions (mm, from the origin), mean |a|.

    ``observe(times, paths)`` gives the mean |acceleration| each of the planar ``paths`` (J, m, 2) shows *as the
    log will record it* (sampled at the log's rate, averaged as the metrics average); without it, the dense path's
    own. The wobble is sized so that this observed value is ``A``; ``max_hz`` bounds the wobble's frequency.
    """
    ramp = min(ramp, T / 4)
    phases = rng.uniform(0, 2 * np.pi, 2)
    m = max(40, int(np.ceil(T * DENSE_HZ)) + 1)
    tau = np.linspace(0.0, 1.0, m)
    env = _envelope(tau, T, ramp, r0, r1)
    dt = T / (m - 1)

    def measure(paths: np.ndarray) -> np.ndarray:
        if observe is not None:
            seen = observe(tau * T, paths)
            if seen is not None:
                return seen
        return _mean_abs_acceleration(paths, dt)

    cycles = max(1, int(round(T * min(WOBBLE_HZ, max_hz))))
    phi, ok = _arc_turn(S, BETA_MAX * J_GRID, phases[1], 1)
    acc = np.full(len(J_GRID), np.inf)
    acc[ok] = measure(_paths(T, L, J_GRID[ok], phi[ok], env, tau, phases, cycles))
    if A <= acc[0]:
        jerk = 0.0
    else:
        valid = np.flatnonzero(np.isfinite(acc))
        rising = valid[acc[valid] >= np.maximum.accumulate(acc[valid])]  # a monotone subsequence for interp
        rising = rising[np.concatenate([[True], np.diff(acc[rising]) > 0])]
        jerk = float(np.interp(A, acc[rising], J_GRID[rising]))
    phi1, ok1 = _arc_turn(S, np.array([BETA_MAX * jerk]), phases[1], 1)
    xy = _paths(T, L, jerk, phi1 if ok1[0] else np.zeros(1), env, tau, phases, cycles)[0]
    return tau * T, xy, float(measure(xy[None])[0])


def observer(rate: float, t0: float, stroke_start: float, stroke_end: float, smoothing: int):
    """``observe`` for :func:`stroke_shape`: the mean |a| of a shape starting at ``t0`` (s, log time) as a log
    sampled at ``rate`` from time 0 records it between the stroke's true start and end, with the metrics'
    moving average of half-width ``smoothing`` samples (None when fewer than three samples fall in the stroke)."""
    from nnfb.trajectory.metrics import stroke_metrics

    def observe(times: np.ndarray, paths: np.ndarray) -> np.ndarray | None:
        k0 = int(np.ceil((t0 + times[0]) * rate - 1e-9))
        k1 = int(np.floor((t0 + times[-1]) * rate + 1e-9))
        s = min(max(int(np.rint(stroke_start * rate)), k0), k1) - k0
        e = min(max(int(np.rint(stroke_end * rate)), k0), k1) - k0
        if e - s < 2:
            return None
        grid = np.arange(k0, k1 + 1) / rate
        local = grid - t0
        out = np.empty(len(paths))
        for j, xy in enumerate(paths):
            q = np.column_stack(
                [np.interp(local, times, xy[:, 0]), np.interp(local, times, xy[:, 1]), np.zeros(len(grid))]
            )
            out[j] = stroke_metrics(grid, q, None, s, e, smoothing=smoothing)["acceleration"]
        return out

    return observe


# ----------------------------------------------------------------------------------------------------------
# A session: strokes placed one after the other, pauses, drill, sampling, noise
# ----------------------------------------------------------------------------------------------------------


def _rot(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _wrap(a: float) -> float:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _min_jerk(n: int) -> np.ndarray:
    s = np.linspace(0, 1, n)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def simulate_raw_session(
    rng: np.random.Generator, strokes: pd.DataFrame, settings: RawSettings = RawSettings()
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The raw log and the true strokes of one session's stroke table (rows in order, with ``time``).

    Returns ``(log, truth)``: the log's columns are participant, session, time, x, y, z, force, drill (if
    ``drill_column``) and magnification (if ``context``); ``truth`` has one row per stroke with its first and last
    row in the log (``start_row``, ``end_row``: the samples nearest its true start and end), their times, the kind
    of boundary before and after (pause, reversal, turn, start, end) and the stroke's target metrics.
    """
    cfg = settings
    n = len(strokes)
    durations = strokes["duration"].to_numpy(float)
    starts = strokes["time"].to_numpy(float)
    gaps = np.append(np.maximum(np.diff(starts) - durations[:-1], 0.0), 0.0)
    kind = np.array(["pause"] * n, dtype=object)
    kind[gaps < cfg.min_pause] = "reversal"
    kind[rng.random(n) < cfg.p_turn] = "turn"
    kind[-1] = "end"
    gaps[(kind == "turn") | (kind == "reversal")] = 0.0
    min_corner = np.deg2rad(cfg.min_corner_deg)
    # The log resolves motion up to a few samples per cycle, and the metrics average ``smoothing`` samples each
    # side: the wobble that makes a stroke's acceleration stays below both, so the log shows it.
    smoothing = smoothing_samples(SegmentationParams(), cfg.rate)
    max_hz = cfg.rate / 4.0
    # The session's drilling plane and origin in the simulator's frame.
    basis, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    origin = rng.uniform(-40, 40, 3)
    pieces: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []

    def add(t: np.ndarray | float, xyz: np.ndarray, f: np.ndarray | float, drill: int, mag: float) -> None:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        pieces.append(
            (
                t,
                np.broadcast_to(np.atleast_2d(xyz), (len(t), 3)),
                np.broadcast_to(f, t.shape),
                np.broadcast_to(drill, t.shape),
                np.broadcast_to(mag, t.shape),
            )
        )

    pos = np.zeros(3)
    magnification = 10.0
    t_cur = float(starts[0])
    t_log0 = round(max(0.0, t_cur - 1.0), 4)
    add(t_log0, pos, 0.0, 1, magnification)
    truth = []
    end_heading = chord_heading = rng.uniform(-np.pi, np.pi)
    rho_in = 0.0
    for k in range(n):
        row = strokes.iloc[k]
        T, L, S, A, F = (
            float(row[c]) for c in ("duration", "stroke_length", "straightness", "acceleration", "drill_force")
        )
        before = kind[k - 1] if k else "start"
        after = kind[k]
        ramp = rng.uniform(*cfg.ramp_ms) / 1000.0
        r1 = rng.uniform(0.25, 0.6) if after == "turn" else 0.0
        pre = ramp / 2 if before in ("pause", "start") else 0.0  # the true start is the middle of the ramp
        post = ramp / 2 if after in ("pause", "end") else 0.0
        tm = T + pre + post
        observe = observer(cfg.rate, t_cur - pre - t_log0, t_cur - t_log0, t_cur + T - t_log0, smoothing)
        st, xy, acc = stroke_shape(rng, tm, L, S, A, rho_in, r1, ramp, observe, max_hz)
        if rng.random() < 0.5:
            xy[:, 1] *= -1
        chord_ang = float(np.arctan2(xy[-1, 1], xy[-1, 0]))
        j0 = min(len(xy) - 1, max(2, int(round(CORNER_WINDOW / max(st[1], 1e-6)))))
        start_ang = float(np.arctan2(*(xy[j0] - xy[0])[::-1]))
        for _ in range(200):
            if before == "turn":
                rot = end_heading + rng.uniform(min_corner, np.pi) * rng.choice([-1, 1]) - start_ang
            elif k and rng.random() < 0.5:
                rot = chord_heading + np.pi + rng.normal(0, 0.2) - chord_ang  # sweep back (paint-brush)
            else:
                target = rng.uniform(-cfg.cavity_mm, cfg.cavity_mm, 2)
                rot = np.arctan2(*(target - pos[:2])[::-1]) + rng.normal(0, 0.3) - chord_ang
            if np.linalg.norm(pos[:2]) > cfg.cavity_mm and before != "turn" and rng.random() < 0.7:
                rot = np.arctan2(-pos[1], -pos[0]) + rng.normal(0, 0.4) - chord_ang  # back towards the middle
            if before not in ("turn", "reversal") or abs(_wrap(start_ang + rot - end_heading)) >= min_corner:
                break
        xy = xy @ _rot(rot).T
        tilt = np.tan(rng.normal(0, 0.1) - 0.05 * np.clip(pos[2], -3, 3))  # a few degrees, drifting back to z=0
        chord = xy[-1] / max(np.linalg.norm(xy[-1]), 1e-12)
        path = np.column_stack([xy, tilt * (xy @ chord)]) + pos
        force = F * (1 + 0.1 * np.sin(2 * np.pi * st / tm + rng.uniform(0, 2 * np.pi)))
        add(t_cur - pre + st, path, force, 1, magnification)
        truth.append((t_cur, t_cur + T, before, after, acc))
        pos = path[-1].copy()
        d_end = xy[-1] - xy[max(0, len(xy) - 1 - j0)]
        end_heading = float(np.arctan2(d_end[1], d_end[0]))
        chord_heading = chord_ang + rot
        rho_in = r1
        t_stop = t_cur + T + post
        if after == "pause":
            g = gaps[k]
            t_next = t_cur + T + g
            rest_force = 0.3 * F
            add(t_stop + 1e-4, pos, rest_force, 1, magnification)
            if g > cfg.long_pause and rng.random() < cfg.p_drill_off:
                off0, off1 = t_stop + 0.2 * (g - 0.1), t_next - 0.15 * g
                add(off0, pos, rest_force, 1, magnification)
                if rng.random() < 0.5:
                    magnification = float(rng.choice([6.0, 10.0, 16.0]))
                add(off0 + 1e-4, pos, 0.0, 0, magnification)
                if cfg.drill_column:  # reposition while the drill is off
                    target = np.append(rng.uniform(-cfg.cavity_mm, cfg.cavity_mm, 2), pos[2])
                    steps = 40
                    mv0, mv1 = off0 + 0.1 * (off1 - off0), off1 - 0.1 * (off1 - off0)
                    add(
                        np.linspace(mv0, mv1, steps),
                        pos + _min_jerk(steps)[:, None] * (target - pos),
                        0.0,
                        0,
                        magnification,
                    )
                    pos = target
                add(off1, pos, 0.0, 0, magnification)
                add(off1 + 1e-4, pos, rest_force, 1, magnification)
            add(t_next - 0.01, pos, rest_force, 1, magnification)
            t_cur = t_next
        else:
            t_cur = t_cur + T
    t_dense, p_dense, f_dense, d_dense, m_dense = (np.concatenate([p[i] for p in pieces]) for i in range(5))
    order = np.argsort(t_dense, kind="stable")
    t_dense, p_dense, f_dense, d_dense, m_dense = (a[order] for a in (t_dense, p_dense, f_dense, d_dense, m_dense))
    keep = np.concatenate([[True], np.diff(t_dense) > 1e-9])
    t_dense, p_dense, f_dense, d_dense, m_dense = (a[keep] for a in (t_dense, p_dense, f_dense, d_dense, m_dense))
    count = int(np.floor((t_dense[-1] + 0.5 - t_log0) * cfg.rate)) + 1
    t = t_log0 + np.arange(count) / cfg.rate
    xyz = np.column_stack([np.interp(t, t_dense, p_dense[:, i]) for i in range(3)])
    last = np.clip(np.searchsorted(t_dense, t, side="right") - 1, 0, None)  # drill and context: last value so far
    noisy = xyz + rng.normal(0, cfg.noise_mm, xyz.shape)
    world = noisy @ basis.T + origin
    force = np.maximum(0.0, np.interp(t, t_dense, f_dense) + rng.normal(0, cfg.force_noise, count))
    force[d_dense[last] == 0] = np.maximum(0.0, rng.normal(0, cfg.force_noise, int((d_dense[last] == 0).sum())))
    participant = str(strokes["participant"].iloc[0])
    session = str(strokes["session"].iloc[0])
    log = pd.DataFrame(
        {
            "participant": participant,
            "session": session,
            "time": np.round(t, 4),
            "x": world[:, 0],
            "y": world[:, 1],
            "z": world[:, 2],
            "force": force,
        }
    )
    if cfg.drill_column:
        log["drill"] = d_dense[last].astype(int)
    if cfg.context:
        log["magnification"] = m_dense[last]
    tr = pd.DataFrame(truth, columns=["start_time", "end_time", "cut_before", "cut_after", "path_acceleration"])
    tr.insert(0, "stroke", np.arange(1, n + 1))
    tr.insert(0, "session", session)
    tr.insert(0, "participant", participant)
    tr.insert(3, "start_row", np.rint((tr["start_time"] - t_log0) * cfg.rate).astype(int))
    tr.insert(4, "end_row", np.rint((tr["end_time"] - t_log0) * cfg.rate).astype(int))
    for column in FEATURES:
        tr[column] = strokes[column].to_numpy()
    return log, tr


def raw_session(
    seed: int,
    participant: str,
    n_strokes: int,
    settings: RawSettings = RawSettings(),
    *,
    stream: int = 0,
    procedure: str = "mastoidectomy",
    session: int = 1,
    progress: float = 0.0,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """A new raw session of one of the cohort's participants (``E01``-``E07``, ``N01``-``N12``).

    The cohort is drawn from ``seed`` exactly as ``generate.py`` draws it (with ``--seed 2017``, the participants
    of the shipped stroke tables, each with their personal style); the session's strokes and trajectory come from
    the independent stream ``stream`` of that seed, so different streams give different sessions. The session
    is called ``<participant>-R<session>`` (R for raw), apart from the tables' ``-S<k>`` sessions.
    """
    cohort = G.make_cohort(np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0]))
    person = next((p for p in cohort if p.pid == participant), None)
    if person is None:
        raise ValueError(f"unknown participant {participant!r}; use E01-E07 or N01-N12")
    strokes_rng, raw_rng = (np.random.default_rng(s) for s in np.random.SeedSequence([seed, 7919, stream]).spawn(2))
    strokes = G.simulate_session(
        strokes_rng, G.PROCEDURES[procedure], person, session, n_strokes, progress, sid=f"{participant}-R{session}"
    )
    return simulate_raw_session(raw_rng, G.finalize(strokes), settings)


# The committed sample logs: name -> (participant, strokes, rate, drill column). Small on purpose (~350 KB).
SAMPLES = {
    "expert_E03_30hz": ("E03", 60, 30.0, True),
    "novice_N02_30hz": ("N02", 60, 30.0, True),
    "novice_N05_15hz": ("N05", 60, 15.0, True),
    "expert_E05_100hz_nodrill": ("E05", 40, 100.0, False),
}


def write_csv(frame: pd.DataFrame, path: Path) -> None:
    """Write to a temporary name and rename into place (never a half-written file)."""
    tmp = path.with_name(path.name + ".tmp")
    frame.to_csv(tmp, index=False, lineterminator="\n")
    tmp.replace(path)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=2017, help="random seed (default 2017, as generate.py)")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "raw", help="output directory")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for i, (name, (pid, n, rate, drill)) in enumerate(SAMPLES.items()):
        settings = RawSettings(rate=rate, drill_column=drill)
        log, truth = raw_session(args.seed, pid, n, settings, stream=1 + i)
        log = log.round({"time": 4, "x": 3, "y": 3, "z": 3, "force": 3})
        if "magnification" in log:
            log["magnification"] = log["magnification"].astype(int)
        write_csv(log, args.out / f"{name}.csv")
        write_csv(truth.round(4), args.out / f"{name}.truth.csv")
        print(f"raw/{name}.csv: {len(log)} samples at {rate:g} Hz, {len(truth)} strokes of {pid}")


if __name__ == "__main__":
    main()
