"""Compiled (numba) kernels of the hardware and the plants, on the bottom layer :mod:`hoist_kernels`.

* :mod:`~hoist_mj.kernels.mr_damper`: the tanh damper model and its inverse (scalar kernels the laws call too);
* :mod:`~hoist_mj.kernels.actuation`: the actuators' check and force parts (MR dampers, none, ideal force);
* :mod:`~hoist_mj.kernels.damper_lag`, :mod:`~hoist_mj.kernels.sensors`: the realistic hardware, as stages;
* :mod:`~hoist_mj.kernels.analytic_loop`, :mod:`~hoist_mj.kernels.prototype_loop`: each plant's closed loop.

Imported only by the compiled engine (``hoist_mj.sim.loop.run(engine="auto")``)
and the batch analytic runs, so the Python path never pays numba's import.
Importing :mod:`hoist_kernels` first checks the on-disk kernel cache against
the kernel sources.
"""

import hoist_kernels  # noqa: F401  (the cache guard runs before any kernel here is loaded)
