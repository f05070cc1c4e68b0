"""A simulated person built from motor-control laws (the study's default operator).

:class:`MotorOperator` is the :class:`~hrcdsl.sim.operator.SimulatedOperator`
(same hand–robot coupling, same "let the robot do it" and re-plan rules)
with the timing and accuracy of its movements taken from published laws of
human motor control instead of a fixed plan speed. Every parameter and its
source is listed in ``docs/study.md`` ("The simulated operator"); all SI.

* **Reaction time.** Every re-plan (after a tap, when the robot stops
  heading their way, after a missed positioning) waits a reaction time
  drawn per event from a log-normal distribution around the person's mean
  simple reaction time (``reaction_delay``, coefficient of variation
  ``reaction_cv``): :func:`reaction_time`.
* **Fitts' law.** An aimed movement from distance ``D`` into a target of
  width ``W = 2·radius`` (the target's own ``radius``) lasts
  ``MT = a + b·ID`` with ``ID = log2(2D/W)`` bits (Fitts 1954):
  :func:`fitts_time`. ``b`` is the slope for *hand-guiding* the robot's
  admittance (calibrated on the paper's Passive row, see ``docs/study.md``).
* **Minimum-jerk reaching.** The hand follows the minimum-jerk path (Flash &
  Hogan 1985) of duration ``T = max(MT, 1.875·D/v_peak)``: the Fitts time,
  but never faster than the person's peak hand speed ``v_peak`` (the peak of
  a minimum-jerk profile is 1.875 × its mean speed, :data:`MINJERK_PEAK_RATIO`).
* **Endpoint scatter.** The movement aims at a point drawn around the
  target's centre with a standard deviation of ``W/4.133`` per horizontal
  axis: Fitts' *effective width* ``W_e = 4.133·σ`` is the nominal width when
  about 96 % of the movements end inside it (Welford 1968; MacKenzie 1992).
  When the end effector is not inside the target radius once the movement is
  over, the person notices it after a reaction time and makes a corrective
  movement — again under Fitts' law, from the distance that is left.

So the person pays for precise positioning wherever they position the tool
themselves (from far away and into the 2 cm radius in Passive), and pays
little where the robot brought it close (Guided and Proactive: the robot's
reach to the hole's area), without any parameter that depends on the mode.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hrcdsl.errors import HrcError
from hrcdsl.sim.operator import (
    OperatorParams,
    OperatorState,
    SimulatedOperator,
    Vec,
    check_params,
)

MINJERK_PEAK_RATIO = 1.875
"""Peak over mean speed of a minimum-jerk movement: ``max ds/dτ`` of ``10τ³ − 15τ⁴ + 6τ⁵``."""
EFFECTIVE_WIDTH = 4.133
"""Fitts' effective width in standard deviations of the endpoint (±2.066 σ: 96 %)."""
FITTS_DISTANCE = 0.4
"""m: the reference movement whose Fitts time is recorded as ``plan_time`` (into 2 cm radius)."""
FITTS_WIDTH = 0.04
"""m: the reference target width of ``plan_time`` (a 2 cm radius)."""
HOMING_ZONE = 2.0
"""Target radii short of the goal where the primary submovement ends and homing-in starts."""
HOMING_MIN = 0.2
"""s: the shortest homing-in movement."""
HOMING_DUTY = 0.65
"""Fraction of every homing-in correction cycle spent pushing (calibrated on the Passive effort)."""
CORRECTION_PERIOD = 0.5
"""s: one visually guided correction cycle of homing-in, push then look (Craik 1947)."""


def fitts_id(distance: float, width: float) -> float:
    """Fitts' index of difficulty ``log2(2D/W)`` in bits (0 once ``D ≤ W/2``: already inside)."""
    if not (width > 0 and math.isfinite(width)):
        raise HrcError(f"Fitts' law needs a target width > 0 m, got {width}")
    return max(0.0, math.log2(2.0 * max(distance, 0.0) / width)) if distance > 0 else 0.0


