"""Pinocchio kinematics: forward kinematics, frame Jacobian, damped-least-squares IK.

All quantities are in the world frame of the URDF's root link (pybullet loads
the same URDF with its fixed base at the origin, so the frames agree):
positions in m, rotations as 3×3 matrices, angles in rad. The Jacobian is
Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian of the end-effector frame:
rows 0–2 map joint velocities (rad/s) to the frame origin's linear velocity
(m/s), rows 3–5 to its angular velocity (rad/s), both in world axes.

The differential IK (:meth:`Kinematics.ik_step`) is a damped least-squares
step with a posture task in the (damped) null space::

    z  = k_post·dt·(q_post − q)                         # posture / null-space task
    dq = z + Jᵀ (J Jᵀ + Λ)⁻¹ (e − J z)                  # e = [x_des − x ; log(R_des Rᵀ)]

with ``Λ = λ²·diag(1, 1, 1, w⁻², w⁻², w⁻²)``, which is exactly DLS on the
task weighted by ``W = diag(1, 1, 1, w, w, w)`` (``w`` the config's
``orientation_weight`` in m/rad; ``w = 0`` drops the orientation rows). The
orientation correction is capped at ``ROT_RATE`` rad/s so a large orientation
error never starves the position task. The step is
scaled uniformly so that ``|dq_i| ≤ dq_max_i·dt`` and, when a joint would
leave its limits, that joint is frozen at its limit and the step re-solved
without it (clamp and re-solve). The numpy DLS step was chosen over pin-pink
by measurement (see docs/control.md): the issue measured pink+daqp at ≈ 77 µs per
solve against ≈ 15 µs for this step.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hrcdsl.control.errors import FrameNotFound, Unreachable, UrdfError
from hrcdsl.control.robot import RobotConfig
from hrcdsl.robotmodel import Workspace

FloatArray = NDArray[np.float64]

#: Largest orientation correction one IK step asks for, in rad/s.
ROT_RATE = 1.0


def _pin() -> Any:
    import pinocchio

    return pinocchio


class Kinematics:
    """Kinematic model of one arm (Pinocchio), built from a :class:`RobotConfig`.

    Joints not in ``cfg.joint_names`` (e.g. ``cfg.locked_joints``) are locked
    at their configured values with ``pinocchio.buildReducedModel``.
    """

    def __init__(self, cfg: RobotConfig) -> None:
        pin = _pin()
        self.cfg = cfg
        try:
            full = pin.buildModelFromUrdf(str(cfg.urdf_path))
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on bad files
            raise UrdfError(str(cfg.urdf_path), f"Pinocchio cannot load it ({exc})") from None
        keep = set(cfg.joint_names)
        locked_values = dict(cfg.locked_joints)
        lock_ids: list[int] = []
        q_ref = pin.neutral(full)
        for jid in range(1, full.njoints):
            jname = full.names[jid]
            if jname in keep:
                continue
            lock_ids.append(jid)
            if jname in locked_values and full.joints[jid].nq == 1:
                q_ref[full.joints[jid].idx_q] = locked_values[jname]
        model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full
        names = tuple(model.names[1:])
        if model.nq != model.nv:
            raise UrdfError(str(cfg.urdf_path),
                            "continuous joints are not supported: give them <limit> bounds")
        if names != cfg.joint_names:
            raise UrdfError(
                str(cfg.urdf_path),
                f"Pinocchio orders the joints {list(names)}, the config {list(cfg.joint_names)}; "
                "list them in Pinocchio's order in the robot file's [joints] names",
            )
        if not model.existFrame(cfg.ee_frame):
            raise FrameNotFound(cfg.ee_frame, [f.name for f in model.frames], str(cfg.urdf_path))
        self._pin = pin
        self.model = model
        self.data = model.createData()
        self.frame_id = int(model.getFrameId(cfg.ee_frame))
        self.nq = int(model.nq)
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._q_lo = np.array(cfg.q_min, dtype=np.float64)
        self._q_hi = np.array(cfg.q_max, dtype=np.float64)
        self._dq_max = np.array(cfg.dq_max, dtype=np.float64)
        self._post = np.array(cfg.home_q, dtype=np.float64)
        self._lam2 = float(cfg.ik_damping) ** 2
        self._w_rot = float(cfg.orientation_weight)
        self._e = np.zeros(6)
        self._e_lin = self._e[:3]
        self._e_rot = self._e[3:]
        self._z = np.zeros(self.nq)
        self._posture_gain = float(cfg.posture_gain)
        self._log3 = pin.log3
        # Bound once: the control loop calls these every tick (oMf is Pinocchio's
        # frame-placement vector of ``data``; its elements update in place).
        self._cfj = pin.computeFrameJacobian
        self._oMf = self.data.oMf
        self._fkin = pin.forwardKinematics
        self._ufp = pin.updateFramePlacement
        # A second buffer for the controller's post-IK check: FK + Jacobian of the new
        # command, reused by the next tick (nothing else writes it).
        self.data_next = model.createData()
        self._oMf_next = self.data_next.oMf
        self._q_lo_list = self._q_lo.tolist()
        self._q_hi_list = self._q_hi.tolist()
        self._damp3 = self._lam2 * np.eye(3)
        self._damp6 = np.eye(6)
        self._set_orientation_weight(self._w_rot)
        from scipy.linalg import lapack

        self._dposv = lapack.dposv
        self._cached_dt = -1.0
        self._cached_inv_vmax = np.zeros(self.nq)
        self._cached_vmax_list: list[float] = []
        # Orientation the IK holds when asked for a position only: the home orientation.
        self.home_rotation = self.fk_pose(cfg.home_q)[1]

    # ------------------------------------------------------------------ FK / Jacobian

    def _check_q(self, q: FloatArray) -> FloatArray:
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (self.nq,):
            raise ValueError(f"q must have shape ({self.nq},), got {q.shape}")
        return q

    def fk(self, q: FloatArray) -> FloatArray:
        """End-effector frame position (m, world) at joint angles ``q`` (rad)."""
        return self.fk_pose(q)[0]

    def fk_pose(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """End-effector frame ``(position (3,) m, rotation (3, 3))`` in the world frame."""
        pin = self._pin
        pin.forwardKinematics(self.model, self.data, self._check_q(q))
        pose = pin.updateFramePlacement(self.model, self.data, self.frame_id)
        return np.array(pose.translation), np.array(pose.rotation)

    def fk_list(self, q: FloatArray) -> list[float]:
        """End-effector position (m) at ``q`` (rad, (nq,) float64) as a 3-list (cheapest)."""
        self._fkin(self.model, self.data, q)
        return self._ufp(self.model, self.data, self.frame_id).translation.tolist()  # type: ignore[no-any-return,unused-ignore]

    def fk_jacobian_next(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`fk_jacobian` into :attr:`data_next` (views valid until its next call)."""
        J = self._cfj(self.model, self.data_next, q, self.frame_id, self._lwa)
        pose = self._oMf_next[self.frame_id]
        return pose.translation, pose.rotation, J

    def jacobian(self, q: FloatArray) -> FloatArray:
        """(6, nq) ``LOCAL_WORLD_ALIGNED`` frame Jacobian (linear rows first) at ``q``."""
        return np.array(
            self._pin.computeFrameJacobian(
                self.model, self.data, self._check_q(q), self.frame_id, self._lwa
            )
        )

    def fk_jacobian(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position (m), rotation and (6, nq) Jacobian in one pass (the control-loop call).

        The arrays are views of Pinocchio's buffers, valid until the next call.
        """
        J = self._cfj(self.model, self.data, q, self.frame_id, self._lwa)
        pose = self._oMf[self.frame_id]
        return pose.translation, pose.rotation, J

    # ------------------------------------------------------------------ IK

    def ik_step(
        self,
        q: FloatArray,
        x_des: FloatArray,
        *,
        dt: float,
        posture: FloatArray | None = None,
        R_des: FloatArray | None = None,
        max_step: float | None = None,
    ) -> FloatArray:
        """One damped-least-squares step from ``q`` (rad) toward ``x_des`` (m).

        ``dt`` (s) bounds the step by the joint velocity limits (``|Δq_i| ≤
        dq_max_i·dt``) and scales the posture task; ``posture`` (rad, default
        ``home_q``) is pulled in the null space; ``R_des`` is the desired
        orientation (default: the home orientation; ignored when the config's
        ``orientation_weight`` is 0); ``max_step`` (m) clips the position error
        of one step (used by :meth:`solve_ik`). Returns the next joint vector,
        always inside the joint limits.
        """
        q = self._check_q(q)
        x, R, J = self.fk_jacobian(q)
        return self.dls(q, x, R, J, x_des, dt=dt, posture=posture, R_des=R_des,
                        max_step=max_step)

    def dls(
        self,
        q: FloatArray,
        x: FloatArray,
        R: FloatArray,
        J: FloatArray,
        x_des: FloatArray,
        *,
        dt: float,
        posture: FloatArray | None = None,
        R_des: FloatArray | None = None,
        max_step: float | None = None,
    ) -> FloatArray:
        """The DLS step of :meth:`ik_step` given ``fk_jacobian(q)``'s ``x``, ``R``, ``J``.

        Written flat (locals, few calls): it is most of a control tick's cost.
        """
        e = self._e
        e_lin = self._e_lin
        np.subtract(x_des, x, out=e_lin)
        if max_step is not None:
            n = math.sqrt(float(e_lin.dot(e_lin)))
            if n > max_step:
                e_lin *= max_step / n
        w = self._w_rot
        if w > 0.0:
            rot = self._log3((self.home_rotation if R_des is None else R_des).dot(R.T))
            # At most ROT_RATE rad/s of orientation correction, so a large orientation
            # error never starves the position task.
            n = math.sqrt(float(rot.dot(rot)))
            cap = ROT_RATE * dt
            if n <= cap:
                self._e_rot[:] = rot
            else:
                np.multiply(rot, cap / n, out=self._e_rot)
            # Row weights W = diag(1, 1, 1, w, w, w) on the task are the same as the
            # damping λ²·W⁻² on J Jᵀ: Jᵀ W (W J Jᵀ W + λ² I)⁻¹ W e = Jᵀ (J Jᵀ + λ² W⁻²)⁻¹ e.
            Jt = J
            task = e
            lam2 = self._damp6
        else:
            Jt = J[:3]
            task = e_lin
            lam2 = self._damp3
        if dt != self._cached_dt:
            self._inv_vmax(dt)
        z = self._z
        np.subtract(self._post if posture is None else posture, q, out=z)
        z *= self._posture_gain * dt
        JtT = Jt.T
        A = Jt.dot(JtT)
        A += lam2
        # A and the right-hand side are temporaries: let LAPACK factor/solve in place.
        _, y, info = self._dposv(A, task - Jt.dot(z), 0, 1, 1)
        if info != 0:  # not positive definite: only with NaN input
            A = Jt.dot(JtT)
            A += lam2
            y = np.linalg.lstsq(A, task - Jt.dot(z), rcond=None)[0]
        dq = JtT.dot(y)
        dq += z
        # One pass over plain floats: the velocity-limit ratio and the position limits.
        ratio = 1.0
        inside = True
        for d, qi, vmax, lo, hi in zip(dq.tolist(), q.tolist(), self._cached_vmax_list,
                                       self._q_lo_list, self._q_hi_list, strict=True):
            if d > vmax or -d > vmax:
                ratio = max(ratio, abs(d) / vmax)
            if not lo <= qi + d <= hi:
                inside = False
        if ratio > 1.0:
            dq /= ratio  # uniform: the Cartesian direction is kept
        q_next = q + dq
        # q and q + dq inside the limits ⇒ so is every point between (the scaled step).
        if not inside:
            q_next = self._clamp_resolve(q, dq, Jt, task, z, self._cached_inv_vmax)
            np.minimum(q_next, self._q_hi, out=q_next)
            np.maximum(q_next, self._q_lo, out=q_next)
        return q_next

    def _solve_task(self, Jt: FloatArray, rhs: FloatArray) -> FloatArray:
        """``Jtᵀ (Jt Jtᵀ + λ² I)⁻¹ rhs`` by a Cholesky solve (LAPACK ``dposv``)."""
        A = Jt.dot(Jt.T)
        A += self._damp6 if A.shape[0] == 6 else self._damp3
        _, y, info = self._dposv(A, rhs)
        if info != 0:  # not positive definite (cannot happen with λ > 0 unless NaN)
            y = np.linalg.lstsq(A, rhs, rcond=None)[0]
        out: FloatArray = Jt.T.dot(y)
        return out

    def _inv_vmax(self, dt: float) -> FloatArray:
        """1 / (dq_max·dt), cached for the last ``dt`` (the control loop uses one)."""
        if dt != self._cached_dt:
            if not dt > 0.0:
                raise ValueError(f"dt must be > 0 s, got {dt}")
            self._cached_dt = dt
            self._cached_inv_vmax = 1.0 / (self._dq_max * dt)
            self._cached_vmax_list = (self._dq_max * dt).tolist()
        return self._cached_inv_vmax

    def _clamp_resolve(
        self,
        q: FloatArray,
        dq: FloatArray,
        Jt: FloatArray,
        task: FloatArray,
        z: FloatArray,
        inv_vmax: FloatArray,
    ) -> FloatArray:
        """Freeze joints that would leave their limits at the limit; re-solve for the rest."""
        z = z.copy()
        lo = self._q_lo - q
        hi = self._q_hi - q
        free = np.ones(self.nq, dtype=bool)
        fixed = np.zeros(self.nq)
        Jf = Jt.copy()
        for _ in range(self.nq):
            bad = free & ((dq < lo) | (dq > hi))
            if not bad.any():
                break
            fixed[bad] = np.clip(dq[bad], lo[bad], hi[bad])
            free &= ~bad
            Jf[:, bad] = 0.0
            if not free.any():
                dq = fixed.copy()
                break
            zf = np.where(free, z, 0.0)  # z is the posture step (scratch: copy on entry)
            rhs = task - Jt @ fixed - Jf @ zf
            dq = np.where(free, zf + self._solve_task(Jf, rhs), fixed)
            ratio = float(np.max(np.abs(dq) * inv_vmax))
            if ratio > 1.0:
                dq /= ratio
        return q + dq

    def solve_ik(
        self,
        x_des: FloatArray,
        q0: FloatArray | None = None,
        *,
        R_des: FloatArray | None = None,
        tol: float = 1e-4,
        max_iter: int = 300,
    ) -> FloatArray:
        """Joint angles (rad) placing the end-effector frame at ``x_des`` (m) within ``tol`` (m).

        Iterates :meth:`ik_step` (with a 5 cm step cap) from ``q0`` (default
        ``home_q``); if the position cannot be reached with the desired
        orientation it retries position-only. Raises :class:`Unreachable`
        with the remaining distance when both fail.
        """
        target = np.asarray(x_des, dtype=np.float64)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise Unreachable(np.resize(np.nan_to_num(target.reshape(-1)), 3), math.inf,
                              self.cfg.name)
        start = np.array(self.cfg.home_q if q0 is None else q0, dtype=np.float64)
        best = math.inf
        for weight in (self._w_rot, 0.0) if self._w_rot > 0 else (0.0,):
            saved = self._w_rot
            self._set_orientation_weight(weight)
            try:
                q = start.copy()
                for it in range(max_iter):
                    # The posture pull leaves a λ-sized bias; drop it for the final iterations.
                    post = None if it < max_iter // 2 else q
                    q = self.ik_step(q, target, dt=0.05, posture=post, R_des=R_des, max_step=0.05)
                    err = float(np.linalg.norm(self.fk(q) - target))
                    best = min(best, err)
                    if err <= tol:
                        return q
            finally:
                self._set_orientation_weight(saved)
        raise Unreachable(target, best, self.cfg.name)

    def _set_orientation_weight(self, weight: float) -> None:
        self._w_rot = float(weight)
        rot_damp = self._lam2 / self._w_rot**2 if self._w_rot > 0 else 1.0
        self._damp6 = np.diag([self._lam2] * 3 + [rot_damp] * 3)

    def reachable(self, x: FloatArray | tuple[float, float, float]) -> bool:
        """Cheap geometric test: ``x`` (m) is inside the workspace box and reach sphere."""
        return self.cfg.workspace.contains(tuple(float(v) for v in np.asarray(x).reshape(-1)))


def measure_workspace(cfg: RobotConfig) -> RobotConfig:
    """A copy of ``cfg`` whose workspace is measured from the kinematics (for a bare URDF).

    The shoulder is the second movable joint's origin at the home posture (the
    first if there is only one); the reach is the summed length of the joint
    origins' chain from there to the end-effector frame; the box is the
    reach cube around the shoulder, cut at z = 0 (the base); ``d_max`` is
    twice the reach.
    """
    import dataclasses

    kin = Kinematics(cfg)
    pin = kin._pin
    pin.forwardKinematics(kin.model, kin.data, np.asarray(cfg.home_q))
    pin.updateFramePlacements(kin.model, kin.data)
    origins = [np.array(kin.data.oMi[j].translation) for j in range(1, kin.model.njoints)]
    origins.append(np.array(kin.data.oMf[kin.frame_id].translation))
    shoulder = origins[1] if len(origins) > 2 else origins[0]
    k0 = 1 if len(origins) > 2 else 0
    reach = float(sum(np.linalg.norm(b - a) for a, b in zip(origins[k0:], origins[k0 + 1:],
                                                            strict=False)))
    reach = max(reach, 0.05)
    box_min = shoulder - reach
    box_min[2] = max(box_min[2], 0.0)  # not below the base's mounting plane
    box_max = shoulder + reach
    ws = Workspace(
        center=(float(shoulder[0]), float(shoulder[1]), float(shoulder[2])),
        reach=reach,
        box_min=(float(box_min[0]), float(box_min[1]), float(box_min[2])),
        box_max=(float(box_max[0]), float(box_max[1]), float(box_max[2])),
        d_max=2.0 * reach,
    )
    return dataclasses.replace(cfg, workspace=ws)

