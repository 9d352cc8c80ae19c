"""flutter-casadi: continuation and bifurcation analysis of dynamical systems, whirl flutter first, on CasADi.

The public API is the names below (``docs/api.md`` has each one's contract); they load on first
use, so that ``import flutter_casadi`` (and the command line's ``--help``) costs nothing. The
package reads one way, each layer using only those before it:

    model        Model, second_order, the restoring laws, the built-in models, load_model,
                 piecewise-smooth models (regions and switching surfaces: a true deadband)
    core         the residual-problem protocol, the one continuation engine (and the part every
                 two-parameter curve shares), Newton and sparse LU, Branch and its StopReason,
                 compiled evaluation, code generation, interrupts
    linear       modes, sweeps (root loci) and stability maps of an equilibrium
    simulation   time simulation, Poincare sections, Lyapunov exponents, monodromy matrices;
                 event-driven simulation of piecewise models, saltation matrices
    equilibria   equilibria, their LP/BP/HB defining systems, normal forms, switching, two-parameter
                 curves; closed-form equilibria of piecewise-affine models, boundary equilibria
    periodic     collocation (scheme, mesh, numeric assembly, Floquet), LPC/PD/NS/BPC systems,
                 families of cycles, switching, curves of cycles, long-period (homoclinic) orbits,
                 segmented (hybrid) orbits of piecewise models with their grazings
    plot         figures in the paper's conventions
    studies      problem files (schema, reading, running), parameter grids, results on disk, reports
    cli          the ``flutter-track`` command line
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_EXPORTS = {
    # models
    "Model": "model.ode",
    "ModelError": "errors",
    "second_order": "model.ode",
    "load_model": "model.library",
    "PiecewiseModel": "model.piecewise",
    # the engine and what it returns
    "ContinuationProblem": "core.problem",
    "Event": "core.problem",
    "Settings": "core.continuation",
    "Mark": "core.continuation",
    "continue_branch": "core.continuation",
    "CurvePlane": "core.curves",
    "Branch": "core.branch",
    "Point": "core.branch",
    "SpecialPoint": "core.branch",
    "Stop": "core.branch",
    "StopReason": "core.branch",
    "write_library": "core.codegen",
    # equilibria
    "EquilibriumProblem": "equilibria.problem",
    "find_equilibrium": "equilibria.problem",
    "equilibrium_branches": "equilibria.diagram",
    "bifurcation_curve": "equilibria.curves",
    "piecewise_equilibria": "equilibria.piecewise_affine",
    "boundary_equilibria": "equilibria.piecewise_affine",
    # periodic orbits
    "Mesh": "periodic.collocation.mesh",
    "PeriodicProblem": "periodic.problem",
    "floquet_multipliers": "periodic.collocation.floquet",
    "periodic_branches": "periodic.families",
    "continue_orbits": "periodic.families",
    "switched_families": "periodic.families",
    "cycle_bifurcation_curve": "periodic.curves",
    "homoclinic_curve": "periodic.homoclinic",
    "FixedPeriodProblem": "periodic.homoclinic",
    "SegmentedOrbitProblem": "periodic.segmented",
    "continue_segmented": "periodic.segmented_families",
    "segmented_branches": "periodic.segmented_families",
    # linear analysis, simulation
    "modes": "linear.modes",
    "sweep": "linear.sweep",
    "stability_map": "linear.stability_map",
    "simulate": "simulation.integrate",
    "Section": "simulation.integrate",
    "largest_lyapunov_exponent": "simulation.lyapunov",
    "classify_motion": "simulation.lyapunov",
    "monodromy": "simulation.monodromy",
    "Monodromy": "simulation.monodromy",
    "EventDrivenSimulator": "simulation.piecewise",
    "saltation_monodromy": "simulation.saltation",
    # studies and results
    "load_problem_file": "studies.problem_file",
    "run_problem": "studies.run",
    "replot": "studies.replot",
    "load_study": "studies.grid",
    "unsafe_region": "studies.unsafe",
    "UnsafeRegion": "studies.unsafe",
    "outline": "studies.unsafe_outline",
    "read_results": "studies.io",
    "load_branches": "studies.io",
    # errors
    "FlutterError": "errors",
    "InputError": "errors",
    "ConvergenceError": "errors",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """Load a public name on first use (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'flutter_casadi' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
