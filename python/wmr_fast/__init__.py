"""wmr_fast: batched closed-loop rollouts of a differential-drive robot's tracking controller.

The core (Rust, in ``wmr_fast._core``) simulates the tracking-error controller of the seed paper
as ``docs/MODEL.md`` describes it (with the paper's slips corrected); this package is its thin,
typed Python face.
"""

from ._core import InputError, Reference, ReferenceStopError, Robot, TooLargeError
from ._core import __version__ as __version__
from ._signs import GainSignWarning
from ._units import UnitWarning
from .analysis import (
    FrozenPoles,
    PaperCriterion,
    closed_loop_matrix,
    controllability_matrix,
    controllability_rank,
    floquet_multipliers,
    frozen_poles,
    linear_map,
    linearize,
    paper_criterion,
    sampled_spectral_radius,
    step_jacobians,
)
from .config import Criteria, Law, Noise
from .feasibility import Feasibility, FeasibilityWarning, Peak, feasibility
from .maps import MapData
from .margins import margins  # the function; the module stays importable as wmr_fast.margins
from .plant import Plant, PlantSpread
from .simulate import SimulationResult, release_record_memory, simulate
from .sweep import run_sweep, sweep  # the function; the module stays importable as wmr_fast.sweep
from .tune import TuneResult, tune  # likewise

__all__ = [
    "Criteria",
    "Feasibility",
    "FeasibilityWarning",
    "FrozenPoles",
    "GainSignWarning",
    "InputError",
    "Law",
    "MapData",
    "Noise",
    "PaperCriterion",
    "Plant",
    "PlantSpread",
    "Peak",
    "Reference",
    "ReferenceStopError",
    "Robot",
    "SimulationResult",
    "TooLargeError",
    "TuneResult",
    "UnitWarning",
    "closed_loop_matrix",
    "controllability_matrix",
    "controllability_rank",
    "feasibility",
    "floquet_multipliers",
    "frozen_poles",
    "linear_map",
    "linearize",
    "margins",
    "paper_criterion",
    "release_record_memory",
    "run_sweep",
    "sampled_spectral_radius",
    "simulate",
    "sweep",
    "step_jacobians",
    "tune",
]
