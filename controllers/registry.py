"""Controllers by name: ``make(name, config=None, **kwargs)``."""

from __future__ import annotations

from hoist_mj.errors import ParameterError

from .active_skyhook import ActiveSkyhook
from .base import CURRENT_MAX, CURRENT_MIN, Controller
from .clipped_optimal import ClippedOptimal
from .fuzzy_skyhook import FuzzySkyhook
from .groundhook import Groundhook
from .hybrid import HybridSkyGround
from .passive import ConstantCurrent, NoDamper
from .pid import PIDSemiActive
from .policy import Policy
from .skyhook import Skyhook

# Each factory takes (config, **kwargs); stateless laws ignore the config.
_FACTORIES = {
    "none": lambda config, **kw: NoDamper(**kw),
    "passive_off": lambda config, **kw: ConstantCurrent(CURRENT_MIN, name="passive_off", **kw),
    "passive_on": lambda config, **kw: ConstantCurrent(CURRENT_MAX, name="passive_on", **kw),
    "skyhook": lambda config, **kw: Skyhook(**kw),
    "groundhook": lambda config, **kw: Groundhook(**kw),
    "hybrid": lambda config, **kw: HybridSkyGround(config=config, **kw),
    "fuzzy_skyhook": lambda config, **kw: FuzzySkyhook(config=config, **kw),
    "pid": lambda config, **kw: PIDSemiActive(config=config, **kw),
    "clipped_optimal": lambda config, **kw: ClippedOptimal(config=config, **kw),
    # A learned MLP policy (controllers.policy): the shipped file for the config's hardware, or file=PATH.
    "policy": lambda config, **kw: Policy(config=config, **kw),
    # Ideal force actuators (Controller.actuator == "ideal_force"): the command is forces in N.
    "active_skyhook": lambda config, **kw: ActiveSkyhook(config=config, **kw),
}

#: Registry names, in the order the comparison table lists them.
NAMES = tuple(_FACTORIES)
#: The laws that drive an ideal force actuator (``Controller.actuator == "ideal_force"``), not MR dampers:
#: references of what no damper law can beat.
IDEAL_FORCE_NAMES = ("active_skyhook",)


#: Free parameters of each law for tuning (the benchmark): {parameter: (low, high, "log" | "linear")}, SI units.
#: The starting point is the law's default (its constructor's value); a law not listed has nothing to tune.
#: Ranges span about a decade either side of the defaults, inside what the law accepts.
_TUNING = {
    "hybrid": {"alpha": (0.0, 1.0, "linear"), "gain": (2.0e3, 2.0e5, "log")},  # -, N*s/m
    "fuzzy_skyhook": {"v_gain": (0.25, 8.0, "log"), "vr_gain": (0.25, 8.0, "log"),  # input gains, -
                      "out_gain": (0.5, 2.0, "linear")},  # output gain, -
    "pid": {"kp": (0.0, 2.0e4, "linear"), "ki": (0.0, 1.0e5, "linear"),  # N/(m/s^2), N/(m/s)
            "kd": (0.0, 200.0, "linear")},  # N/(m/s^3)
    "clipped_optimal": {"acc_scale": (0.01, 1.0, "log")},  # m/s^2: Bryson's scale of the acceleration cost
    "active_skyhook": {"c_sky": (2.0e3, 2.0e5, "log")},  # N*s/m per shoe
}


def tuning_space(name: str, config=None) -> dict[str, tuple[float, float, str, float]]:
    """``{parameter: (low, high, scale, default)}`` of law ``name`` (empty: nothing to tune).

    The default is the value the law is built with by :func:`make` (``config``
    as there), clipped into the range so a tuner can start from it.
    """
    check_names([name])
    space = _TUNING.get(name, {})
    if not space:
        return {}
    law = make(name, config)
    return {p: (lo, hi, scale, min(max(float(getattr(law, p)), lo), hi)) for p, (lo, hi, scale) in space.items()}


def check_names(names) -> list[str]:
    """``names`` as a list if every one is a registry name, each once, else ``ParameterError`` naming the
    first unknown (or the repeated ones)."""
    names = list(names)
    for n in names:
        if n not in _FACTORIES:
            raise ParameterError(f"unknown controller {n!r}: allowed {', '.join(NAMES)}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:  # one line, one column per name: a repeat would silently collapse or duplicate them
        raise ParameterError(f"controller(s) {', '.join(map(repr, twice))} named more than once: allowed each once")
    return names


def make(name: str, config=None, **kwargs) -> Controller:
    """A new controller by registry name.

    Parameters
    ----------
    name : one of :data:`NAMES`.
    config : hoist_mj.model.params.Config, optional
        Passed to controllers that need plant parameters or the control period
        (``pid``, ``hybrid``, ``clipped_optimal``, ``active_skyhook``).
    **kwargs : constructor arguments of that controller (e.g. ``vr_gain=4.0`` for
        ``fuzzy_skyhook``, ``kp=4200.0`` for ``pid``).

    Raises :class:`hoist_mj.errors.ParameterError` (a ``ValueError``) for an
    unknown name, listing the allowed ones, and for an unknown or invalid argument.
    """
    try:
        factory = _FACTORIES[name]
    except (KeyError, TypeError):
        raise ParameterError(f"unknown controller {name!r}: allowed {', '.join(NAMES)}") from None
    try:
        return factory(config, **kwargs)
    except TypeError as exc:
        raise ParameterError(f"controller {name!r}: bad arguments {sorted(kwargs)}: {exc}") from None
