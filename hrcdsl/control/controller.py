"""One control tick: force filter → Eq. 7 → admittance → limits → IK → joint command.

:class:`CartesianController` is the low-level loop of the paper's Fig. 1 in
position mode, run at the control rate (default 1 kHz)::

    f_h   = deadband(α-smoothed f_ext)                       measured human force (N)
    f_a   = K_p (x_d − x_c) + K_d (ẋ_d − ẋ_c)                Eq. 7, 0 without a reference
    M ẍ + D ẋ + K (x − x_eq) = f_h + f_a                     admittance → (x_cmd, ẋ_cmd)
    ‖ẋ_cmd‖ ≤ v_max,  x_cmd ∈ workspace                      Cartesian limits
    q_cmd = DLS-IK step toward (x_cmd, R_hold) from q_cmd⁻   joint command (rad)
    q_min ≤ q_cmd ≤ q_max,  |q_cmd − q_cmd⁻| ≤ dq_max·dt     joint limits
    q_cmd = q_cmd⁻ + s·Δq, s ∈ [0, 1]: ‖FK(q_cmd) − FK(q_cmd⁻)‖ ≤ v_max·dt,
        FK(q_cmd) ∈ workspace, |Δq − Δq⁻| ≤ ddq_max·dt²        post-IK step limit

``x_c``/``ẋ_c`` in Eq. 7 are the admittance's own state, i.e. the commanded
end-effector motion the position-controlled robot tracks (this keeps the loop
free of the robot's tracking lag). The IK integrates on the previous *command*
(not the measured joints), so the command stays smooth; the orientation held
is the one at :meth:`CartesianController.reset`. If the IK cannot keep up
(the commanded point is kinematically out of reach), the admittance state is
pulled back to within ``lag_limit`` (m) of what the joints achieve, so the
operator never pushes a virtual point that the arm left behind.

The measured force ``f_ext`` (N) is the force the operator exerts *on* the end
effector, in world axes (the first three entries of the back end's wrench).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hrcdsl.control.admittance import Admittance
from hrcdsl.control.errors import ControlConfigError
from hrcdsl.control.kinematics import Kinematics
from hrcdsl.control.robot import RobotConfig
from hrcdsl.control.safety import Event, SafetyMonitor, all_finite

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ControlOutput:
    """The result of one :meth:`CartesianController.step`.

    ``q_cmd`` is read-only (it is also the controller's state); the other
    arrays are fresh.

    ``q_cmd`` (rad) and ``dq_cmd`` (rad/s): the joint command, always inside
    the limits; ``x_cmd`` (m) and ``v_cmd`` (m/s): the commanded end-effector
    motion; ``f_a`` (N): Eq. 7's autonomous force; ``f_h`` (N): the filtered
    human force fed to the admittance; ``events``: safety events raised this
    tick; ``stopped``: a protective stop is latched; ``held``: this tick held
    the last safe command (stop or fault).
    """

    q_cmd: FloatArray
    dq_cmd: FloatArray
    x_cmd: FloatArray
    v_cmd: FloatArray
    f_a: FloatArray
    f_h: FloatArray
    events: tuple[Event, ...]
    stopped: bool
    held: bool


class CartesianController:
    """Admittance + shared control + IK for one robot at period ``dt`` (s).

    ``lag_limit`` (m) bounds how far the admittance state may run ahead of the
    pose the joints achieve.
    """

    def __init__(self, cfg: RobotConfig, kin: Kinematics, dt: float, *,
                 lag_limit: float = 0.01) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ControlConfigError(f"control period dt must be > 0 s, got {dt}")
        self.cfg = cfg
        self.kin = kin
        self.dt = float(dt)
        self.lag_limit = float(lag_limit)
        self.safety = SafetyMonitor(cfg, dt)
        home_x = kin.fk(cfg.home_q)
        self.admittance = Admittance(cfg.M, cfg.D, cfg.K, dt, home_x)
        self.Kp = np.array(cfg.Kp)
        self.Kd = np.array(cfg.Kd)
        self.alpha = float(cfg.force_alpha)
        self.deadband = float(cfg.force_deadband)
        self.q_cmd = np.array(cfg.home_q, dtype=np.float64)
        self.q_cmd.flags.writeable = False
        self.R_hold = kin.home_rotation.copy()
        self._ff = [0.0, 0.0, 0.0]
        self._kp = self.Kp.tolist()
        self._kd = self.Kd.tolist()
        self._D = self.admittance.D.tolist()
        self._K = self.admittance.K.tolist()
        self._dtm = (self.dt / self.admittance.M).tolist()
        self._has_spring = bool(np.any(self.admittance.K > 0))
        self._inv_dt = 1.0 / self.dt
        self._zero3 = np.zeros(3)
        self._zero_q = np.zeros(kin.nq)
        self._q_shape = (kin.nq,)
        self._initialised = False
        self._next: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None

    # ------------------------------------------------------------------ state

    def reset(self, q: FloatArray) -> None:
        """Synchronise with the measured joints ``q`` (rad): command, admittance, filter."""
        qa = np.asarray(q, dtype=np.float64)
        if qa.shape != (self.kin.nq,) or not all_finite(qa):
            raise ControlConfigError(f"reset needs {self.kin.nq} finite joint angles, got {q!r}")
        self.q_cmd = np.clip(qa, self.cfg.q_min, self.cfg.q_max)
        self.q_cmd.flags.writeable = False
        x, R = self.kin.fk_pose(self.q_cmd)
        self.R_hold = R
        self.admittance.reset(x, 0.0)
        self.admittance.set_equilibrium(x)
        self._ff = [0.0, 0.0, 0.0]
        self.safety.held()
        self._initialised = True

    def reset_stop(self, t: float, q: FloatArray) -> Event:
        """Clear a latched protective stop and re-synchronise with ``q`` (rad)."""
        ev = self.safety.reset(t)
        self.safety.drain()
        keep_R = self.R_hold.copy()
        self.reset(q)
        self.R_hold = keep_R
        return ev

    @property
    def stopped(self) -> bool:
        """A protective stop is latched."""
        return self.safety.stopped

    # ------------------------------------------------------------------ the tick

    @staticmethod
    def _force_of(f_ext: FloatArray) -> FloatArray:
        """The force part of ``f_ext``: a (3,) force or a (6,) wrench (force first)."""
        f = np.asarray(f_ext, dtype=np.float64)
        if f.shape == (6,):
            return f[:3]
        if f.shape != (3,):
            raise ControlConfigError(f"f_ext must be a (3,) force or (6,) wrench, got {f.shape}")
        return f

    def _hold(self) -> ControlOutput:
        """Hold the last safe command with zero velocity."""
        adm = self.admittance
        adm.v[:] = 0.0
        self.safety.held()
        return ControlOutput(
            q_cmd=self.q_cmd, dq_cmd=self._zero_q.copy(), x_cmd=adm.x.copy(),
            v_cmd=self._zero3.copy(), f_a=self._zero3.copy(), f_h=self._zero3.copy(),
            events=self.safety.drain(), stopped=self.safety.stopped, held=True,
        )

    def step(
        self,
        t: float,
        q: FloatArray,
        dq: FloatArray,
        f_ext: FloatArray,
        reference: tuple[FloatArray, FloatArray] | None,
    ) -> ControlOutput:
        """One control tick at time ``t`` (s).

        ``q`` (rad) and ``dq`` (rad/s): measured joint state, numpy (nq,) arrays;
        ``f_ext`` (N): measured human force on the end effector (world axes), a
        (3,) force or the (6,) wrench (force first); ``reference``:
        ``(x_d, ẋ_d)`` (m, m/s) from the shared controller/primitive, or None
        (no target wins: zero autonomous force, fully compliant).

        The 3-vector arithmetic runs on plain floats (cheaper than numpy at this
        size); it is the same admittance as :meth:`Admittance.step` plus the limits.
        """
        safety = self.safety
        if f_ext.shape != (3,):
            f_ext = self._force_of(f_ext)
        if q.shape != self._q_shape or dq.shape != self._q_shape:
            raise ControlConfigError(
                f"q and dq must have shape {self._q_shape}, got {q.shape} and {dq.shape}"
            )
        fl = f_ext.tolist()
        total = sum(q.tolist()) + sum(dq.tolist()) + sum(fl)
        x_d = v_d = None
        if reference is not None:
            x_d = np.asarray(reference[0], dtype=np.float64)
            v_d = np.asarray(reference[1], dtype=np.float64)
            if x_d.shape != (3,) or v_d.shape != (3,):
                raise ControlConfigError(
                    "reference must be ((3,) position, (3,) velocity), "
                    f"got {x_d.shape}, {v_d.shape}"
                )
            xdl = x_d.tolist()  # reused by Eq. 7 below
            vdl = v_d.tolist()
            total += sum(xdl) + sum(vdl)
        # NaN/inf anywhere makes the sum non-finite; the monitor then names the culprit.
        if (not math.isfinite(total) or safety.is_active("fault")) and not safety.inputs_ok(
            t, q=q, dq=dq, f_ext=f_ext, x_d=x_d, v_d=v_d
        ):
            return self._hold()
        if not self._initialised:
            self.reset(q)
        fx, fy, fz = fl
        if safety.stopped or safety.check_force_sq(t, fx * fx + fy * fy + fz * fz):
            return self._hold()

        # Force smoothing (exponential, α per tick) and a magnitude deadband (N).
        a = self.alpha
        ff = self._ff
        g0 = ff[0] + a * (fx - ff[0])
        g1 = ff[1] + a * (fy - ff[1])
        g2 = ff[2] + a * (fz - ff[2])
        ff[0], ff[1], ff[2] = g0, g1, g2
        mag = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
        if mag > self.deadband:
            k = (mag - self.deadband) / mag
            h0, h1, h2 = g0 * k, g1 * k, g2 * k
        else:
            h0 = h1 = h2 = 0.0

        # Eq. 7 on the admittance state, then the admittance (semi-implicit Euler).
        adm = self.admittance
        x0, x1, x2 = adm.x.tolist()
        v0, v1, v2 = adm.v.tolist()
        if x_d is None:
            a0 = a1 = a2 = 0.0
        else:
            d0, d1, d2 = xdl
            e0, e1, e2 = vdl
            kp, kd = self._kp, self._kd
            a0 = kp[0] * (d0 - x0) + kd[0] * (e0 - v0)
            a1 = kp[1] * (d1 - x1) + kd[1] * (e1 - v1)
            a2 = kp[2] * (d2 - x2) + kd[2] * (e2 - v2)
        D, dtm = self._D, self._dtm
        F0 = h0 + a0 - D[0] * v0
        F1 = h1 + a1 - D[1] * v1
        F2 = h2 + a2 - D[2] * v2
        if self._has_spring:
            K, xe = self._K, adm.x_eq.tolist()
            F0 -= K[0] * (x0 - xe[0])
            F1 -= K[1] * (x1 - xe[1])
            F2 -= K[2] * (x2 - xe[2])
        v0 += dtm[0] * F0
        v1 += dtm[1] * F1
        v2 += dtm[2] * F2
        scale = safety.speed_scale(t, v0 * v0 + v1 * v1 + v2 * v2)
        if scale < 1.0:
            v0, v1, v2 = v0 * scale, v1 * scale, v2 * scale
        dt = self.dt
        xs = [x0 + dt * v0, x1 + dt * v1, x2 + dt * v2]
        vs = [v0, v1, v2]
        safety.limit_workspace_lists(t, xs, vs)

        # IK from the previous command toward the commanded point.
        kin = self.kin
        q_prev = self.q_cmd
        nxt = self._next
        if nxt is not None and nxt[0] is q_prev:  # the post-IK check evaluated it last tick
            x_ach, R_ach, J = nxt[1], nxt[2], nxt[3]
        else:
            x_ach, R_ach, J = kin.fk_jacobian(q_prev)
        c0, c1, c2 = x_ach.tolist()
        l0, l1, l2 = xs[0] - c0, xs[1] - c1, xs[2] - c2
        lag = math.sqrt(l0 * l0 + l1 * l1 + l2 * l2)
        if lag > self.lag_limit:
            # The joints cannot follow: keep the virtual point within reach of the arm.
            k = self.lag_limit / lag
            xs = [c0 + k * l0, c1 + k * l1, c2 + k * l2]
            safety.reach_limit(t, True, lag)
        elif safety.is_active("reach_limit"):
            safety.reach_limit(t, False, lag)
        x_adm = adm.x
        x_adm[:] = xs
        adm.v[:] = vs
        q_new = kin.dls(q_prev, x_ach, R_ach, J, x_adm, dt=dt, R_des=self.R_hold)
        safety.limit_joints(t, q_new, q_prev)
        fkn = kin.fk_jacobian_next
        res = safety.limit_step(t, q_new, q_prev, [c0, c1, c2], fkn)
        if res is None:
            res = fkn(q_new)
        q_new.flags.writeable = False
        self._next = (q_new, res[0], res[1], res[2])
        dq_cmd = q_new - q_prev
        dq_cmd *= self._inv_dt
        self.q_cmd = q_new
        return ControlOutput(
            q_new, dq_cmd, x_adm.copy(), adm.v.copy(), np.array((a0, a1, a2)),
            np.array((h0, h1, h2)), safety.drain() if safety.events else (), False, False,
        )
