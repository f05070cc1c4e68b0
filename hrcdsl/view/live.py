"""``hrcdsl run --view/--record``: follow the run's trace into a Rerun recording.

The run writes its trace as usual (to a temporary file when ``--trace`` is
not given); a :class:`~hrcdsl.view.session.TraceFollower` thread logs each
record as it appears, so the viewer follows the run live and the ``.rrd``
holds exactly what the trace holds. The closed loop itself is untouched.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass
class LiveView:
    """The trace path the run writes, the recording stream and its follower thread."""

    trace: str
    record: str | None
    url: str | None
    follower: Any
    tmpdir: str | None = None

    @classmethod
    def start(cls, trace: str | None, record: str | None, view: str | None) -> LiveView:
        """Open the stream (spawn or serve the viewer, open the ``.rrd``) and start following."""
        from hrcdsl.view import require_rerun

        require_rerun()
        from hrcdsl.view.session import TraceFollower, open_stream

        stream, url = open_stream(viewer=view, save=record,
                                  name=Path(record or trace or "run").stem)
        tmpdir = None
        if trace is None:
            tmpdir = tempfile.mkdtemp(prefix="hrcdsl-view-")
            trace = str(Path(tmpdir) / "trace.jsonl")
        if url:
            print(f"web viewer: {url}", flush=True)
        follower = TraceFollower(trace, stream)
        follower.start()
        return cls(trace, record, url, follower, tmpdir)

    def finish(self) -> None:
        """Log the trace's last records, flush, remove a temporary trace."""
        self.follower.finish()
        if self.tmpdir is not None:
            shutil.rmtree(self.tmpdir, ignore_errors=True)
        if self.follower.error:
            print(f"hrcdsl run: viewer: {self.follower.error}", file=sys.stderr)

    def report(self) -> None:
        """Say where the recording went; keep serving the web viewer until Ctrl-C."""
        if self.record:
            print(f"recording written to {self.record} ({self.follower.recorder.ticks} ticks)")
        if self.url:
            from hrcdsl.view.session import serve_until_interrupted

            serve_until_interrupted(self.url)
