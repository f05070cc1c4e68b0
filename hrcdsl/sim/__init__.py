"""Simulation: the robot ``Backend`` protocol, the pybullet back end, the scene, the operator.

* :mod:`~hrcdsl.sim.backend` — :class:`Backend`, :class:`ForceInjector`, :class:`JointState`
  (numpy only; what a real robot driver implements);
* :mod:`~hrcdsl.sim.pybullet_backend` — :class:`PybulletBackend` (pybullet);
* :mod:`~hrcdsl.sim.scene` — :func:`build_scene` (table and target markers);
* :mod:`~hrcdsl.sim.operator` — :class:`SimulatedOperator`, :class:`OperatorParams`,
  :func:`resolve_order` (numpy only).

Importing this package imports neither pybullet nor pinocchio. See ``docs/run.md``.
"""
