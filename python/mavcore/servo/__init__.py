"""Image-based visual servoing for aerial grasping of a cylinder (thesis 2.4-2.10).

- :mod:`~mavcore.servo.geometry`: tangent points (2.26), Γ and Γ^-1 (2.28), J and J̇ (2.29),
  the measured-to-virtual map (2.54).
- :mod:`~mavcore.servo.dynamics`: planar quadrotor (2.30), image-plane dynamics (2.33)-(2.34).
- :mod:`~mavcore.servo.flatness`: f, θ, θ̇, M from v and its derivatives (2.35)-(2.41).
- :mod:`~mavcore.servo.minsnap` / :mod:`~mavcore.servo.planning`: minimum snap (2.42) in v,
  closed-form KKT or OSQP with attitude and visibility limits.
- :mod:`~mavcore.servo.control`: attitude (2.43)-(2.46), IBVS (2.49)-(2.53), conditions
  (A.11)-(A.14).
- :mod:`~mavcore.servo.tracker`: the ViSP cylinder edge tracker of the C++ core.
- :mod:`~mavcore.servo.simulation` / :mod:`~mavcore.servo.scenarios`: closed loop, swoop, hover,
  moving target.
"""

from __future__ import annotations

from mavcore.servo.control import (
    ServoGains,
    StabilityReport,
    attitude_moment,
    ibvs_command,
    stability_conditions,
)
from mavcore.servo.dynamics import PlanarQuadrotor
from mavcore.servo.flatness import FlatState, flat_to_inputs
from mavcore.servo.geometry import (
    CylinderGeometry,
    OutsideValidSetError,
    measured_from_virtual,
    virtual_from_measured,
)
from mavcore.servo.minsnap import PiecewisePolynomial, min_snap
from mavcore.servo.planning import PlanLimits, plan_image_trajectory
from mavcore.servo.simulation import SimulationConfig, SimulationResult, simulate
from mavcore.servo.tracker import CylinderTracker, EdgeMeasurement, TrackerOptions

__all__ = [
    "CylinderGeometry",
    "OutsideValidSetError",
    "virtual_from_measured",
    "measured_from_virtual",
    "PlanarQuadrotor",
    "FlatState",
    "flat_to_inputs",
    "PiecewisePolynomial",
    "min_snap",
    "PlanLimits",
    "plan_image_trajectory",
    "ServoGains",
    "StabilityReport",
    "attitude_moment",
    "ibvs_command",
    "stability_conditions",
    "SimulationConfig",
    "SimulationResult",
    "simulate",
    "CylinderTracker",
    "EdgeMeasurement",
    "TrackerOptions",
]
