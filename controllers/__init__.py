"""Semi-active damper controllers for hoist-mj.

A controller is called once per control tick with an :class:`Observation`
and returns the four damper currents (A, each in [0, 1]); see
:mod:`controllers.base` for the interface and a twenty-line example.

==================  ==========================================================
name                law
==================  ==========================================================
``none``            no damper fitted: no damper force at all
``passive_off``     damper held at 0 A
``passive_on``      damper held at 1 A
``skyhook``         on-off skyhook: 1 A where V * V_r > 0
``groundhook``      on-off groundhook: 1 A where (V - V_r) * V_r < 0
``hybrid``          skyhook-groundhook blend, weight alpha (``HybridSkyGround``)
``fuzzy_skyhook``   Mamdani fuzzy skyhook, Table 4 (``FuzzySkyhook``)
``pid``             PID on the container acceleration via the inverse damper model
``clipped_optimal`` LQR desired forces, Dyke's on-off clipping (``ClippedOptimal``)
``active_skyhook``  ideal force actuator, -c_sky V per shoe: forces in N, not currents
``policy``          a learned MLP policy from an ``.npz`` (``Policy``; the shipped one by default)
==================  ==========================================================

``NAMES`` lists them all; ``IDEAL_FORCE_NAMES`` the ones that drive an ideal
force actuator (``Controller.actuator == "ideal_force"``) instead of MR dampers.
"""

from .active_skyhook import ActiveSkyhook
from .base import CURRENT_MAX, CURRENT_MIN, N_SHOES, Controller, Observation
from .clipped_optimal import ClippedOptimal
from .fuzzy_skyhook import FuzzySkyhook
from .groundhook import Groundhook
from .hybrid import HybridSkyGround
from .passive import ConstantCurrent, NoDamper
from .pid import PIDSemiActive
from .policy import Policy
from .registry import IDEAL_FORCE_NAMES, NAMES, check_names, make, tuning_space
from .skyhook import Skyhook

__all__ = ["CURRENT_MAX", "CURRENT_MIN", "IDEAL_FORCE_NAMES", "NAMES", "N_SHOES", "ActiveSkyhook",
           "ClippedOptimal", "ConstantCurrent", "Controller", "FuzzySkyhook", "Groundhook", "HybridSkyGround",
           "NoDamper", "Observation", "PIDSemiActive", "Policy", "Skyhook", "check_names", "make", "tuning_space"]
