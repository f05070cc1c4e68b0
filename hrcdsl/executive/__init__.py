"""The attentional executive: WM graph, releasers, activations (Eqs. 1, 3–5), contention (Eq. 2).

>>> from hrcdsl.executive import Executive, Observation
>>> from hrcdsl.executive.programs import tapping_program
>>> import numpy as np
>>> ex = Executive(tapping_program())
>>> d = ex.tick(Observation(0.0, np.array([0.55, -0.25, 0.35])))
>>> d.winners["arm"]
'tapping/tappingTask(1)/approach(1)'
"""

from hrcdsl.executive.executive import MAX_DEPTH, MODES, Executive, NodeView
from hrcdsl.executive.explain import Explanation
from hrcdsl.executive.intention import IntentionSource, ScriptedIntention
from hrcdsl.executive.types import (
    BALANCED,
    GUIDANCE_FORCE,
    GUIDANCE_TIME,
    HUMAN_GUIDED,
    PRESETS,
    ROOT_ACTIVATION,
    TARGET_GUIDED,
    Decision,
    Drive,
    ExecutiveError,
    Observation,
    ObservationError,
    UnknownNodeError,
)

__all__ = [
    "BALANCED",
    "GUIDANCE_FORCE",
    "GUIDANCE_TIME",
    "HUMAN_GUIDED",
    "MAX_DEPTH",
    "MODES",
    "PRESETS",
    "ROOT_ACTIVATION",
    "TARGET_GUIDED",
    "Decision",
    "Drive",
    "Executive",
    "ExecutiveError",
    "Explanation",
    "IntentionSource",
    "NodeView",
    "Observation",
    "ObservationError",
    "ScriptedIntention",
    "UnknownNodeError",
]
