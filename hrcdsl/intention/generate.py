"""Simulated recordings for the intention dataset (``hrcdsl dataset generate``).

Each sequence is one interaction, as in the paper's data collection ("physically
interacting with the robot during its motion from one point to another
following a simple trajectory while recording data at 100 Hz"):

1. The robot starts at its home pose and plans a straight minimum-jerk path
   (:class:`hrcdsl.control.trajectory.MinJerkPath`, default mean speed) to a
   random goal 0.20–0.35 m away (direction uniform in azimuth, elevation within
   ±30°, inside the workspace). The shared controller (Eq. 7) pulls it along
   the path; the admittance lets the hand push it off.
2. A simulated person acts one class *on purpose* (:class:`Actor`), with a
   hand that pulls the end effector like a spring–damper
   ``F = K_h (x_h − x) + D_h (ẋ_h − ẋ)`` towards a hand plan ``x_h(t)``:

   * **C** — the hand plan is the robot's plan, a little ahead
     (``x_h = x_d(t + lead)``) plus a push ``f_push`` along it;
   * **DC** — the robot's plan with a lateral detour of ``b`` = 5–10 cm
     (``x_h = x_d(t) + n̂ b sin(π s)``, ``n̂ ⟂`` the path, ``s`` its progress),
     arriving at the same target;
   * **O** — the hand holds the end effector back where it was touched (and
     ``f_push`` against the motion);
   * **DO** — a minimum-jerk hand plan to *another* goal, 45–135° away from
     the robot's direction.

   Person-to-person variation (:class:`PersonParams`, drawn per sequence from
   :class:`PersonRanges`): hand stiffness and push force, reaction time before
   the first touch (force ramps in with 0.1 s time constant), low-pass force
   noise, and *angle spikes* — short moments (20–60 ms) when the force points
   in a random direction with the same magnitude (the touch slips; Fig. 6).
   The hand force is saturated at ``max_force`` (below the 50 N protective stop).
3. The back end runs at ``physics_hz`` (default 1 kHz); every 10 ms the
   measured force (the back end's simulated F/T sensor), the end-effector
   position and the planned reference ``x_d(t)`` are recorded, for the plan's
   duration.

Back ends: ``pybullet`` — :class:`hrcdsl.sim.pybullet_backend.PybulletBackend`
(the iiwa in DIRECT mode) driven by
:class:`hrcdsl.control.controller.CartesianController` (force filter, Eq. 7,
admittance, IK, joint limits), the recorded position is pybullet's flange
position; ``kinematic`` — the same force filter, Eq. 7
(:func:`hrcdsl.control.shared.shared_force`) and
:class:`hrcdsl.control.admittance.Admittance` with the robot's gains, the end
effector *being* the admittance point (no IK, no physics; about 10× cheaper;
the CartesianController feeds Eq. 7 with that same admittance state, so the
two differ only by pybullet's tracking error). The back end is recorded in
``meta.json``.

Two presets of person ranges: ``train`` and ``heldout`` (disjoint force,
stiffness, reaction, noise and spike ranges), so that an evaluation can use
operators the networks never saw.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any, Literal, Protocol

import numpy as np
import numpy.typing as npt

from hrcdsl.errors import HrcError
from hrcdsl.intention.dataset import Dataset, InteractionSequence
from hrcdsl.intention.rule import CLASSES

FloatArray = npt.NDArray[np.float64]
BackendName = Literal["pybullet", "kinematic"]
RECORD_HZ = 100.0


@dataclass(frozen=True, slots=True)
class PersonParams:
    """One simulated person (SI units).

    ``stiffness`` K_h N/m and ``damping`` D_h N·s/m of the hand; ``push`` N,
    the extra push along (C) or against (O) the motion; ``lead`` s, how far
    ahead of the robot's plan the C hand is; ``reaction`` s before the first
    touch; ``noise`` N, std of the low-pass force noise (correlation 0.05 s);
    ``spike_rate`` 1/s, rate of angle spikes; ``max_force`` N saturation.
    """

    stiffness: float
    damping: float
    push: float
    lead: float
    reaction: float
    noise: float
    spike_rate: float
    max_force: float = 40.0


@dataclass(frozen=True, slots=True)
class PersonRanges:
    """Ranges ``(lo, hi)`` to draw :class:`PersonParams` from (a union of two for held-out)."""

    stiffness: tuple[tuple[float, float], ...]
    push: tuple[tuple[float, float], ...]
    lead: tuple[tuple[float, float], ...]
    reaction: tuple[tuple[float, float], ...]
    noise: tuple[tuple[float, float], ...]
    spike_rate: tuple[tuple[float, float], ...]

    def sample(self, rng: np.random.Generator) -> PersonParams:
        """Draw one person (uniform in a randomly chosen interval of each union)."""

        def draw(r: tuple[tuple[float, float], ...]) -> float:
            lo, hi = r[int(rng.integers(len(r)))]
            return float(rng.uniform(lo, hi))

        k = draw(self.stiffness)
        return PersonParams(
            stiffness=k,
            damping=0.05 * k,
            push=draw(self.push),
            lead=draw(self.lead),
            reaction=draw(self.reaction),
            noise=draw(self.noise),
            spike_rate=draw(self.spike_rate),
        )


PRESETS: dict[str, PersonRanges] = {
    "train": PersonRanges(
        stiffness=((200.0, 400.0),),
        push=((6.0, 14.0),),
        lead=((0.15, 0.35),),
        reaction=((0.05, 0.2),),
        noise=((0.2, 1.0),),
        spike_rate=((0.0, 2.0),),
    ),
    "heldout": PersonRanges(
        stiffness=((150.0, 200.0), (400.0, 480.0)),
        push=((4.0, 6.0), (14.0, 18.0)),
        lead=((0.1, 0.15), (0.35, 0.4)),
        reaction=((0.2, 0.3),),
        noise=((1.0, 1.5),),
        spike_rate=((2.0, 4.0),),
    ),
}
"""Person ranges: ``train`` for learning, ``heldout`` (disjoint) for evaluation."""


class Plant(Protocol):
    """A robot following a planned path under the shared controller, pushed by a hand."""

    dt: float

    def reset(self) -> FloatArray:
        """Go home; returns the end-effector position (m)."""
        ...

    def step(self, t: float, f_hand: FloatArray, ref: tuple[FloatArray, FloatArray]) -> None:
        """Apply the hand force (N) for one period with reference ``(x_d, ẋ_d)`` (m, m/s)."""
        ...

    def state(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """End-effector position (m), velocity (m/s) and the measured force (N)."""
        ...

    def close(self) -> None:
        """Release resources."""
        ...


def _robot(robot: str, physics_hz: float) -> tuple[Any, Any]:
    from hrcdsl.control.kinematics import Kinematics
    from hrcdsl.control.robot import load_robot

    cfg = load_robot(robot)
    # Keep the force filter's time constant when the rate differs from 1 kHz.
    alpha = 1.0 - (1.0 - float(cfg.force_alpha)) ** (1000.0 / physics_hz)
    cfg = replace(cfg, force_alpha=alpha)
    return cfg, Kinematics(cfg)


class PybulletPlant:
    """:class:`PybulletBackend` + :class:`CartesianController` (see the module docstring)."""

    def __init__(self, robot: str, physics_hz: float, seed: int) -> None:
        from hrcdsl.control.controller import CartesianController
        from hrcdsl.sim.pybullet_backend import PybulletBackend

        self.dt = 1.0 / physics_hz
        self.cfg, self.kin = _robot(robot, physics_hz)
        self.backend = PybulletBackend(
            self.cfg.urdf_path,
            self.cfg.ee_frame,
            tau_max=list(self.cfg.tau_max),
            q0=list(self.cfg.home_q),
            dt=self.dt,
            seed=seed,
        )
        self.ctl = CartesianController(self.cfg, self.kin, self.dt)
        self._x_prev = np.zeros(3)
        self._v = np.zeros(3)
        self._f = np.zeros(3)

    def reset(self) -> FloatArray:
        """Teleport home and re-synchronise the controller."""
        self.backend.apply_external_force(np.zeros(3))
        self.backend.reset_joints(self.cfg.home_q)
        self.ctl.reset(np.asarray(self.cfg.home_q, dtype=np.float64))
        x = self.backend.ee_position()
        self._x_prev = x
        self._v = np.zeros(3)
        self._f = np.zeros(3)
        return x.copy()

    def step(self, t: float, f_hand: FloatArray, ref: tuple[FloatArray, FloatArray]) -> None:
        """Sensor → controller → joint command → hand force → physics step."""
        be = self.backend
        js = be.joint_state()
        self._f = be.wrench()[:3]
        out = self.ctl.step(t, js.q, js.dq, self._f, ref)
        be.command(out.q_cmd, out.dq_cmd)
        be.apply_external_force(f_hand)
        be.step()
        x = be.ee_position()
        self._v = (x - self._x_prev) / self.dt
        self._x_prev = x

    def state(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Pybullet's flange position, its finite-difference velocity, the F/T reading."""
        return self._x_prev.copy(), self._v.copy(), self._f.copy()

    def close(self) -> None:
        """Disconnect pybullet."""
        self.backend.close()


