"""The laws' compiled kernels, one module per law, and how a law joins the compiled engine.

A law runs compiled when its :class:`controllers.Controller` has a method
``kernel()`` returning a :class:`LawKernel`; else the loop calls the Python
object every tick.  Joining takes one module here plus that method (and the
law's one line in ``controllers/registry.py``, as for any law)::

    # controllers/kernels/my_law.py
    from controllers.kernels import OBS_V, OBS_VR, law_kernel

    @law_kernel
    def my_law(obs, params, state, command):
        for i in range(4):
            command[i] = params[0] if obs[OBS_V + i] * obs[OBS_VR + i] > 0.0 else 0.0
        return 0

    # in the Controller subclass
    def kernel(self):
        if not self.kernel_matches(MyLaw):  # a subclass that overrides __call__ stays in Python
            return None
        from controllers.kernels.my_law import my_law
        return LawKernel(my_law, params=np.array([self.i_on]), state=np.zeros(0))

The signature, ``law(obs, params, state, command) -> int64`` (all float64 1-D
contiguous arrays), the observation layout (``OBS_*``) and the description
(:class:`LawKernel`) belong to the bottom layer, :mod:`hoist_kernels.parts`,
and are re-exported here:

* ``obs`` (read only): the observation, as :class:`controllers.Observation`;
* ``params`` (read only): the law's constants, as the controller object holds
  them when the run starts (gains, sets, rule table, ...);
* ``state``: the law's memory between ticks (integrator, previous sample),
  given at its reset value; the law updates it in place (and may use it as
  scratch space);
* ``command``: the law writes its four outputs (currents in A for an MR damper);
* returns 0.  The engine, not the law, checks the command (finite, within the
  actuator's range) and stops the run with the same message as the Python path.

``LawKernel.reads_acc`` says whether the law uses ``obs[OBS_ACC]``: on the
MuJoCo prototype that value costs one extra acceleration stage per tick, so
laws that do not read it leave it ``False``; the value is then NaN.

The same compiled law runs on every plant and in the batch analytic runs
(:mod:`hoist_mj.sim.batch_analytic`).  Every law kernel is held to its Python
``__call__`` by the tests (``tests/kernels/test_kernels.py``); the Python object stays
the reference.  ``docs/compiled.md`` shows the whole compiled engine.
"""

from hoist_kernels.parts import (
    KERNEL_SIGNATURE,
    OBS_ACC,
    OBS_DEFLECTION,
    OBS_DEFLECTION_RATE,
    OBS_SIZE,
    OBS_T,
    OBS_V,
    OBS_VR,
    LawKernel,
    call_kernel,
    law_kernel,
    observation_array,
)

#: The law signature (every part of a compiled run shares it).
LAW_SIGNATURE = KERNEL_SIGNATURE
#: ``call_law(address, obs, params, state, command)`` for compiled loops.
call_law = call_kernel

__all__ = ["LAW_SIGNATURE", "OBS_ACC", "OBS_DEFLECTION", "OBS_DEFLECTION_RATE", "OBS_SIZE", "OBS_T", "OBS_V",
           "OBS_VR", "LawKernel", "call_law", "law_kernel", "observation_array"]
