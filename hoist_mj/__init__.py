"""hoist-mj: open virtual prototype for semi-active vibration control of mine hoisting containers."""

__version__ = "0.1.0"
