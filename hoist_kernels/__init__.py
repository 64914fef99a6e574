"""The bottom layer of the compiled engine: numba infrastructure shared by the laws, the hardware and the plants.

Nothing here knows a law, a plant or a damper; ``controllers`` and ``hoist_mj``
both build on it, and it imports neither.

* :mod:`hoist_kernels.cache`: the one decorator every kernel is compiled with
  (``kernel_jit``: numba, explicit signature, cached on disk) and the guard
  that drops cached kernels compiled from other sources;
* :mod:`hoist_kernels.indirect`: calling a compiled kernel, or a C function
  such as MuJoCo's ``mj_step``, by address from a compiled loop;
* :mod:`hoist_kernels.parts`: the one signature every part of a compiled run
  shares (law, sensor chain, damper lag, actuator), the observation layout,
  and the descriptions (``LawKernel``, ``StageKernel``, ``ActuatorKernel``)
  a component's ``kernel()`` method returns;
* :mod:`hoist_kernels.chain`: one control tick from the observation to the
  four forces (sensors -> law -> the actuator's check -> damper lag -> forces),
  the same compiled function on every plant.

The rest of the compiled engine lives with what it compiles: each law's kernel
in ``controllers/kernels/``, the damper model, the actuators, the damper lag,
the sensor chain and the two plants' loops in ``hoist_mj/kernels/``; how a
component offers its compiled form is in ``docs/compiled.md``.

The first import checks the on-disk kernel cache against the kernel sources
(:func:`hoist_kernels.cache.check_sources`), before any kernel is loaded.
"""

from hoist_kernels.cache import check_sources

check_sources()
