"""Programs built in Python: a small builder, the paper's scenarios, and generated WMs.

The executive runs any :class:`~hrcdsl.ltm.Program`; these are built without
the language front end, for tests, the Fig. 4 reproduction and the benchmark:

* :func:`tapping_program` — the tapping study's WM (Fig. 8), the same
  structure as ``examples/tapping.hrc``;
* :func:`waypoints_program` — Fig. 3's five always-enabled waypoints;
* :func:`generated_program` — a root over ``k`` tasks, each with a reach
  released by one boolean variable and a monitor (``1 + 3k`` nodes), the
  benchmark's shape;
* :func:`geometry_program` — ``k`` reaches released by robot facts of ``k``
  targets (the benchmark's geometry row).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from hrcdsl.ltm import (
    And,
    BehaviorSpec,
    Compare,
    Condition,
    Const,
    Effect,
    Expr,
    Mode,
    Not,
    Or,
    Primitive,
    Program,
    Ref,
    ResourceDef,
    StaticLibrary,
    Subtask,
    TargetDef,
    TaskInstance,
    Term,
    Value,
    VariableDef,
    VarType,
)


def T(name: str, *args: int | str | Term) -> Term:
    """A ground term: ``T("hole", 1)`` is ``hole(1)``."""
    return Term(name, tuple(args))


def var(key: str, vtype: VarType = "bool") -> Ref:
    """A reference to world key ``key``."""
    return Ref(key, vtype)


def cond(expr: Expr | bool, text: str | None = None) -> Condition:
    """A condition; ``text`` defaults to the expression rendered in task-language syntax."""
    from hrcdsl.executive.explain import render

    e: Expr = Const(expr) if isinstance(expr, bool) else expr
    return Condition(e, text if text is not None else render(e))


class ProgramBuilder:
    """Collects declarations and schemas, then :meth:`build` makes a :class:`Program`."""

    def __init__(self, root: Term) -> None:
        self.root = root
        self._instances: dict[Term, TaskInstance] = {}
        self._derived: dict[str, Condition] = {}
        self._targets: dict[str, TargetDef] = {}
        self._resources: dict[str, ResourceDef] = {}
        self._variables: dict[str, VariableDef] = {}

    def target(
        self, term: Term, position: Sequence[float], radius: float = 0.02, area: float = 0.06
    ) -> str:
        """Declare a target at ``position`` (m) with reach ``radius`` and ``area`` (m)."""
        key = str(term)
        self._targets[key] = TargetDef(term, np.asarray(position, dtype=np.float64), radius, area)
        return key

    def resource(self, name: str) -> None:
        """Declare a non-shareable resource."""
        self._resources[name] = ResourceDef(name)

    def variable(self, key: str, vtype: VarType, initial: Value) -> None:
        """Declare a world variable."""
        self._variables[key] = VariableDef(key, vtype, initial)

    def define(self, key: str, condition: Condition) -> None:
        """Declare a derived predicate."""
        self._derived[key] = condition

    def schema(
        self,
        term: Term,
        subtasks: Iterable[tuple[Term, Condition] | tuple[Term, Condition, float]],
        post: Condition | None = None,
    ) -> None:
        """An abstract task ``schema(term, [(m_i, r_i[, w_i]) …], post)``."""
        subs = tuple(
            Subtask(s[0], s[1], float(s[2]) if len(s) > 2 else 1.0)
            for s in subtasks
        )
        self._instances[term] = TaskInstance(term, subs, post)

    def behavior(
        self,
        term: Term,
        primitive: Primitive | str,
        target: Term | None = None,
        resources: Sequence[str] = (),
        completion: Condition | None = None,
        effects: Sequence[tuple[str, Value]] = (),
    ) -> None:
        """A concrete task (behavior); ``primitive`` a :class:`Primitive` or its spelling."""
        spec = BehaviorSpec(
            Primitive(primitive),
            target,
            tuple(resources),
            completion,
            tuple(Effect(k, v) for k, v in effects),
        )
        self._instances[term] = TaskInstance(term, (), None, spec)

    def build(
        self,
        *,
        balance: float = 0.5,
        mode: Mode = Mode.PROACTIVE,
        params: Mapping[str, float] | None = None,
    ) -> Program:
        """The program."""
        return Program(
            root=self.root,
            library=StaticLibrary(dict(self._instances), dict(self._derived)),
            targets=dict(self._targets),
            resources=dict(self._resources),
            variables=dict(self._variables),
            params=dict(params or {"lambda": 0.5}),
            balance=balance,
            mode=mode,
        )


HOLES: tuple[tuple[float, float, float], ...] = (
    (0.50, -0.25, 0.20),
    (0.60, -0.12, 0.20),
    (0.50, 0.00, 0.20),
    (0.60, 0.12, 0.20),
    (0.50, 0.25, 0.20),
)
"""Hole positions (m) of the tapping example (same as ``examples/tapping.hrc``)."""


def tapping_program(*, balance: float = 0.5, mode: Mode = Mode.PROACTIVE) -> Program:
    """The tapping study's WM (paper Fig. 8; structure of ``examples/tapping.hrc``).

    Root ``tapping`` over five ``tappingTask(ID)`` (each: ``approach(ID)``
    released by ``tool == tap and not busy``, ``executeTapping(ID)`` released
    by ``tool == tap and reached(hole(ID))`` and setting ``tapped(ID)``, and
    ``monitorTapping(ID)``), ``monitorWp`` and ``hcStream``;
    ``busy = any I: inside(hole(I)) and not tapped(I)``.
    """
    n = len(HOLES)
    b = ProgramBuilder(T("tapping"))
    b.resource("arm")
    b.variable("tool", "atom", "tap")
    for i, pos in enumerate(HOLES, start=1):
        b.target(T("hole", i), pos, 0.02, 0.06)
        b.variable(f"tapped({i})", "bool", False)
    busy = Or(
        tuple(
            And((var(f"inside(hole({i}))"), Not(var(f"tapped({i})")))) for i in range(1, n + 1)
        )
    )
    b.define("busy", cond(busy, "any I in 1..5: inside(hole(I)) and not tapped(I)"))
    tool = Compare("==", var("tool", "atom"), Const("tap"))
    for i in range(1, n + 1):
        b.schema(
            T("tappingTask", i),
            [
                (T("approach", i), cond(And((tool, Not(var("busy")))), "tool == tap and not busy")),
                (
                    T("executeTapping", i),
                    cond(
                        And((tool, var(f"reached(hole({i}))"))),
                        f"tool == tap and reached(hole({i}))",
                    ),
                ),
                (T("monitorTapping", i), cond(True)),
            ],
            cond(var(f"tapped({i})")),
        )
        hole = T("hole", i)
        b.behavior(T("approach", i), "reach", hole, ["arm"], cond(var(f"reached(hole({i}))")))
        b.behavior(
            T("executeTapping", i), "tap", hole, ["arm"], None, [(f"tapped({i})", True)]
        )
        b.behavior(T("monitorTapping", i), "monitor")
    b.behavior(T("monitorWp"), "monitor")
    b.behavior(T("hcStream"), "monitor")
    b.schema(
        T("tapping"),
        [(T("tappingTask", i), cond(True)) for i in range(1, n + 1)]
        + [(T("monitorWp"), cond(True)), (T("hcStream"), cond(True))],
        cond(And(tuple(var(f"tapped({i})") for i in range(1, n + 1))), "all I in 1..5: tapped(I)"),
    )
    return b.build(balance=balance, mode=mode, params={"lambda": 0.5})


WAYPOINTS: tuple[tuple[float, float, float], ...] = (
    (0.05, 0.08, 0.0),
    (0.08, -0.07, 0.0),
    (0.34, 0.05, 0.0),
    (0.60, 0.00, 0.0),
    (0.50, 0.30, 0.0),
)
"""Fig. 3's waypoints WP1…WP5 (m), end effector starting near WP1/WP2 at the origin."""


