"""Errors a user can cause or must hear about; the CLI reports them in one line."""


class UserError(Exception):
    """Something the user asked for cannot be done (a missing file, an unknown name)."""


class ControllerError(RuntimeError):
    """A controller returned something the loop cannot apply (NaN, wrong shape, out of range)."""


class SimulationError(RuntimeError):
    """A plant went unstable or failed; the message says where and why."""
