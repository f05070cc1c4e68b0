"""The simulated operator: a person who knows the target order and pushes the end effector.

The model (all quantities SI; defaults in :class:`OperatorParams`):

* **Hand plan.** To go to its next target ``g`` the person plans a
  minimum-jerk hand path (Flash & Hogan 1985) from the end effector's position
  ``x0`` *and velocity* ``v0`` at that moment (the hand holds the end
  effector, so it starts moving with it), ending at rest on ``g``:
  ``x_h(t) = x0 + (g − x0)·s(τ) + v0·T·q(τ)``, ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵``,
  ``q(τ) = τ − 6τ³ + 8τ⁴ − 3τ⁵`` (the quintic with ``ẋ_h(0) = v0`` and zero
  end velocity and accelerations), ``τ = (t − t0)/T``, with duration
  ``T = max(T_min, T_0.4 · ‖g − x0‖ / 0.4 m)`` (about 3 s per 0.4 m). A plan
  started from rest next to a robot that drives elsewhere would first brake
  it (the hand stays behind) before pushing anywhere; with the robot's
  velocity as the start, the correcting force turns towards ``g`` from the
  first moment.
* **Coupling.** The hand pulls the end effector like a spring–damper,
  ``F = K_h (x_h − x) + D_h (ẋ_h − ẋ)`` (``K_h`` 200–400 N/m, ``D_h``
  10–20 N·s/m), plus low-pass (Ornstein–Uhlenbeck) force noise, saturated at
  ``‖F‖ ≤ F_max`` (≈ 60 N).
* **Letting the robot do it.** The person pushes only while the robot is not
  already heading where they want. The robot is *heading* their way when its
  speed is above ``speed_on`` and the angle between its velocity and the
  direction ``u`` to the person's target has ``cos > heading_on``. The person
  lets go when it heads their way *on its own*: it has been driving
  autonomously to their target (``robot_goal``; as in the study, the person
  sees where the robot goes) for ``confirm_time`` with its velocity pointing
  there. Motion the person causes themselves therefore keeps them pushing
  (no stop-and-go when the robot is passive), and a robot that drives
  elsewhere is corrected — also when "elsewhere" is a target in roughly the
  same direction. Once let go, they stay let go while the robot keeps
  heading their way (hysteresis: speed above ``speed_off`` and
  ``cos > heading_off``) and does not switch to another target.
  They also let go while the robot taps at their target and once the end
  effector is within ``hold_radius`` of it (waiting for the tap).
* **Re-plans.** When the robot stops heading their way, or after a tap of
  their current target (they move on to the next one in their order), the
  person re-plans from the current end-effector position after a reaction
  delay (150–250 ms, jittered ±20 ms per re-plan); they do not push during
  the delay.

Everything random comes from one ``numpy`` generator seeded at construction,
so a run is deterministic per seed. :meth:`OperatorParams.sample` draws a
person (person-to-person variation) for the study and the dataset generator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
import numpy.typing as npt

from hrcdsl.errors import HrcError

Vec = npt.NDArray[np.float64]


def check_params(positive: Mapping[str, float], nonneg: Mapping[str, float]) -> None:
    """Raise :class:`HrcError` naming the first operator parameter not finite and > 0 / >= 0."""
    for name, v in positive.items():
        if not (math.isfinite(v) and v > 0):
            raise HrcError(f"operator parameter {name} must be > 0, got {v}")
    for name, v in nonneg.items():
        if not (math.isfinite(v) and v >= 0):
            raise HrcError(f"operator parameter {name} must be >= 0, got {v}")


@dataclass(frozen=True, slots=True)
class OperatorParams:
    """One person's parameters (SI units).

    ``stiffness`` K_h in N/m and ``damping`` D_h in N·s/m of the hand–robot
    coupling; ``plan_time`` s per ``plan_distance`` m of the minimum-jerk hand
    plan, ``min_plan_time`` its floor in s; ``reaction_delay`` in s before a
    re-plan takes effect; ``max_force`` saturation in N; ``noise_std`` std of
    the force noise in N with correlation time ``noise_tau`` s;
    ``heading_on``/``heading_off`` cosine thresholds and ``speed_on``/
    ``speed_off`` speed thresholds in m/s of the heading test (with
    hysteresis); ``confirm_time`` s the robot must have driven their way on
    its own before they let go; ``hold_radius`` m: let go this
    close to the target (``None``: the target's own ``radius``).
    """

    stiffness: float = 300.0
    damping: float = 15.0
    plan_time: float = 3.0
    plan_distance: float = 0.4
    min_plan_time: float = 0.8
    reaction_delay: float = 0.2
    max_force: float = 60.0
    noise_std: float = 0.5
    noise_tau: float = 0.05
    heading_on: float = 0.9
    heading_off: float = 0.7
    speed_on: float = 0.03
    speed_off: float = 0.015
    confirm_time: float = 0.15
    hold_radius: float | None = None

    def __post_init__(self) -> None:
        positive = {
            "stiffness": self.stiffness, "plan_time": self.plan_time,
            "plan_distance": self.plan_distance, "max_force": self.max_force,
            "noise_tau": self.noise_tau,
        }
        nonneg = {
            "damping": self.damping, "min_plan_time": self.min_plan_time,
            "reaction_delay": self.reaction_delay, "noise_std": self.noise_std,
            "speed_on": self.speed_on, "speed_off": self.speed_off,
            "confirm_time": self.confirm_time,
        }
        check_params(positive, nonneg)
        if not (-1 <= self.heading_off <= self.heading_on <= 1):
            raise HrcError("operator needs -1 <= heading_off <= heading_on <= 1")
        if self.speed_off > self.speed_on:
            raise HrcError("operator needs speed_off <= speed_on")

    @staticmethod
    def sample(rng: np.random.Generator) -> OperatorParams:
        """A random person within the literature ranges (uniform draws from ``rng``).

        K_h 200–400 N/m, D_h 10–20 N·s/m, 2.5–3.5 s per 0.4 m, reaction delay
        150–250 ms, saturation 50–70 N, noise 0.3–0.8 N.
        """
        return OperatorParams(
            stiffness=float(rng.uniform(200.0, 400.0)),
            damping=float(rng.uniform(10.0, 20.0)),
            plan_time=float(rng.uniform(2.5, 3.5)),
            reaction_delay=float(rng.uniform(0.15, 0.25)),
            max_force=float(rng.uniform(50.0, 70.0)),
            noise_std=float(rng.uniform(0.3, 0.8)),
        )


class OperatorState(StrEnum):
    """What the simulated person is doing."""

    REACTING = "reacting"
    """Waiting out the reaction delay before a new hand plan; not pushing."""
    PUSHING = "pushing"
    """Following a hand plan and pushing the end effector along it."""
    RELEASED = "released"
    """Hands off: the robot heads their way, taps, or waits at their target."""
    DONE = "done"
    """Every target in their order was tapped."""


def resolve_order(spec: str | Sequence[str | int] | None, keys: Sequence[str],
                  seed: int = 0) -> tuple[str, ...]:
    """The operator's target order as target keys.

    ``spec`` is ``"1,3,5,2,4"`` (1-based indices into ``keys``, the targets in
    declaration order), target keys (``"hole(1),hole(3)"``), a sequence of
    either, or ``None`` for a fixed permutation of all ``keys`` drawn from
    ``seed``. A target may appear more than once (a task that visits it
    again, such as a basket after each object). Raises :class:`HrcError` for
    unknown or out-of-range entries.
    """
    if not keys:
        raise HrcError("the program declares no targets, so the operator has nowhere to go")
    if spec is None:
        perm = np.random.default_rng(seed).permutation(len(keys))
        return tuple(keys[int(i)] for i in perm)
    items: list[str | int] = _split_top(spec) if isinstance(spec, str) else list(spec)
    if not items:
        raise HrcError("--operator order is empty")
    out: list[str] = []
    for it in items:
        s = str(it).strip().replace(" ", "")
        if s.lstrip("-").isdigit():
            i = int(s)
            if not 1 <= i <= len(keys):
                raise HrcError(
                    f"--operator index {i} is out of range: the program has {len(keys)} "
                    f"targets (1..{len(keys)}: {', '.join(keys)})"
                )
            key = keys[i - 1]
        elif s in keys:
            key = s
        else:
            raise HrcError(f"--operator: unknown target {s!r}; targets: {', '.join(keys)}")
        out.append(key)
    return tuple(out)


def order_from_visits(visits: Sequence[Sequence[str]],
                      rng: np.random.Generator) -> tuple[str, ...]:
    """An order for a task that visits some target from several tasks.

    ``visits`` holds each task's targets in order (object, basket);
    the tasks are taken in a random order drawn from ``rng``.
    """
    perm = rng.permutation(len(visits))
    return tuple(k for i in perm for k in visits[int(i)])


def default_order(keys: Sequence[str], seed: int,
                  visits: Sequence[Sequence[str]] | None = None) -> tuple[str, ...]:
    """The simulated operator's order when none is given, drawn from ``seed``.

    A permutation of the target ``keys`` (:func:`resolve_order`) when every
    target is tapped by at most one behavior (the tapping task). When some
    target is tapped by several — a basket that every pick-and-place drops
    into — ``visits`` holds each task's tap targets in listed order
    (:func:`hrcdsl.executive.structure.visit_groups`) and the person takes
    the tasks in a random order (:func:`order_from_visits`): object, basket,
    other object, basket.
    """
    if visits is None:
        return resolve_order(None, keys, seed=seed)
    return order_from_visits(visits, np.random.default_rng(seed))


def _split_top(spec: str) -> list[str | int]:
    parts: list[str | int] = []
    depth, cur = 0, ""
    for ch in spec:
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    if cur.strip():
        parts.append(cur)
    return [p for p in parts if str(p).strip()]


def _norm(a: Vec) -> float:
    """``‖a‖`` exactly as ``np.linalg.norm`` computes it (√(a·a)), without its overhead."""
    return math.sqrt(float(a.dot(a)))


def _minjerk(tau: float) -> tuple[float, float, float, float]:
    """Minimum-jerk profiles on τ ∈ [0, 1]: ``s(τ)``, ``ds/dτ``, ``q(τ)``, ``dq/dτ``.

    ``s`` goes from 0 to 1 at rest at both ends; ``q = τ − 6τ³ + 8τ⁴ − 3τ⁵``
    starts with unit slope and ends at 0 at rest (the initial-velocity part of
    the quintic with boundary conditions ``x(0) = x0``, ``ẋ(0) = v0``,
    ``x(T) = g``, ``ẋ(T) = ẍ(0) = ẍ(T) = 0``).
    """
    if tau <= 0.0:
        return 0.0, 0.0, 0.0, 1.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0, 0.0
    t2 = tau * tau
    t3 = t2 * tau
    return (t3 * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2),
            tau - t3 * (6.0 - 8.0 * tau + 3.0 * t2), 1.0 - t2 * (18.0 - 32.0 * tau + 15.0 * t2))


class SimulatedOperator:
    """A person pushing the end effector through ``order`` (see the module docstring).

    ``targets`` maps target keys to positions (3,) in m; ``radii`` optional
    per-target hold radii in m (default 0.02 m, overridden by
    ``params.hold_radius``). Call :meth:`force` every control period and
    :meth:`notify_accomplished` when the robot finished a target.
    """

    def __init__(
        self,
        targets: Mapping[str, Vec],
        order: Sequence[str],
        params: OperatorParams | None = None,
        seed: int = 0,
        radii: Mapping[str, float] | None = None,
    ) -> None:
        unknown = [k for k in order if k not in targets]
        if unknown:
            raise HrcError(f"operator order names unknown targets: {', '.join(unknown)}")
        self.params = params or OperatorParams()
        self.order = tuple(order)
        self._goals = {k: np.asarray(targets[k], dtype=float).copy() for k in order}
        default_r = {k: 0.02 for k in order} if radii is None else dict(radii)
        hr = self.params.hold_radius
        self._hold = {k: hr if hr is not None else float(default_r.get(k, 0.02)) for k in order}
        self._rng = np.random.default_rng(seed)
        self._index = 0
        self._credit: dict[str, int] = {}  # finishes not yet matched to an order entry
        self.state = OperatorState.REACTING if order else OperatorState.DONE
        self._react_at = self._delay(0.0)
        self._plan_t0 = 0.0
        self._plan_T = 1.0
        self._plan_x0 = np.zeros(3)
        self._plan_dx = np.zeros(3)
        self._plan_v0 = np.zeros(3)
        self._noise = np.zeros(3)
        self._last_t: float | None = None
        self._confirmed_at: float | None = None
        self._white = np.zeros((0, 3))
        self._white_i = 0
        self.replans = 0
        """Number of hand plans started so far."""

    # --- public --------------------------------------------------------------------

    @property
    def target(self) -> str | None:
        """The key of the target the person wants next (``None`` when done)."""
        return self.order[self._index] if self._index < len(self.order) else None

    @property
    def done(self) -> bool:
        """True once every target in the order was accomplished."""
        return self.state is OperatorState.DONE

    def notify_accomplished(self, key: str, t: float) -> None:
        """The robot finished target ``key`` at time ``t`` s; move on if it was the person's.

        A target finished out of the person's order is remembered: when the
        person moves on they skip every entry already done, rather than
        pushing toward a target that can no longer be tapped. An order may
        name a target more than once (a basket visited after each object):
        each finish counts for one entry.
        """
        self._credit[key] = self._credit.get(key, 0) + 1
        if key != self.target:
            return
        while self._index < len(self.order) and self._credit.get(self.order[self._index], 0) > 0:
            self._credit[self.order[self._index]] -= 1
            self._index += 1
        if self._index >= len(self.order):
            self.state = OperatorState.DONE
            return
        self.state = OperatorState.REACTING
        self._react_at = self._delay(t)

    def force(self, t: float, x: Vec, v: Vec, robot_tapping: bool = False,
              robot_goal: Vec | None = None) -> Vec:
        """The hand's force on the end effector (3,) in N at time ``t`` s.

        ``x`` end-effector position (m), ``v`` its velocity (m/s), both world
        frame; ``robot_tapping`` whether the robot is executing a tap at the
        person's target now; ``robot_goal`` (m) where the robot is driving on
        its own (``None`` when it is not) — as in the study, the person sees
        which target the robot moves toward.
        """
        p = self.params
        dt_n = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        goal_key = self.target
        if goal_key is None or self.state is OperatorState.DONE:
            return np.zeros(3)
        goal = self._goals[goal_key]
        to_goal = goal - x
        dist = math.sqrt(float(to_goal @ to_goal))
        if robot_tapping:
            if self.state is OperatorState.PUSHING:
                self.state = OperatorState.RELEASED
            return np.zeros(3)
        if dist <= self._hold[goal_key]:
            self.state = OperatorState.RELEASED  # wait at the target for the tap
            return np.zeros(3)
        u = to_goal / dist if dist > 1e-9 else np.zeros(3)
        speed = math.sqrt(float(v @ v))
        cos = float(v @ u) / speed if speed > 1e-9 else 0.0

        heading_on = speed > p.speed_on and cos > p.heading_on
        elsewhere = robot_goal is not None and _norm(robot_goal - goal) > self._hold[goal_key]
        if self.state is OperatorState.RELEASED:
            if speed > p.speed_off and cos > p.heading_off and not elsewhere:
                return np.zeros(3)
            self.state = OperatorState.REACTING
            self._react_at = self._delay(t)
        if self.state is OperatorState.REACTING:
            if t < self._react_at:
                return np.zeros(3)
            if heading_on and not elsewhere:
                self.state = OperatorState.RELEASED  # the robot already goes there
                return np.zeros(3)
            self._start_plan(t, x, v, goal)
        elif heading_on and robot_goal is not None and not elsewhere:
            if self._confirmed_at is None:
                self._confirmed_at = t + p.confirm_time
            if t >= self._confirmed_at:
                self.state = OperatorState.RELEASED  # it goes the right way on its own: let go
                return np.zeros(3)
        else:
            self._confirmed_at = None
        # PUSHING
        tau = (t - self._plan_t0) / self._plan_T
        s, ds, q, dq = _minjerk(tau)
        xh = self._plan_x0 + self._plan_dx * s + self._plan_v0 * (self._plan_T * q)
        vh = self._plan_dx * (ds / self._plan_T) + self._plan_v0 * dq
        f = p.stiffness * (xh - x) + p.damping * (vh - v)
        if p.noise_std > 0 and dt_n > 0:
            a = math.exp(-dt_n / p.noise_tau)
            k = self._white_i
            if k >= len(self._white):
                self._white = self._rng.standard_normal((512, 3))
                k = 0
            self._white_i = k + 1
            self._noise = a * self._noise + math.sqrt(1 - a * a) * p.noise_std * self._white[k]
            f = f + self._noise
        n = math.sqrt(float(f @ f))
        if n > p.max_force:
            f = f * (p.max_force / n)
        return f

    # --- internals -------------------------------------------------------------------

    def _delay(self, t: float) -> float:
        jitter = float(self._rng.uniform(-0.02, 0.02))
        return t + max(self.params.reaction_delay + jitter, 0.0)

    def _start_plan(self, t: float, x: Vec, v: Vec, goal: Vec) -> None:
        p = self.params
        d = float(np.linalg.norm(goal - x))
        self._plan_t0 = t
        self._plan_T = max(p.min_plan_time, p.plan_time * d / p.plan_distance)
        self._plan_x0 = x.copy()
        self._plan_dx = goal - x
        self._plan_v0 = v.copy()
        self.state = OperatorState.PUSHING
        self._confirmed_at = None
        self.replans += 1
