"""H-infinity LMI synthesis of active-suspension controllers (seed 000 and seed 001).

Flow: a design spec (:mod:`synthesis.spec`, ``synthesis/designs/*.yaml``; docs/design-specs.md)
-> declarations + the spec's values -> :mod:`synthesis.plant` (casadi, symbolic) -> LMI problem
of the spec's method (:mod:`synthesis.methods`; cvxpy/Clarabel, ``synthesis.seed000`` /
``synthesis.seed001``) -> :mod:`synthesis.certificate` (independent checks) ->
:mod:`synthesis.gains` (``gains/<design>.json`` with the plant it was designed for, and
``fmus/Controller_<design>.fmu``). Run ``python -m synthesis --help``.
"""
