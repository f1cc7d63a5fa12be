"""Linear plants derived symbolically (casadi) from the equations of motion.

Nothing here is typed in as a matrix: the equations of motion are written in casadi ``SX`` and
the state-space matrices are their Jacobians. Parameter values come from the block declarations
(``models/<Block>/model.yaml`` through :mod:`models.declarations`), the same source the FMUs are
generated from; the ``params`` argument only overrides them.

Half car (seed 000, eqs. (5)-(9), (16)-(21)): Lagrange's equations in the generalized coordinates
``(z_s, phi, z_uf, z_ur)`` with ``z_sf = z_s - L_f phi`` and ``z_sr = z_s + L_r phi`` (the sign
convention of the paper's C1/D1 and a1..a5), states measured from static equilibrium (gravity
cancels against the static spring preloads). The Jacobians are then taken in the paper's state

    x = [z_sf - z_uf, z_sr - z_ur, z_uf - q_f, z_ur - q_r, dz_sf, dz_sr, dz_uf, dz_ur]

with ``w = [dq_f, dq_r, F_vf, F_vr]`` and ``u = [F_af, F_ar]`` (newtons).

Quarter car (seed 001, eqs. (31)-(34)): Newton's equations, state
``x = [z_s - z_u, dz_s, z_u - z_r, dz_u]``, ``w = dz_r``, normalized input ``u = F / u_max``
(seed 001 writes ``B = [0, u_max/m_s, 0, -u_max/m_u]^T``).

Decision (statics): the static tyre loads use the lever rule
``G_f = (m_s L_r / (L_f + L_r) + m_uf) g`` and ``G_r = (m_s L_f / (L_f + L_r) + m_ur) g``;
seed 000 eq. (18) prints ``L_f`` in ``G_f`` (and ``L_r`` in ``G_r``), which would put the larger
share of the body weight on the axle farther from the centre of gravity. The HalfCar FMU uses the
same corrected statics.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from models.declarations import DeclarationError, load

__all__ = ["LTIPlant", "PlantError", "half_car", "quarter_car", "static_tyre_loads",
           "LINEAR_PARAMETERS", "plant_record", "PAPER_MEASUREMENTS", "measured_indices"]

#: seed 001 eq. (33): the quarter car outputs its static output feedback measures,
#: y = [x[1], x[2], x[4]] (suspension travel z_s - z_u, body velocity, wheel velocity)
PAPER_MEASUREMENTS = ("x[1]", "x[2]", "x[4]")


def measured_indices(names) -> tuple:
    """``("x[1]", "x[4]")`` -> ``(0, 3)``: zero-based rows of ``x`` for :func:`quarter_car`."""
    return tuple(int(m[2:-1]) - 1 for m in names)


#: the parameters of each block that enter its linear design model (the others -- tyre
#: contact, bump stops -- only change the nonlinear FMU, docs/nonlinear.md)
LINEAR_PARAMETERS = {
    "HalfCar": ("m_s", "I_s", "m_uf", "m_ur", "c_sf", "c_sr", "k_sf", "k_sr", "k_tf", "k_tr",
                "L_f", "L_r", "g"),
    "QuarterCar": ("m_s", "m_u", "k_s", "k_u", "c_s", "z_max", "g"),
}


class PlantError(ValueError):
    """A plant parameter override is unknown or out of its declared range."""


@dataclass(frozen=True)
class LTIPlant:
    """A linear time-invariant plant ``dx = A x + B1 w + B2 u``.

    Attributes
    ----------
    name : str
        ``"HalfCar"`` or ``"QuarterCar"``.
    A, B1, B2 : ndarray
        State, disturbance and control-input matrices. For the quarter car ``B2`` is the
        *normalized* input matrix (input ``u / u_max``) as in seed 001; :attr:`B` is an alias.
    C1, D1 : ndarray
        Controlled output ``z1 = C1 x + D1 u``.
    C2, D2 : ndarray
        Constraint outputs (each row must stay within +-1).
    C3, D3 : ndarray or None
        Half car only: actuator-force constraint output ``z3 = C3 x + D3 u`` (seed 000 eq. (21)).
    C : ndarray or None
        Quarter car only: measurement ``y = C x`` (seed 001 eq. (33)).
    D1w : ndarray
        Feedthrough from ``w`` to ``z1`` (zero for both plants; kept so that a test can check it).
    u_scale : float
        Newtons per unit of the input ``u`` (1 for the half car, ``u_max`` for the quarter car).
    params : dict
        Physical parameters used (declaration defaults merged with overrides).
    limits : dict
        Constraint limits used to build ``C2``/``D2``/``C3``/``D3`` (and ``G_f``, ``G_r``).
    state_names, disturbance_names, input_names, output_names, constraint_names : tuple of str
    measurement_names : tuple of str
        Quarter car only: the block outputs in ``y = C x`` (``x[1]``, ``x[2]``, ``x[4]``).
    """

    name: str
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    D1: np.ndarray
    C2: np.ndarray
    D2: np.ndarray
    C3: np.ndarray | None = None
    D3: np.ndarray | None = None
    C: np.ndarray | None = None
    D1w: np.ndarray | None = None
    u_scale: float = 1.0
    params: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)
    state_names: tuple = ()
    disturbance_names: tuple = ()
    input_names: tuple = ()
    output_names: tuple = ()
    constraint_names: tuple = ()
    measurement_names: tuple = ()

    @property
    def B(self) -> np.ndarray:
        """Seed 001 name for the control-input matrix (alias of :attr:`B2`)."""
        return self.B2

    @property
    def n(self) -> int:
        """Number of states."""
        return self.A.shape[0]


def _merged_params(block: str, params: dict | None) -> dict:
    """Declaration defaults of ``block`` overridden by ``params`` (validated against min/max)."""
    try:
        decl = load(block)
    except DeclarationError as e:
        raise PlantError(str(e)) from None
    byname = {v.name: v for v in decl.variables if v.causality == "parameter"}
    out = {k: float(v.start) for k, v in byname.items()}
    for key, value in (params or {}).items():
        if key not in byname:
            raise PlantError(
                f"{decl.path}: params override '{key}' is not a parameter of {block} "
                f"(known: {', '.join(sorted(byname))})")
        try:
            val = float(value)
        except (TypeError, ValueError):
            raise PlantError(f"{decl.path}: params override '{key}' = {value!r} is not a number") from None
        var = byname[key]
        if not np.isfinite(val):
            raise PlantError(f"{decl.path}: params override '{key}' = {val} is not finite")
        if var.min is not None and (val < var.min or (var.min_exclusive and val == var.min)):
            op = ">" if var.min_exclusive else ">="
            raise PlantError(f"{decl.path}: params override '{key}' = {val} must be {op} {var.min}")
        if var.max is not None and (val > var.max or (var.max_exclusive and val == var.max)):
            op = "<" if var.max_exclusive else "<="
            raise PlantError(f"{decl.path}: params override '{key}' = {val} must be {op} {var.max}")
        out[key] = val
    return out


def _positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise PlantError(f"limit '{name}' = {value!r} is not a number") from None
    if not np.isfinite(v) or v <= 0.0:
        raise PlantError(f"limit '{name}' = {value!r} must be a finite positive number")
    return v


def static_tyre_loads(p: dict) -> tuple:
    """Static tyre loads of the half car by the lever rule.

    Parameters
    ----------
    p : dict
        Half-car parameters (``m_s, m_uf, m_ur, L_f, L_r, g``).

    Returns
    -------
    (G_f, G_r) : tuple of float
        ``G_f = (m_s L_r/(L_f+L_r) + m_uf) g``, ``G_r = (m_s L_f/(L_f+L_r) + m_ur) g`` in newtons
        (seed 000 eq. (18) with its ``L_f``/``L_r`` swap corrected; see module docstring).
    """
    L = p["L_f"] + p["L_r"]
    G_f = (p["m_s"] * p["L_r"] / L + p["m_uf"]) * p["g"]
    G_r = (p["m_s"] * p["L_f"] / L + p["m_ur"]) * p["g"]
    return G_f, G_r


def _dm(expr) -> np.ndarray:
    """Evaluate a constant casadi SX expression to a float ndarray (errors if it is not constant)."""
    f = ca.Function("f", [], [expr])
    return np.array(f()["o0"], dtype=float)


def half_car(params: dict | None = None, z1_max: float = 0.1, z2_max: float = 0.1,
             F_max: float = 1500.0, tyre_load_max: float = 1.0) -> LTIPlant:
    """Seed 000 half car with in-wheel motors, linearized symbolically.

    Parameters
    ----------
    params : dict, optional
        Overrides of the HalfCar declaration parameters (``m_s``, ``I_s``, ``m_uf``, ...).
    z1_max, z2_max : float
        Front/rear suspension travel limits in m (seed 000 sec. 4.1: 0.1 m).
    F_max : float
        Actuator force limit in N (seed 000 sec. 4.1: 1500 N); ``z3max^2 = F_max^2``.
    tyre_load_max : float
        Limit of the relative dynamic tyre load ``k_t (z_u - q) / G`` (seed 000 eq. (19):
        1, the wheel about to lift off); the tyre rows of ``C2`` are divided by it.

    Returns
    -------
    LTIPlant
        ``A`` (8x8), ``B1`` (8x4), ``B2`` (8x2), ``C1`` (2x8), ``D1`` (2x2), ``C2`` (4x8),
        ``D2`` (4x2), ``C3`` (2x8), ``D3`` (2x2) as defined by seed 000 eqs. (9), (16), (19), (21).
    """
    p = _merged_params("HalfCar", params)
    lim = {"z1_max": _positive("z1_max", z1_max), "z2_max": _positive("z2_max", z2_max),
           "F_max": _positive("F_max", F_max), "tyre_load_max": _positive("tyre_load_max", tyre_load_max)}
    G_f, G_r = static_tyre_loads(p)
    lim["G_f"], lim["G_r"] = G_f, G_r
    Gl_f, Gl_r = G_f * lim["tyre_load_max"], G_r * lim["tyre_load_max"]

    m_s, I_s, m_uf, m_ur = p["m_s"], p["I_s"], p["m_uf"], p["m_ur"]
    c_sf, c_sr, k_sf, k_sr = p["c_sf"], p["c_sr"], p["k_sf"], p["k_sr"]
    k_tf, k_tr, L_f, L_r = p["k_tf"], p["k_tr"], p["L_f"], p["L_r"]

    # --- Lagrangian in generalized coordinates qg = (z_s, phi, z_uf, z_ur) -----------------
    qg = ca.SX.sym("qg", 4)
    vg = ca.SX.sym("vg", 4)
    road = ca.SX.sym("road", 2)          # q_f, q_r
    droad = ca.SX.sym("droad", 2)        # dq_f, dq_r
    Fv = ca.SX.sym("Fv", 2)              # F_vf, F_vr  (hub-motor vertical forces on the wheels)
    Fa = ca.SX.sym("Fa", 2)              # F_af, F_ar  (actuators between body and wheel)
    z_s, phi, z_uf, z_ur = qg[0], qg[1], qg[2], qg[3]
    dz_s, dphi, dz_uf, dz_ur = vg[0], vg[1], vg[2], vg[3]
    z_sf = z_s - L_f * phi               # body attachment points (seed 000 Fig. 1, C1/D1 signs)
    z_sr = z_s + L_r * phi
    dz_sf = dz_s - L_f * dphi
    dz_sr = dz_s + L_r * dphi
    T = 0.5 * (m_s * dz_s**2 + I_s * dphi**2 + m_uf * dz_uf**2 + m_ur * dz_ur**2)
    V = 0.5 * (k_sf * (z_sf - z_uf)**2 + k_sr * (z_sr - z_ur)**2
               + k_tf * (z_uf - road[0])**2 + k_tr * (z_ur - road[1])**2)
    R = 0.5 * (c_sf * (dz_sf - dz_uf)**2 + c_sr * (dz_sr - dz_ur)**2)   # Rayleigh dissipation
    # virtual work of the actuator pair (+F_a on the body point, -F_a on the wheel) and the motors
    W = Fa[0] * (z_sf - z_uf) + Fa[1] * (z_sr - z_ur) + Fv[0] * z_uf + Fv[1] * z_ur
    Qgen = ca.gradient(W, qg)
    M = ca.hessian(T, vg)[0]
    # d/dt dT/dv = M a  (T is quadratic in v only);  M a = Q - dV/dq - dR/dv
    rhs = Qgen - ca.gradient(V, qg) - ca.gradient(R, vg)
    acc = ca.solve(M, rhs)
    ddz_s, ddphi = acc[0], acc[1]

    # --- the paper's state x as a function of (qg, vg, road) and back --------------------
    x_of = ca.vertcat(z_sf - z_uf, z_sr - z_ur, z_uf - road[0], z_ur - road[1],
                      dz_sf, dz_sr, dz_uf, dz_ur)
    dx_of = ca.jtimes(x_of, ca.vertcat(qg, vg, road), ca.vertcat(vg, acc, droad))
    xs = ca.SX.sym("x", 8)
    L = L_f + L_r
    zuf_x, zur_x = xs[2] + road[0], xs[3] + road[1]
    zsf_x, zsr_x = xs[0] + zuf_x, xs[1] + zur_x
    qg_x = ca.vertcat((L_r * zsf_x + L_f * zsr_x) / L, (zsr_x - zsf_x) / L, zuf_x, zur_x)
    vg_x = ca.vertcat((L_r * xs[4] + L_f * xs[5]) / L, (xs[5] - xs[4]) / L, xs[6], xs[7])
    sub = lambda e: ca.substitute(e, ca.vertcat(qg, vg), ca.vertcat(qg_x, vg_x))  # noqa: E731
    f = sub(dx_of)
    z1 = sub(ca.vertcat(ddz_s, ddphi))
    w = ca.vertcat(droad, Fv)
    u = Fa
    # constraint outputs, seed 000 eqs. (17)-(21)
    z2 = ca.vertcat(xs[0] / lim["z1_max"], xs[1] / lim["z2_max"],
                    k_tf * xs[2] / Gl_f, k_tr * xs[3] / Gl_r)
    z3 = u

    A = _dm(ca.jacobian(f, xs))
    B1 = _dm(ca.jacobian(f, w))
    B2 = _dm(ca.jacobian(f, u))
    Aroad = _dm(ca.jacobian(f, road))
    C1 = _dm(ca.jacobian(z1, xs))
    D1 = _dm(ca.jacobian(z1, u))
    D1w = _dm(ca.jacobian(z1, w))
    C1road = _dm(ca.jacobian(z1, road))
    C2 = _dm(ca.jacobian(z2, xs))
    D2 = _dm(ca.jacobian(z2, u))
    C3 = _dm(ca.jacobian(z3, xs))
    D3 = _dm(ca.jacobian(z3, u))
    xback = ca.Function("xback", [xs, road], [sub(x_of)])
    probe = np.arange(1.0, 9.0)
    if (np.max(np.abs(np.array(xback(probe, [0.3, -0.7])).ravel() - probe)) > 1e-12
            or np.max(np.abs(Aroad)) > 1e-12 or np.max(np.abs(C1road)) > 1e-12):
        raise RuntimeError("half_car: the state x does not capture the dynamics (internal error)")
    return LTIPlant(
        name="HalfCar", A=A, B1=B1, B2=B2, C1=C1, D1=D1, C2=C2, D2=D2, C3=C3, D3=D3, D1w=D1w,
        u_scale=1.0, params=p, limits=lim,
        state_names=("z_sf-z_uf", "z_sr-z_ur", "z_uf-q_f", "z_ur-q_r",
                     "dz_sf", "dz_sr", "dz_uf", "dz_ur"),
        disturbance_names=("dq_front", "dq_rear", "F_motor_front", "F_motor_rear"),
        input_names=("F_act_front", "F_act_rear"),
        output_names=("z_s_ddot", "phi_ddot"),
        constraint_names=("travel_front/z1_max", "travel_rear/z2_max",
                          "tyre_load_front", "tyre_load_rear"))


def quarter_car(params: dict | None = None, u_max: float = 1500.0, tyre_load_max: float = 1.0,
                measured=measured_indices(PAPER_MEASUREMENTS)) -> LTIPlant:
    """Seed 001 quarter car, eq. (31), linear model with normalized input ``u = F/u_max``.

    Parameters
    ----------
    params : dict, optional
        Overrides of the QuarterCar declaration parameters (``m_s, m_u, k_s, k_u, c_s, z_max, g``).
    u_max : float
        Actuator force limit in N (seed 001 sec. 3: 1500 N) used to normalize the input.
    tyre_load_max : float
        Limit of the tyre load ratio ``k_u (z_u - z_r) / ((m_s + m_u) g)`` (seed 001 eq. (34):
        1); the tyre row of ``C2`` is divided by it.
    measured : sequence of int
        0-based indices of the states measured by a static output feedback (seed 001
        eq. (33): ``y = [z_s - z_u, dz_s, dz_u]`` = states 0, 1, 3).

    Returns
    -------
    LTIPlant
        ``A`` (4x4), ``B2 = B`` (4x1, normalized), ``B1`` (4x1), ``C`` (len(measured) x 4), ``C1`` (1x4),
        ``D1`` (1x1), ``C2`` (3x4), ``D2`` (3x1) as seed 001 sec. 3 defines them; ``u_scale = u_max``.
    """
    p = _merged_params("QuarterCar", params)
    lim = {"u_max": _positive("u_max", u_max), "z_max": p["z_max"],
           "G": (p["m_s"] + p["m_u"]) * p["g"], "tyre_load_max": _positive("tyre_load_max", tyre_load_max)}
    meas = tuple(int(i) for i in measured)
    if not meas or len(set(meas)) != len(meas) or not all(0 <= i < 4 for i in meas) or len(meas) > 3:
        raise PlantError(f"measured = {list(measured)!r}: expected 1 to 3 distinct state indices 0..3")
    m_s, m_u, k_s, k_u, c_s = p["m_s"], p["m_u"], p["k_s"], p["k_u"], p["c_s"]

    xs = ca.SX.sym("x", 4)               # [z_s - z_u, dz_s, z_u - z_r, dz_u]
    w = ca.SX.sym("w", 1)                # dz_r
    un = ca.SX.sym("u", 1)               # normalized actuator force
    F = lim["u_max"] * un
    defl, dz_s, tyre, dz_u = xs[0], xs[1], xs[2], xs[3]
    ddz_s = (F - c_s * (dz_s - dz_u) - k_s * defl) / m_s                  # seed 001 eq. (31a)
    ddz_u = (-F - k_u * tyre + c_s * (dz_s - dz_u) + k_s * defl) / m_u    # seed 001 eq. (31b)
    f = ca.vertcat(dz_s - dz_u, ddz_s, dz_u - w[0], ddz_u)
    y = ca.vertcat(*[xs[i] for i in meas])                 # seed 001 eq. (33): states 0, 1, 3
    z1 = ddz_s
    z2 = ca.vertcat(defl / lim["z_max"], k_u * tyre / (lim["G"] * lim["tyre_load_max"]),
                    un)                                                    # seed 001 eq. (34)
    return LTIPlant(
        name="QuarterCar",
        A=_dm(ca.jacobian(f, xs)), B1=_dm(ca.jacobian(f, w)), B2=_dm(ca.jacobian(f, un)),
        C1=_dm(ca.jacobian(z1, xs)), D1=_dm(ca.jacobian(z1, un)), D1w=_dm(ca.jacobian(z1, w)),
        C2=_dm(ca.jacobian(z2, xs)), D2=_dm(ca.jacobian(z2, un)), C=_dm(ca.jacobian(y, xs)),
        u_scale=lim["u_max"], params=p, limits=lim,
        state_names=("z_s-z_u", "dz_s", "z_u-z_r", "dz_u"),
        disturbance_names=("dz_r",), input_names=("u/u_max",), output_names=("body_acc",),
        constraint_names=("travel_ratio", "tyre_load_ratio", "u/u_max"),
        measurement_names=tuple(f"x[{i + 1}]" for i in meas))


def plant_record(plant: LTIPlant) -> dict:
    """What a gains file records about the plant a design was computed for.

    Parameters
    ----------
    plant : LTIPlant

    Returns
    -------
    dict
        ``model`` (the block, e.g. ``"HalfCar"``), ``parameters`` (every parameter of
        :data:`LINEAR_PARAMETERS`, SI, in the block's declared units), ``units``, ``source``
        (the declaration the defaults came from) and, for a static output feedback plant,
        ``measurements`` (the block's outputs in ``y``).
    """
    names = LINEAR_PARAMETERS[plant.name]
    decl = load(plant.name).by_name()
    out = {"model": plant.name,
           "parameters": {k: float(plant.params[k]) for k in names},
           "units": {k: decl[k].unit for k in names},
           "source": f"models/{plant.name}/model.yaml"}
    if plant.measurement_names:
        out["measurements"] = list(plant.measurement_names)
    return out