def fitts_time(distance: float, width: float, a: float, b: float) -> float:
    """Movement time (s) ``a + b·log2(2D/W)`` for distance ``D`` (m) into width ``W`` (m)."""
    return a + b * fitts_id(distance, width)


def minjerk_duration(distance: float, width: float, a: float, b: float,
                     peak_speed: float) -> float:
    """Duration (s) of the hand's minimum-jerk movement: the Fitts time, capped by ``peak_speed``.

    ``T = max(a + b·ID, 1.875·D/v_peak)``: a movement is as slow as Fitts'
    law requires for its accuracy and never faster than the person's peak
    hand speed (m/s).
    """
    return max(fitts_time(distance, width, a, b), MINJERK_PEAK_RATIO * distance / peak_speed)


def reaction_time(rng: np.random.Generator, mean: float, cv: float) -> float:
    """One reaction time (s): log-normal with mean ``mean`` s and coefficient of variation ``cv``.

    Reaction times are right-skewed and strictly positive (Luce 1986); the
    log-normal with ``σ² = ln(1 + cv²)`` and ``μ = ln(mean) − σ²/2`` has
    exactly the given mean and CV. Deterministic for a seeded ``rng``.
    """
    if cv <= 0:
        return mean
    s2 = math.log1p(cv * cv)
    return float(rng.lognormal(math.log(mean) - s2 / 2.0, math.sqrt(s2)))


@dataclass(frozen=True, slots=True)
class HumanParams(OperatorParams):
    """One person of the motor-control model (SI; sources in ``docs/study.md``).

    Inherits the hand–robot coupling of :class:`OperatorParams` (``stiffness``
    N/m, ``damping`` N·s/m, ``max_force`` N, force noise ``noise_std`` N over
    ``noise_tau`` s, the heading test). ``reaction_delay`` is the person's
    mean simple reaction time (s) and ``reaction_cv`` its per-event
    coefficient of variation; ``fitts_a`` (s) and ``fitts_b`` (s/bit) their
    Fitts' law for hand-guiding the robot; ``peak_speed`` (m/s) their peak
    hand speed. ``plan_time`` is derived: the Fitts time of a 0.4 m movement
    into a 2 cm radius (what ``runs.csv`` records in that column).
    """

    reaction_cv: float = 0.25
    fitts_a: float = 0.1
    fitts_b: float = 1.0
    peak_speed: float = 0.2
    homing_duty: float = HOMING_DUTY
    correction_period: float = CORRECTION_PERIOD

    def __post_init__(self) -> None:
        OperatorParams.__post_init__(self)
        check_params({"peak_speed": self.peak_speed, "correction_period": self.correction_period},
                     {"reaction_cv": self.reaction_cv, "fitts_a": self.fitts_a,
                      "fitts_b": self.fitts_b})
        if not (math.isfinite(self.homing_duty) and 0 < self.homing_duty <= 1):
            raise HrcError("operator parameter homing_duty must lie in (0, 1], "
                           f"got {self.homing_duty}")
        if self.reaction_delay <= 0:
            raise HrcError("the motor model needs a mean reaction time > 0 s")
        object.__setattr__(self, "plan_time",
                           fitts_time(FITTS_DISTANCE, FITTS_WIDTH, self.fitts_a, self.fitts_b))

    @staticmethod
    def sample(rng: np.random.Generator) -> HumanParams:
        """A person drawn from the published distributions (``docs/study.md``, one ``rng``).

        Normal draws (truncated to plausible ranges) around the population
        means: hand stiffness 300 ± 75 N/m, damping 15 ± 4 N·s/m, mean
        reaction time 0.25 ± 0.04 s, Fitts slope ``HAND_GUIDING_B`` ± 20 %,
        intercept 0.1 ± 0.03 s, peak hand speed 0.6 ± 0.12 m/s, hand-force
        tremor 0.5 ± 0.15 N; the force saturation 60 ± 8 N.
        """
        def normal(mean: float, sd: float, lo: float, hi: float) -> float:
            return float(np.clip(rng.normal(mean, sd), lo, hi))

        return HumanParams(
            stiffness=normal(300.0, 75.0, 150.0, 600.0),
            damping=normal(15.0, 4.0, 5.0, 30.0),
            reaction_delay=normal(0.25, 0.04, 0.15, 0.40),
            max_force=normal(60.0, 8.0, 40.0, 80.0),
            noise_std=normal(NOISE_STD, 0.3 * NOISE_STD, 0.1 * NOISE_STD, 3.0 * NOISE_STD),
            fitts_a=normal(0.1, 0.03, 0.0, 0.3),
            fitts_b=normal(HAND_GUIDING_B, 0.2 * HAND_GUIDING_B, 0.4 * HAND_GUIDING_B,
                           1.6 * HAND_GUIDING_B),
            peak_speed=normal(0.2, 0.03, 0.12, 0.25),
        )


