"""
The live solver for a scenario: one place that picks the engine the bridge simulator runs.
"""

from __future__ import annotations

from typing import Optional

from .scenario import Scenario
from .solver import StreamingResponse


def make_streaming_engine(scenario: Scenario,
                          output_position_m: Optional[float] = None) -> StreamingResponse:
    """
    A streaming solver (``add_axle`` / ``evaluate`` / ``reset``) for the scenario's model.

    ``linearised``: the exact modal solution of Eq 4 with the Eq 8 dashpot.
    ``fractional``: the same exact solution of Eq 4 / Eq 6 with c D^alpha kept (diffusive
    representation, :mod:`.fractional`). Both through :meth:`Scenario.solver_system`.

    """
    return StreamingResponse(scenario.solver_system(), output_position_m)
