"""The integrators behind the solver seam, by name: the one list of them.

Each name is a class of core/ode.py. This module sits beside the core and imports nothing,
so that the command line offers the choices (``--integrator``) without loading the core
(numpy, numba); core/ode.solver_class makes every model's solver from it. A new integrator is
its class in core/ode.py and its line here: two files (test/core/test_new_integrator.py).
"""
INTEGRATORS = {
    "compiled": "CompiledDOP853",   # core/dop853.py, compiled with numba (the default)
    "scipy": "ScipyDOP853",         # scipy.integrate.DOP853 on the Python source (the reference)
}
DEFAULT_INTEGRATOR = "compiled"
