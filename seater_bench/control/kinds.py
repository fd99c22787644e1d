"""The controller of a run: the NMPC for kind nmpc, else a baseline or a plugin, built once per
parameters (per thread); and what its record's `controller_impl` names."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping

from ..errors import SeaterBenchError
from ..scenario.controller_kinds import PluginParams
from ..scenario.plugin_loader import check_controller, load_factory
from ..scenario.spec import RunSpec
from .baselines.dwa import dwa_factory
from .baselines.mppi import mppi_factory
from .baselines.pure_pursuit import pure_pursuit_factory
from .factory import get_controller, solver_implementation
from .interface import SeaterController
from .nmpc_policy import NMPC
from .ocp import Structure

BUILT_IN: dict[str, Callable[[Mapping[str, object]], SeaterController]] = {
    "mppi": mppi_factory,
    "dwa": dwa_factory,
    "pure_pursuit": pure_pursuit_factory,
}

_LOCAL = threading.local()


def _build(params: object) -> SeaterController:
    if isinstance(params, PluginParams):
        factory, _ = load_factory(params.factory)
        return check_controller(factory(dict(params.options)), params.factory)  # type: ignore[return-value]
    options = params.model_dump(exclude={"kind"})  # type: ignore[attr-defined]
    return BUILT_IN[params.kind](options)  # type: ignore[attr-defined]


_NMPC = NMPC()  # stateless: the solvers are cached per Structure, the warm start is each run's


def controller_for(spec: RunSpec) -> tuple[SeaterController, float]:
    """The controller of a spec's run and the build time to charge to it: the time spent
    building what this call built in this thread (0 when it was cached)."""
    if spec.controller.kind == "nmpc":
        solver, built_now = get_controller(Structure.of(spec))
        return _NMPC, solver.build_time_s if built_now else 0.0
    params = spec.controller.params
    if params is None:
        raise SeaterBenchError(f"controller.kind {spec.controller.kind}: has no params")
    cache = _LOCAL.__dict__.setdefault("controllers", {})
    build_time = 0.0
    if params not in cache:
        started = time.perf_counter()
        try:
            cache[params] = _build(params)
        except ValueError as exc:
            raise SeaterBenchError(f"controller.params: {exc}") from None
        build_time = time.perf_counter() - started
    return cache[params], build_time


def implementation(controller: object, spec: RunSpec) -> str:
    """What a run's `controller_impl` names (docs/metrics.md#provenance): which code solves."""
    if isinstance(controller, NMPC):
        return solver_implementation(controller.solver_for(spec))
    params = spec.controller.params
    if isinstance(params, PluginParams):
        return f"plugin/{params.factory} {params.version}"
    if spec.controller.kind != "nmpc":
        return f"baseline/{spec.controller.kind}"
    return type(controller).__name__  # a stand-in given to simulate()
