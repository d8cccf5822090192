"""One result type and one status table for every attitude model (compiled or exudyn).

Codes live in physics/kernels/status.py so that compiled loops can return them; this module gives
each its message and :class:`Trajectory`, what a run hands back to the recorder.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from edt_exudyn.physics.kernels.status import (STATUS_ALTITUDE, STATUS_DONE, STATUS_ERROR, STATUS_IMPACT,  # noqa: F401
                             STATUS_INTERRUPTED, STATUS_NOT_FINITE, STATUS_OML_FAILED, STATUS_STEP_TOO_SMALL,
                             STATUS_UNPHYSICAL, STATUS_NOT_FINITE_FORCE, STATUS_TUMBLED, STATUS_INCONSISTENT)

MESSAGES = {
    STATUS_DONE: "duration: reached simulation.duration_days",
    STATUS_ALTITUDE: "altitude: fell below simulation.stop_altitude_km",
    STATUS_INTERRUPTED: "interrupted: stopped by a signal (Ctrl-C or SIGTERM); the output holds what was computed",
    STATUS_STEP_TOO_SMALL: "error: the step size fell below 1e-6 s",
    STATUS_NOT_FINITE: "error: the state became non-finite",
    STATUS_ERROR: "error: the solver failed",
    STATUS_IMPACT: "impact: the orbit reached the Earth's surface",
    STATUS_OML_FAILED: "error: the OML current solve failed",
    STATUS_UNPHYSICAL: "error: the tether left its physical bounds",
    STATUS_NOT_FINITE_FORCE: "error: the force became non-finite",
    STATUS_INCONSISTENT: "error: the flexible tether's centre of mass departed from its point-mass orbit",
    STATUS_TUMBLED: "tumbled: the rigid bar passed the horizontal (simulation.stop_on_tumble)",
}
SUCCESS = (STATUS_DONE, STATUS_ALTITUDE, STATUS_TUMBLED)

# summary.json's "status" (and sweep.csv's, campaign.json's): one word per way a run ended, the
# code itself in "status_code" (docs/output-schema.md). "ok": the run answered its question, by
# reaching the duration or the deorbit event (the stop altitude); "stopped": an optional early
# stop the case asked for (simulation.stop_on_tumble); "interrupted": a signal, the rows so far
# kept; "failed": every negative code (the run could not go on).
STATUS_WORDS = ("ok", "stopped", "interrupted", "failed")
_WORD_OF_CODE = {STATUS_DONE: "ok", STATUS_ALTITUDE: "ok", STATUS_TUMBLED: "stopped",
                 STATUS_INTERRUPTED: "interrupted"}
FINISHED_WORDS = ("ok", "stopped")      # runs that ended as the case asked (``success``)


def status_word(code: int) -> str:
    """The word (STATUS_WORDS) of a status code: 'failed' for any code not named above."""
    return _WORD_OF_CODE.get(int(code), "failed")


def message(status: int) -> str:
    return MESSAGES.get(status, f"error: status {status}")


@dataclass
class Trajectory:
    """What any attitude model's run returns.

    ``t_s`` (n,) output times after the epoch, ``y`` (n, 6) the inertial state of the system's
    centre of mass at those times (plus attitude states after column 6 for compiled attitude
    models), ``columns`` extra time-series columns computed by the model itself, ``arrays``
    extra arrays saved in nodes.npz (flexible tethers).
    """

    t_s: np.ndarray
    y: np.ndarray
    status: int
    message: str
    nfev: int
    wall_s: float
    columns: dict = field(default_factory=dict)
    arrays: dict = field(default_factory=dict)
    details: object = None

    @property
    def success(self) -> bool:
        return self.status in SUCCESS
