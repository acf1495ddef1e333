"""Error model and pre-touch sensing, shared by every backend.

- `rubikbot.sensing.errors`: the profile's `error_model:` section (actuation, slip, tolerances, sensor)
  and the named catastrophic failures.
- `rubikbot.sensing.pretouch`: pure functions from fingertip readings to a pose offset, a corrected
  grasp and an updated belief; the profile's `pretouch:` section (beam geometry, scan).
- `rubikbot.sensing.world`: truth and belief of one execution for physics-free backends.
"""

from __future__ import annotations

from rubikbot.sensing.errors import (DROPPED_CUBE, FAILURE_CAUSES, JAMMED_TURN, MISSED_LAYER, ErrorModel,
                                     SensingConfigError, error_model_of, parse_error_model)
from rubikbot.sensing.pretouch import (Estimate, GraspCorrection, GraspGeometry, PretouchConfig,
                                       correct_grasp, estimate, expected_distances, parse_pretouch,
                                       pretouch_of, scan_rays, update_belief)

__all__ = ["DROPPED_CUBE", "FAILURE_CAUSES", "JAMMED_TURN", "MISSED_LAYER", "ErrorModel", "Estimate",
           "GraspCorrection", "GraspGeometry", "PretouchConfig", "SensingConfigError", "correct_grasp",
           "error_model_of", "estimate", "expected_distances", "parse_error_model", "parse_pretouch",
           "pretouch_of", "scan_rays", "update_belief"]
