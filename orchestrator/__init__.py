"""Co-simulation orchestrator: YAML scenarios wiring FMI 2.0 and FMI 3.0 Co-Simulation FMUs through fmpy.

Flow: :func:`orchestrator.scenario.load` (immutable Scenario) -> :func:`orchestrator.plan.resolve`
(names become value references, order from ``<ModelStructure>``) -> :func:`orchestrator.master.run`
(preallocated buffers; FMI-version dispatch in :mod:`orchestrator.fmiapi`) ->
:mod:`orchestrator.results` (CSV, metrics.json, PNG, summary).
The orchestrator knows FMUs only through fmpy and their model descriptions, and controllers only
through gains files or FMUs.
"""
__all__ = ["scenario", "plan", "master", "results", "sweep", "cli"]
