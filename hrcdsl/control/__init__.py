"""Low-level control: robot configs, Pinocchio kinematics, trajectories, admittance, Eq. 7, safety.

Modules (import them directly; this package root imports nothing heavy):

* :mod:`hrcdsl.control.robot` — :class:`RobotConfig`, :func:`load_robot` (no Pinocchio)
* :mod:`hrcdsl.control.kinematics` — :class:`Kinematics` (FK, Jacobian, DLS IK; Pinocchio)
* :mod:`hrcdsl.control.trajectory` — :class:`MinJerkPath`, :func:`path_length` (Eq. 4's d(i))
* :mod:`hrcdsl.control.admittance` — :class:`Admittance` (M ẍ + D ẋ + K (x − x_eq) = f_tot)
* :mod:`hrcdsl.control.shared` — :class:`SharedController`, :func:`shared_force` (Eq. 7)
* :mod:`hrcdsl.control.primitives` — :class:`PrimitiveRunner` (reach, tap, hold, follow)
* :mod:`hrcdsl.control.safety` — :class:`SafetyMonitor`, :class:`Event`
* :mod:`hrcdsl.control.controller` — :class:`CartesianController` (one 1 kHz tick)
* :mod:`hrcdsl.control.errors` — the errors above raise (all :class:`hrcdsl.errors.HrcError`)

See docs/control.md.
"""
