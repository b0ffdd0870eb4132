"""The paper's force balance (Antonyuk et al. 2009, Eq 1-11); the synthetic high-speed camera
that renders it as recordings lives apart in :mod:`simulate.camera`.

SI units throughout; only :mod:`simulate.camera` knows about pixels. The names a notebook
needs are importable from here, each loading its module on first use (scikit-image's lazy
loader)::

    import simulate as sim
    p = sim.ImpactParams.paper_default().replace(layer_thickness_m=200e-6)
    r = sim.simulate_impact(p)                    # r.e_n, r.stuck, r.trajectory, r.energy
    h_st = sim.sticking_thickness(p)              # m
    table = sim.sweep.sweep(p, {"layer_thickness_m": [0, 100e-6, 200e-6]})

(``simulate.sweep`` is the module: a function of the same name at the top would be replaced by
the module as soon as anything imports it.)

See docs/api.md and docs/simulator.md.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submodules=["camera", "models", "sweep"],
    submod_attrs={
        "params": ["FORCE_NAMES", "Contact", "Granule", "ImpactParams", "Layer", "Liquid", "Numerics", "Rupture"],
        "integrate": ["simulate_impact"],
        "results": ["SimulationResult"],
        "sweep": ["sticking_curve", "sticking_thickness"],
        "param_file": ["load_params_file", "params_document"],
        "models": ["MODELS", "RestitutionModel", "get_model"],
        "errors": ["ParamFileError", "SimulationError"],
    },
)
__all__ += ["NATIVE"]

try:  # the simulator's compiled step loop (setup.py builds it where a C compiler is found)
    from simulate import _dopri
except ImportError:
    _dopri = None

#: Whether the simulator runs its compiled step loop and accelerations (simulate/_dopri.c).
#: False where the extension was not built (no C compiler at install): simulate/stepper.py and
#: simulate/fused_rhs.py then run their Python reference code, the same results bit for bit,
#: about 2x slower per impact at rtol 1e-4 and 3-3.5x at 1e-9.
NATIVE: bool = _dopri is not None
