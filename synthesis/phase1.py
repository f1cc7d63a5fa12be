"""Phase 1 of an LMI problem: the largest margin ``t`` with which its strict LMIs hold.

When a synthesis fails, ``max t`` s.t. every strict LMI ``M < 0`` written as ``M <= -t I``
(and ``t <= 1``, to keep it bounded) tells infeasibility (``t < 0``: no solution exists) from a
numerical failure of the solver (``t > 0``). Used by both papers' syntheses
(:mod:`synthesis.seed000`, :mod:`synthesis.seed001_solve`), each with its own LMIs and words.
"""
from __future__ import annotations

import warnings

import cvxpy as cp

__all__ = ["max_margin"]


def max_margin(build, solver: str, options: dict):
    """Solve ``max t`` s.t. ``build(t)`` and ``t <= 1``.

    Parameters
    ----------
    build : callable
        ``build(t)`` -> list of cvxpy constraints with the cvxpy variable ``t`` in place of the
        strictness margin.
    solver : str
    options : dict
        Solver keyword arguments (the tolerances of the synthesis).

    Returns
    -------
    (float or None, str or None)
        ``t`` (None when the solver returned no value) and the cvxpy status (None when the
        solver failed outright).
    """
    t = cp.Variable(name="t")
    prob = cp.Problem(cp.Maximize(t), list(build(t)) + [t <= 1.0])
    try:
        with warnings.catch_warnings():   # an inaccurate status is the caller's to judge
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver=str(solver).upper(), **options)
    except cp.error.SolverError:
        return None, None
    return (None if t.value is None else float(t.value)), prob.status