HAND_GUIDING_B = 6.9
"""s/bit: the population's mean Fitts slope for hand-guiding the robot (calibrated on Passive)."""
NOISE_STD = 0.3
"""N: the population's mean hand-force tremor (std of the coloured force noise)."""


class MotorOperator(SimulatedOperator):
    """A :class:`SimulatedOperator` whose movements follow Fitts' law (module docstring).

    ``targets``, ``order``, ``seed`` and ``radii`` (the targets' radii in m,
    the width of every aimed movement is twice the radius) as for
    :class:`SimulatedOperator`; ``params`` a :class:`HumanParams`.
    """

    def __init__(self, targets: Mapping[str, Vec], order: Sequence[str],
                 params: HumanParams | None = None, seed: int = 0,
                 radii: Mapping[str, float] | None = None) -> None:
        self.human = params or HumanParams()
        super().__init__(targets, order, self.human, seed=seed, radii=radii)
        self._plan_end: float | None = None
        self._homing = False
        self._fitts_end = 0.0
        self._home_t0: float | None = None
        self.corrections = 0
        """Corrective movements made after a movement ended outside the target radius."""

    def force(self, t: float, x: Vec, v: Vec, robot_tapping: bool = False,
              robot_goal: Vec | None = None) -> Vec:
        """The hand's force (N); see :meth:`SimulatedOperator.force` and the module docstring."""
        paused = self._pausing(t)
        if paused and self._plan_end is not None and self._last_t is not None:
            # the plan's clock stands still while the person looks
            dt = max(t - self._last_t, 0.0)
            self._plan_t0 += dt
            self._plan_end += dt
        key = self.target
        if (key is not None and self.state is OperatorState.PUSHING
                and self._plan_end is not None and t >= self._plan_end and not robot_tapping):
            d = goal_distance(self._goals[key], x)
            if d > self._hold[key] and self._homing:
                self._home(t, x, v)
            elif d > self._hold[key]:
                # the movement is over and the tool is not in the hole: look, then correct
                self._plan_end = None
                self.corrections += 1
                self.state = OperatorState.REACTING
                self._react_at = self._delay(t)
        f = super().force(t, x, v, robot_tapping, robot_goal)
        if paused and self._pausing(t):
            return np.zeros(3)
        return f

    # --- the laws -------------------------------------------------------------------

    def _pausing(self, t: float) -> bool:
        """Whether the person is between two homing-in corrections at ``t`` (hand off, looking).

        Homing-in is intermittent (Craik 1947; Miall, Weir & Stein 1993): a
        push for ``homing_duty`` of every ``correction_period``, then a pause.
        """
        if self._home_t0 is None or self.state is not OperatorState.PUSHING:
            return False
        p = self.human
        phase = ((t - self._home_t0) / p.correction_period) % 1.0
        return phase >= p.homing_duty

    def _delay(self, t: float) -> float:
        p = self.human
        return t + reaction_time(self._rng, p.reaction_delay, p.reaction_cv)

    def _start_plan(self, t: float, x: Vec, v: Vec, goal: Vec) -> None:
        """An aimed movement to ``goal`` taking Fitts' time: a primary submovement, then homing-in.

        The primary submovement (minimum jerk at the person's peak speed)
        undershoots, ending ``HOMING_ZONE`` target radii short of the goal
        (Elliott et al. 2001: primary movements land short; the corrections
        that follow are slow and visually guided); the homing-in phase then
        brings the tool from there into the target so that it enters the
        target radius when Fitts' time ``a + b·ID`` for the whole movement is
        up (:meth:`_home`). A movement that starts within the homing zone is
        all homing-in.
        """
        p = self.human
        d = goal_distance(goal, x)
        r = self._width() / 2.0
        self._fitts_end = t + fitts_time(d, 2.0 * r, p.fitts_a, p.fitts_b)
        zone = HOMING_ZONE * r
        self.replans += 1
        self._home_t0 = None
        if d > zone + 1e-6:
            aim = goal + (x - goal) * (zone / d)
            self._homing = True
            self._plan(t, x, v, aim, max(MINJERK_PEAK_RATIO * (d - zone) / p.peak_speed, 1e-3))
        else:
            self._homing = False
            self._home(t, x, v)

    def _home(self, t: float, x: Vec, v: Vec) -> None:
        """Homing-in: a slow minimum-jerk movement that comes to rest when Fitts' time is up.

        The hand aims at a point scattered around the target's centre (σ =
        ``W/4.133`` per horizontal axis: Fitts' effective width, 96 % of the
        endpoints inside the target) and arrives there at rest at the end of
        the movement's Fitts time (at least :data:`HOMING_MIN` from now). The
        primary movement ended at rest, so homing-in starts from rest (a start
        at the end effector's residual velocity would carry it through the
        target on a slow plan).
        """
        key = self.target
        assert key is not None
        aim = self._goals[key] + (self._width() / EFFECTIVE_WIDTH) * self._scatter()
        self._homing = False
        T = max(self._fitts_end - t, HOMING_MIN)
        p = self.human
        self._plan(t, x, np.zeros(3), aim, T * p.homing_duty)  # pushing time; pauses add the rest
        self._home_t0 = t

    def _plan(self, t: float, x: Vec, v: Vec, aim: Vec, T: float) -> None:
        self._plan_t0 = t
        self._plan_T = T
        self._plan_x0 = x.copy()
        self._plan_dx = aim - x
        self._plan_v0 = v.copy()
        self._plan_end = t + T
        self.state = OperatorState.PUSHING
        self._confirmed_at = None

    def _width(self) -> float:
        key = self.target
        return 2.0 * (self._hold[key] if key is not None else 0.02)

    def _scatter(self) -> Vec:
        """A unit-variance endpoint error in the horizontal plane (the holes' plane)."""
        e = np.zeros(3)
        e[:2] = self._rng.standard_normal(2)
        return e


def goal_distance(goal: Vec, x: Vec) -> float:
    """``‖goal − x‖`` (m)."""
    d = goal - x
    return math.sqrt(float(d @ d))


def make_operator(targets: Mapping[str, Vec], order: Sequence[str], params: OperatorParams,
                  seed: int, radii: Mapping[str, float]) -> SimulatedOperator:
    """The operator model for ``params``: :class:`MotorOperator` for :class:`HumanParams`."""
    if isinstance(params, HumanParams):
        return MotorOperator(targets, order, params, seed=seed, radii=radii)
    return SimulatedOperator(targets, order, params, seed=seed, radii=radii)


__all__ = ["EFFECTIVE_WIDTH", "HAND_GUIDING_B", "MINJERK_PEAK_RATIO", "HumanParams",
           "MotorOperator", "fitts_id", "fitts_time", "make_operator", "minjerk_duration",
           "reaction_time"]