def waypoints_program(*, balance: float = 0.5, d_max: float = 1.0) -> Program:
    """Fig. 3: five reach behaviors, always enabled, same task-based influence."""
    b = ProgramBuilder(T("waypoints"))
    b.resource("arm")
    subs = []
    for i, pos in enumerate(WAYPOINTS, start=1):
        b.target(T("wp", i), pos, 0.01, 0.03)
        b.behavior(T("goto", i), "reach", T("wp", i), ["arm"], cond(False))
        subs.append((T("goto", i), cond(True)))
    b.schema(T("waypoints"), subs, cond(False))
    return b.build(balance=balance, params={"lambda": 0.5, "d_max": d_max})


def generated_program(k: int, *, n_targets: int | None = None, seed: int = 0) -> Program:
    """A WM of ``1 + 3k`` nodes: root over ``task(j)``, each with ``act(j)`` and ``mon(j)``.

    ``act(j)`` reaches target ``wp(j mod n_targets)`` on ``arm`` and is
    released by boolean variable ``v(j)`` (initially true, so every act
    competes); ``mon(j)`` is a monitor. Targets lie at seeded random
    positions in a 1 m cube. This is the benchmark's shape: a parallel root
    over reactive sequences of a condition leaf and a running action leaf.
    """
    nt = max(1, k // 10) if n_targets is None else n_targets
    rng = np.random.default_rng(seed)
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    for j in range(nt):
        b.target(T("wp", j), rng.uniform(-0.5, 0.5, size=3).tolist(), 0.02, 0.06)
    subs = []
    for j in range(k):
        b.variable(f"v({j})", "bool", True)
        b.schema(
            T("task", j),
            [(T("act", j), cond(var(f"v({j})"))), (T("mon", j), cond(True))],
            cond(False),
        )
        b.behavior(T("act", j), "reach", T("wp", j % nt), ["arm"], cond(False))
        b.behavior(T("mon", j), "monitor")
        subs.append((T("task", j), cond(True)))
    b.schema(T("root"), subs, cond(False))
    return b.build(params={"lambda": 0.5, "d_max": 1.5})


def geometry_program(k: int, *, seed: int = 0) -> Program:
    """A WM of ``1 + k`` nodes whose releasers read the robot facts of ``k`` targets.

    ``go(j)`` reaches target ``t(j)`` on ``arm``, released by
    ``inside(t(j)) or not reached(t(j))`` and accomplished when ``reached(t(j))``
    and ``distance(t(j)) < 0.05``. Targets lie at seeded random positions in a
    1 m cube with a 0.3 m reach radius and a 0.5 m area, so a moving end
    effector changes many facts every tick.
    """
    rng = np.random.default_rng(seed)
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    subs = []
    for j in range(k):
        t = T("t", j)
        b.target(t, rng.uniform(-0.5, 0.5, size=3).tolist(), 0.3, 0.5)
        reached = var(f"reached({t})")
        done = And((reached, Compare("<", var(f"distance({t})", "number"), Const(0.05))))
        b.behavior(T("go", j), "reach", t, ["arm"], cond(done))
        subs.append((T("go", j), cond(Or((var(f"inside({t})"), Not(reached))))))
    b.schema(T("root"), subs, None)
    return b.build(params={"lambda": 0.5, "d_max": 1.5})
