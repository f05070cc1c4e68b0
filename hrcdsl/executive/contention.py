"""Contention (Eq. 2): which competing behavior wins each resource.

A pure function over arrays, separate from the working memory so that it can
be tested against the equation directly (``tests/executive/test_contention.py``).

For each declared resource ``v`` the **leader** is the argmax of the
activation μ over the behaviors competing for ``v``; **ties** go to the
behavior allocated first (the lowest behavior index). A behavior needing
**several resources** wins only if it leads every one of them; a resource
whose leader does not lead all of its resources has no winner this tick.
With a **hysteresis** margin δ > 0 the previous winner of ``v`` keeps it
while it competes and a challenger's μ does not exceed its own by more than
δ. The rules are documented in ``docs/executive.md`` (Contention).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
Mask = npt.NDArray[np.bool_]
Index = npt.NDArray[np.intp]


@dataclass(frozen=True)
class Contenders:
    """The static layout of Eq. 2 over ``n`` behaviors (indices in allocation order).

    ``resources`` the declared resources in declaration order; ``members[v]``
    the ascending indices of the behaviors needing ``v``; ``needs[b]`` the
    resources behavior ``b`` needs (without repeats).
    """

    resources: tuple[str, ...]
    members: Mapping[str, Index]
    needs: tuple[tuple[str, ...], ...]

    @property
    def multi(self) -> bool:
        """Whether some behavior needs several resources."""
        return any(len(n) > 1 for n in self.needs)

    @property
    def single(self) -> bool:
        """One resource, needed alone by every behavior that needs any."""
        return len(self.resources) == 1 and not self.multi

    @staticmethod
    def build(resources: Sequence[str], needs: Sequence[Sequence[str]]) -> Contenders:
        """The layout for behaviors ``0..len(needs)-1`` needing ``needs[b]``."""
        uniq = tuple(tuple(dict.fromkeys(n)) for n in needs)
        members: dict[str, list[int]] = {r: [] for r in resources}
        for b, res in enumerate(uniq):
            for r in res:
                members[r].append(b)
        return Contenders(
            tuple(resources),
            {r: np.array(v, dtype=np.intp) for r, v in members.items()},
            uniq,
        )


def contend(
    layout: Contenders,
    mu: F64,
    competing: Mask,
    *,
    previous: Mapping[str, int] | None = None,
    hysteresis: float = 0.0,
    single: bool | None = None,
    multi: bool | None = None,
) -> dict[str, int]:
    """The winner's behavior index per resource (Eq. 2); resources without a winner are absent.

    ``mu`` the activations μ_b, ``competing`` which behaviors compete (enabled,
    not accomplished, no ancestor accomplished, needing a resource);
    ``previous`` last tick's winners (for the hysteresis margin
    ``hysteresis`` ≥ 0, in units of μ). ``single``/``multi`` may pass the
    layout's cached :attr:`Contenders.single`/:attr:`Contenders.multi`.
    """
    if single is None:
        single = layout.single
    mu_c = np.where(competing, mu, -np.inf)
    leaders: dict[str, int] = {}
    if single and not hysteresis:
        if mu_c.size:
            j = int(mu_c.argmax())  # argmax: the first maximum, i.e. the earliest allocated
            if mu_c[j] != -np.inf:
                leaders[layout.resources[0]] = j
        return leaders
    prev = previous or {}
    for r in layout.resources:
        cand = layout.members[r]
        if not cand.size:
            continue
        vals = mu_c[cand]
        j = int(vals.argmax())
        best = vals[j]
        if best == -np.inf:
            continue
        lead = int(cand[j])
        if hysteresis:
            inc = prev.get(r, -1)
            if inc >= 0 and inc != lead and competing[inc] and mu[inc] + hysteresis >= best:
                lead = inc
        leaders[r] = lead
    if layout.multi if multi is None else multi:
        # a behavior wins only the resources of which it leads every one it needs;
        # a resource whose leader lost another resource has no winner this tick
        needs = layout.needs
        leaders = {r: b for r, b in leaders.items() if all(leaders.get(q) == b for q in needs[b])}
    return leaders
