"""Operator intention estimation (paper, "Operator intention estimation").

* :mod:`~hrcdsl.intention.features` — the snapshot ``h = (d_p, d_h, ‖F‖)`` (numpy);
* :mod:`~hrcdsl.intention.rule` — the Δ/λ sequence rule (numpy);
* :mod:`~hrcdsl.intention.geometric` — :class:`GeometricIntention`, a torch-free
  baseline ``IntentionSource``;
* :mod:`~hrcdsl.intention.models` — the FF and LSTM networks, safe save/load (torch);
* :mod:`~hrcdsl.intention.dataset` — the on-disk dataset format, slicing, split;
* :mod:`~hrcdsl.intention.train` — Algorithm 1, grid, evaluation report (torch);
* :mod:`~hrcdsl.intention.online` — :class:`LstmIntention`, the batched online
  ``IntentionSource`` (torch).

Importing this package does not import torch; :func:`load_default_source` does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from hrcdsl.intention.errors import DatasetError, ModelFileError
from hrcdsl.intention.geometric import GeometricIntention

if TYPE_CHECKING:
    from hrcdsl.intention.online import LstmIntention

__all__ = [
    "DatasetError",
    "GeometricIntention",
    "ModelFileError",
    "default_model_path",
    "load_default_source",
]


def default_model_path() -> str:
    """Filesystem path of the shipped pretrained LSTM (``pretrained/lstm.pt``)."""
    from importlib.resources import files

    return str(files("hrcdsl.intention").joinpath("pretrained", "lstm.pt"))


def load_default_source(**kwargs: object) -> LstmIntention:
    """The :class:`~hrcdsl.intention.online.LstmIntention` with the shipped model.

    Keyword arguments go to :class:`LstmIntention`. Raises :class:`ModelFileError`
    if the shipped file is missing or corrupt.
    """
    from hrcdsl.intention.online import LstmIntention

    return LstmIntention.from_file(default_model_path(), **kwargs)  # type: ignore[arg-type]