class KinematicPlant:
    """The controller's force filter + Eq. 7 + admittance, without IK or physics."""

    def __init__(self, robot: str, physics_hz: float, seed: int) -> None:
        from hrcdsl.control.admittance import Admittance

        self.dt = 1.0 / physics_hz
        self.cfg, self.kin = _robot(robot, physics_hz)
        self.home = np.asarray(self.kin.fk(np.asarray(self.cfg.home_q)), dtype=np.float64)
        self.adm = Admittance(self.cfg.M, self.cfg.D, self.cfg.K, self.dt, self.home)
        self.rng = np.random.default_rng(seed)
        self.noise = 0.2  # N, as the pybullet back end's default F/T sensor
        self._f_meas = np.zeros(3)
        self._f_filt = np.zeros(3)
        self._speed = float(self.cfg.cartesian_speed_limit)

    def reset(self) -> FloatArray:
        """Back to the home position at rest."""
        self.adm.reset(self.home, 0.0)
        self._f_filt[:] = 0.0
        self._f_meas[:] = 0.0
        return self.home.copy()

    def step(self, t: float, f_hand: FloatArray, ref: tuple[FloatArray, FloatArray]) -> None:
        """One tick of filter → Eq. 7 → admittance → speed limit."""
        from hrcdsl.control.shared import shared_force

        self._f_meas = f_hand + self.rng.normal(0.0, self.noise, 3)
        cfg = self.cfg
        self._f_filt += cfg.force_alpha * (self._f_meas - self._f_filt)
        mag = float(np.linalg.norm(self._f_filt))
        f_h = self._f_filt * ((mag - cfg.force_deadband) / mag) if mag > cfg.force_deadband else 0.0
        f_a = shared_force(
            np.asarray(cfg.Kp), np.asarray(cfg.Kd), ref[0], ref[1], self.adm.x, self.adm.v
        )
        x_prev = self.adm.x.copy()
        _, v = self.adm.step(f_h + f_a)
        sp = float(np.linalg.norm(v))
        if sp > self._speed:
            v *= self._speed / sp
            self.adm.x[:] = x_prev + self.dt * v

    def state(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Admittance position and velocity, the noisy measured force."""
        return self.adm.x.copy(), self.adm.v.copy(), self._f_meas.copy()

    def close(self) -> None:
        """Nothing to release."""


def make_plant(
    backend: BackendName, robot: str = "iiwa", physics_hz: float = 1000.0, seed: int = 0
) -> Plant:
    """The requested :class:`Plant`."""
    if backend == "pybullet":
        return PybulletPlant(robot, physics_hz, seed)
    if backend == "kinematic":
        return KinematicPlant(robot, physics_hz, seed)
    raise ValueError(f"unknown back end {backend!r} (pybullet or kinematic)")


def _minjerk(tau: float) -> tuple[float, float]:
    """``s(τ)`` and ``ds/dτ`` of the minimum-jerk profile, τ clipped to [0, 1]."""
    if tau <= 0.0:
        return 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0
    t2 = tau * tau
    return t2 * tau * (10 - 15 * tau + 6 * t2), 30 * t2 * (1 - 2 * tau + t2)


def _unit_perp(u: FloatArray, rng: np.random.Generator) -> FloatArray:
    r = rng.normal(size=3)
    r -= (r @ u) * u
    return np.asarray(r / np.linalg.norm(r), dtype=np.float64)


def _rotate_towards(u: FloatArray, n: FloatArray, angle: float) -> FloatArray:
    return np.asarray(math.cos(angle) * u + math.sin(angle) * n, dtype=np.float64)


class Actor:
    """A person acting class ``label`` against the plan ``x0 → goal`` (module docstring)."""

    def __init__(
        self,
        label: int,
        person: PersonParams,
        x0: FloatArray,
        goal: FloatArray,
        duration: float,
        rng: np.random.Generator,
    ) -> None:
        self.label = label
        self.p = person
        self.x0 = x0
        self.goal = goal
        self.T = duration
        self.rng = rng
        d = goal - x0
        self.length = float(np.linalg.norm(d))
        self.u = d / self.length
        self.n = _unit_perp(self.u, rng)
        self.bump = float(rng.uniform(0.05, 0.10))  # DC detour (m)
        ang = float(rng.uniform(math.radians(45), math.radians(135)))
        self.alt_goal = x0 + self.length * float(rng.uniform(0.8, 1.2)) * _rotate_towards(
            self.u, self.n, ang
        )
        self.hold: FloatArray | None = None
        self.noise = np.zeros(3)
        self.spike_until = -1.0
        self.spike_dir = self.u

    def plan(self, t: float) -> tuple[FloatArray, FloatArray]:
        """The robot's planned reference ``(x_d, ẋ_d)`` at ``t`` (s)."""
        s, ds = _minjerk(t / self.T)
        return self.x0 + s * (self.goal - self.x0), (ds / self.T) * (self.goal - self.x0)

    def force(self, t: float, x: FloatArray, v: FloatArray, dt: float) -> FloatArray:
        """The hand force (N) at ``t`` given the end-effector position (m) and velocity (m/s)."""
        p = self.p
        c = CLASSES[self.label]
        if t < p.reaction:
            return np.zeros(3)
        if c == "C":
            x_h, v_h = self.plan(t + p.lead)
            f = p.stiffness * (x_h - x) + p.damping * (v_h - v) + p.push * self.u
        elif c == "DC":
            x_d, v_d = self.plan(t)
            s, ds = _minjerk(t / self.T)
            x_h = x_d + self.n * self.bump * math.sin(math.pi * s)
            v_h = v_d + self.n * self.bump * math.pi * math.cos(math.pi * s) * ds / self.T
            f = p.stiffness * (x_h - x) + p.damping * (v_h - v)
        elif c == "O":
            if self.hold is None:
                self.hold = x.copy()
            f = p.stiffness * (self.hold - x) - p.damping * v - p.push * self.u
        else:  # DO
            s, ds = _minjerk((t - p.reaction) / self.T)
            x_h = self.x0 + s * (self.alt_goal - self.x0)
            v_h = (ds / self.T) * (self.alt_goal - self.x0)
            f = p.stiffness * (x_h - x) + p.damping * (v_h - v)
        ramp = 1.0 - math.exp(-(t - p.reaction) / 0.1)
        f = ramp * f
        # Ornstein–Uhlenbeck force noise, correlation time 0.05 s.
        a = dt / 0.05
        self.noise += -a * self.noise + math.sqrt(2 * a) * p.noise * self.rng.normal(size=3)
        f = f + self.noise
        # Angle spikes: the touch slips, the force points elsewhere for 20–60 ms.
        if t >= self.spike_until and self.rng.random() < p.spike_rate * dt:
            self.spike_until = t + float(self.rng.uniform(0.02, 0.06))
            r = self.rng.normal(size=3)
            self.spike_dir = r / np.linalg.norm(r)
        mag = float(np.linalg.norm(f))
        if t < self.spike_until:
            f = self.spike_dir * mag
        if mag > p.max_force:
            f = f * (p.max_force / mag)
        return np.asarray(f, dtype=np.float64)


def _goal(
    x0: FloatArray, rng: np.random.Generator, inside: Callable[[FloatArray], bool]
) -> FloatArray:
    for _ in range(100):
        az = rng.uniform(-math.pi, math.pi)
        el = rng.uniform(-math.radians(30), math.radians(30))
        d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        g = x0 + float(rng.uniform(0.20, 0.35)) * d
        if inside(g) and inside(x0 + 0.5 * (g - x0)):
            return np.asarray(g, dtype=np.float64)
    raise HrcError(
        "could not find a reachable goal 0.20-0.35 m around the robot's home pose; "
        "check the robot's workspace settings"
    )


def record_sequence(
    plant: Plant,
    label: int,
    person: PersonParams,
    rng: np.random.Generator,
    seq_id: str,
    operator: str,
) -> InteractionSequence:
    """Run one interaction on ``plant`` and record it at 100 Hz."""
    from hrcdsl.control.trajectory import MinJerkPath

    x0 = plant.reset()
    kin = getattr(plant, "kin", None)
    inside: Callable[[FloatArray], bool] = (
        (lambda g: bool(kin.reachable(g))) if kin is not None else (lambda g: True)
    )
    goal = _goal(x0, rng, inside)
    path = MinJerkPath(x0, goal)
    actor = Actor(label, person, x0, goal, path.duration, rng)
    dt = plant.dt
    every = max(1, round(1.0 / (RECORD_HZ * dt)))
    n_steps = round(path.duration / dt)
    rec_t, rec_f, rec_x, rec_r = [], [], [], []
    f_hand = np.zeros(3)
    for k in range(n_steps):
        t = k * dt
        ref = path.sample(t)
        x, v, f_meas = plant.state()
        if k % every == 0:
            rec_t.append(t)
            rec_f.append(f_meas)
            rec_x.append(x)
            rec_r.append(ref[0].copy())
        f_hand = actor.force(t, x, v, dt)
        plant.step(t, f_hand, ref)
    return InteractionSequence(
        seq_id=seq_id,
        operator=operator,
        label=label,
        time=np.asarray(rec_t),
        force=np.asarray(rec_f),
        position=np.asarray(rec_x),
        reference=np.asarray(rec_r),
        path=path.points(2),
    )


def generate(
    n_sequences: int,
    seed: int,
    *,
    preset: str = "train",
    backend: BackendName = "pybullet",
    physics_hz: float = 1000.0,
    robot: str = "iiwa",
    people: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> Dataset:
    """Record ``n_sequences`` (classes balanced, cycled C, DC, O, DO) by ``people`` persons.

    ``people`` defaults to ``max(1, n_sequences // 8)``; each person gets a
    contiguous block of sequences. ``progress(k)`` is called after each one.
    """
    if n_sequences < 1:
        raise ValueError("need at least one sequence")
    if preset not in PRESETS:
        raise ValueError(f"unknown operator preset {preset!r} ({', '.join(PRESETS)})")
    rng = np.random.default_rng(seed)
    n_people = people or max(1, n_sequences // 8)
    persons = [PRESETS[preset].sample(rng) for _ in range(n_people)]
    plant = make_plant(backend, robot, physics_hz, seed)
    seqs: list[InteractionSequence] = []
    try:
        for i in range(n_sequences):
            who = i * n_people // n_sequences
            seqs.append(
                record_sequence(
                    plant,
                    i % len(CLASSES),
                    persons[who],
                    rng,
                    seq_id=f"s{seed}-{i:05d}",
                    operator=f"{preset}{seed}-p{who:03d}",
                )
            )
            if progress is not None:
                progress(i + 1)
    finally:
        plant.close()
    meta = {
        "generator": {
            "sequences": n_sequences,
            "seed": seed,
            "preset": preset,
            "backend": backend,
            "physics_hz": physics_hz,
            "robot": robot,
            "people": n_people,
            "ranges": asdict(PRESETS[preset]),
        },
        "operators": {f"{preset}{seed}-p{k:03d}": asdict(p) for k, p in enumerate(persons)},
    }
    return Dataset(tuple(seqs), meta)
