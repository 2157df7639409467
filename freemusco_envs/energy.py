"""Metabolic energy of MuJoCo muscles, in pure numpy.

Everything here works on arrays shaped ``(..., n_muscles)`` (any leading shape, e.g. the
``(n_substeps, n_muscles)`` stack of substep samples the env collects per control step).
The module never imports ``mujoco`` or ``torch``; :meth:`MuscleEnergyModel.from_mujoco` reads a
compiled model object duck-typed.

Units: metres, seconds, newtons, kilograms, watts.  Normalised fibre length ``l̃`` is in units of
the optimal fibre length ``L0``; normalised velocity ``ṽ`` in ``L0/s``.

MuJoCo muscle conventions (mirrored from ``engine_util_misc.c``: ``mju_muscleGainLength``,
``mju_muscleGain``, ``mju_muscleBias``)
----------------------------------------------------------------------------------------------
``gainprm = (range0, range1, force, scale, lmin, lmax, vmax, fpmax, fvmax)``.

* ``L0 = (lengthrange1 - lengthrange0) / (range1 - range0)``: the actuator length range is mapped
  onto the normalised operating range ``[range0, range1]`` (default ``[0.75, 1.05]``).
* ``l̃ = range0 + (actuator_length - lengthrange0) / L0``.
* MuJoCo's velocity normalisation is ``V = actuator_velocity / (L0 * vmax)``; here it is split
  into ``ṽ = actuator_velocity / L0`` (:func:`normalized_fiber_state`) and the division by
  ``vmax`` (in ``L0/s``) inside :func:`force_velocity`.
* ``mju_muscleGain`` returns ``-force * FL(l̃) * FV(V)``: a *negative* gain per unit activation,
  because MuJoCo's actuator force is negative when a muscle pulls (tension).  The actuator force
  is ``gain * act + bias``, with ``bias = mju_muscleBias`` (passive, also <= 0).
  In this module forces are *tensions*, positive when pulling:
  :func:`active_fiber_force` ``= -gain * act >= 0`` and :func:`passive_fiber_force`
  ``= -bias >= 0``.
* ``actuator_velocity < 0`` means shortening.  MuJoCo's tendons are rigid, so the fibre velocity
  in m/s is the actuator velocity.
* With a transmission gear ``g`` the actuator length, velocity and force are in actuator units
  (tendon length × g, tension / g); all quantities below (F·v, m ∝ F·L0, l̃) are invariant to
  that scaling, so no gear correction is needed.

Metabolic model
---------------
Bhargava, Pandy & Anderson (2004), "A phenomenological model for estimating metabolic energy
consumption in muscle contraction", J Biomech 37:81-88, building on Anderson & Pandy (2001),
"Dynamic optimization of human walking", J Biomech Eng 123:381-390.  Per muscle (W):

* muscle mass ``m = ρ · F_max · L0 / σ`` with ``ρ = 1059.7 kg/m³`` and specific tension
  ``σ = 0.25e6 N/m²`` (kg).
* recruitment, slow-twitch fraction ``r`` (default 0.5): slow ``r·sin(π x/2)``, fast
  ``(1 - r)·(1 - cos(π x/2))``, with x clipped to [0, 1].
* activation heat ``Ȧ = m·[40·r·sin(πu/2) + 133·(1-r)·(1 - cos(πu/2))]`` with excitation
  ``u = ctrl``; constants 40 and 133 W/kg.
* maintenance heat ``Ṁ = m·g(l̃)·[74·r·sin(πa/2) + 111·(1-r)·(1 - cos(πa/2))]`` with activation
  ``a = act``; constants 74 and 111 W/kg.  (OpenSim's ``Bhargava2004MuscleMetabolicsProbe``
  drives this term with the excitation; this project uses activation, which tracks the attached
  cross-bridges.  Passing the excitation as ``activation`` reproduces OpenSim.)
* ``g(l̃)`` is the default curve of OpenSim's ``Bhargava2004MuscleMetabolicsProbe``
  (``normalized_fiber_length_dependence_on_maintenance_rate``): a piecewise linear function
  through (0, 0.5), (0.5, 0.5), (1.0, 1.0), (1.5, 0.0), (2.0, 0.0), extrapolated with its end
  slopes (both zero).  So ``g = 0.5`` for ``l̃ <= 0.5``, rising linearly to 1 at ``l̃ = 1``,
  falling linearly to 0 at ``l̃ = 1.5``, and 0 beyond.
* shortening heat ``Ṡ = 0.25 · F · v_s`` with ``v_s = max(-v, 0)`` (m/s, shortening positive) and
  ``F`` the *active* fibre force (N; OpenSim's probe uses the total fibre force here, active plus
  passive; this project counts active force only).  Optional lengthening heat ``-c_len · F · v_l`` with
  ``v_l = max(v, 0)``; ``c_len = 0`` by default, Bhargava's force-dependent variant uses 0.157
  (a negative heat rate: energy absorbed during eccentric work).
* mechanical work rate ``Ẇ = F · v_s``: positive (concentric) work only by default; negative work
  returns no energy.  ``count_negative_work=True`` uses ``Ẇ = -F · v`` instead.
* each muscle's total ``Ȧ + Ṁ + Ṡ + Ẇ`` is clamped at >= 0 W (OpenSim instead floors the heat at
  1 W/kg of muscle; we use the simpler non-negativity clamp).
* whole body (W/kg): ``Σ_muscles total / body_mass + basal_rate`` with ``basal_rate = 1.2 W/kg``
  (OpenSim's default basal coefficient, Umberger et al. 2003).
* ``F`` from MuJoCo state is ``max(act, 0) · fmax · FL · FV``: an activation undershoot below 0
  (explicit integration) counts as 0; ``act`` above 1 is kept for the force, as MuJoCo applies it,
  but clipped to 1 in the recruitment terms.

Sources checked: MuJoCo ``src/engine/engine_util_misc.c`` (muscle curves, verified numerically
against ``mujoco.mju_muscleGain`` / ``mju_muscleBias`` in the tests); opensim-core
``OpenSim/Simulation/Model/Bhargava2004MuscleMetabolicsProbe.cpp`` (constants 40/133/74/111, the
default maintenance curve, 0.25 and 0.157 shortening/lengthening coefficients, work rate from
active force on shortening only, basal 1.2) and ``PiecewiseLinearFunction::calcValue`` (end-slope
extrapolation).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "DENSITY",
    "SPECIFIC_TENSION",
    "BASAL_RATE",
    "muscle_mass",
    "normalized_fiber_state",
    "active_force_length",
    "force_velocity",
    "active_fiber_force",
    "passive_fiber_force",
    "maintenance_length_dependence",
    "energy_terms",
    "metabolic_rate",
    "cost_of_transport",
    "measured_cost_of_transport",
    "MuscleEnergyModel",
]

DENSITY = 1059.7  # kg/m^3, muscle tissue density
SPECIFIC_TENSION = 0.25e6  # N/m^2 (0.25 MPa)
BASAL_RATE = 1.2  # W/kg of body mass

# Bhargava et al. (2004) heat-rate constants, W per kg of muscle.
ACTIVATION_SLOW, ACTIVATION_FAST = 40.0, 133.0
MAINTENANCE_SLOW, MAINTENANCE_FAST = 74.0, 111.0
SHORTENING_COEF = 0.25  # dimensionless, Ṡ = 0.25·F·v_s
BHARGAVA_LENGTHENING_COEF = 0.157  # dimensionless, optional eccentric term

# Default maintenance-heat length dependence (OpenSim Bhargava2004MuscleMetabolicsProbe);
# np.interp holds the end values beyond the outer knots, which equals OpenSim's end-slope
# extrapolation because both end segments are flat.
_G_X = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
_G_Y = np.array([0.5, 0.5, 1.0, 0.0, 0.0])
_G_X_MINUS_1 = _G_X - 1.0  # same curve as a function of l̃ - 1

_MJMINVAL = 1e-15  # MuJoCo's mjMINVAL (double precision)
_MJ_GAIN_MUSCLE = 2  # mjtGain.mjGAIN_MUSCLE
_HALF_PI = 0.5 * np.pi
_QUARTER_PI = 0.25 * np.pi


# ----------------------------------------------------------------------------- muscle geometry


def muscle_mass(max_force, optimal_fiber_length, density=DENSITY, specific_tension=SPECIFIC_TENSION):
    """Muscle mass ``m = density · max_force · optimal_fiber_length / specific_tension`` (kg).

    ``max_force`` in N, ``optimal_fiber_length`` in m, ``density`` in kg/m³, ``specific_tension``
    in N/m² (the PCSA is ``max_force / specific_tension``).
    """
    return (
        density
        * np.asarray(max_force, dtype=float)
        * np.asarray(optimal_fiber_length, dtype=float)
        / specific_tension
    )


def _pair(x):
    x = np.asarray(x, dtype=float)
    return x[..., 0], x[..., 1]


def normalized_fiber_state(actuator_length, actuator_velocity, lengthrange, range_=(0.75, 1.05)):
    """MuJoCo's normalised fibre state.

    ``lengthrange``: ``(..., 2)`` actuator length range (m); ``range_``: ``(2,)`` or ``(..., 2)``
    normalised operating range (``gainprm[0:2]``).

    Returns ``(l̃, L0, ṽ)``: normalised length, optimal length ``L0`` in m, and normalised
    velocity ``ṽ = actuator_velocity / L0`` in ``L0/s`` (negative when shortening).
    """
    lr0, lr1 = _pair(lengthrange)
    r0, r1 = _pair(range_)
    L0 = (lr1 - lr0) / np.maximum(_MJMINVAL, r1 - r0)
    L0c = np.maximum(_MJMINVAL, L0)
    lnorm = r0 + (np.asarray(actuator_length, dtype=float) - lr0) / L0c
    vnorm = np.asarray(actuator_velocity, dtype=float) / L0c
    return lnorm, L0, vnorm


# ------------------------------------------------------------------------------- muscle curves


def active_force_length(lnorm, lmin=0.5, lmax=1.6):
    """MuJoCo's active force-length curve ``mju_muscleGainLength`` (dimensionless, in [0, 1]).

    Four half-quadratics joined at ``a = (lmin + 1)/2``, 1 and ``b = (1 + lmax)/2``, maximum 1 at
    ``l̃ = 1``, zero outside ``[lmin, lmax]``.
    """
    L = np.asarray(lnorm, dtype=float)
    lmin = np.asarray(lmin, dtype=float)
    lmax = np.asarray(lmax, dtype=float)
    a = 0.5 * (lmin + 1.0)
    b = 0.5 * (1.0 + lmax)
    x1 = (L - lmin) / np.maximum(_MJMINVAL, a - lmin)
    x2 = (1.0 - L) / np.maximum(_MJMINVAL, 1.0 - a)
    x3 = (L - 1.0) / np.maximum(_MJMINVAL, b - 1.0)
    x4 = (lmax - L) / np.maximum(_MJMINVAL, lmax - b)
    out = np.where(
        L <= a,
        0.5 * x1 * x1,
        np.where(L <= 1.0, 1.0 - 0.5 * x2 * x2, np.where(L <= b, 1.0 - 0.5 * x3 * x3, 0.5 * x4 * x4)),
    )
    return np.where((lmin <= L) & (L <= lmax), out, 0.0)


def force_velocity(vnorm, vmax=1.5, fvmax=1.2):
    """MuJoCo's force-velocity curve (the FV part of ``mju_muscleGain``), dimensionless.

    ``vnorm`` in ``L0/s`` (negative = shortening); ``vmax`` is the maximal shortening velocity in
    ``L0/s``; ``fvmax`` the eccentric plateau.  With ``V = vnorm / vmax`` and ``y = fvmax - 1``:
    ``V <= -1``: 0; ``-1 < V <= 0``: ``(V + 1)²``; ``0 < V <= y``: ``fvmax - (y - V)²/y``;
    ``V > y``: ``fvmax``.
    """
    vmax = np.asarray(vmax, dtype=float)
    fvmax = np.asarray(fvmax, dtype=float)
    V = np.asarray(vnorm, dtype=float) / np.maximum(_MJMINVAL, vmax)
    y = fvmax - 1.0
    e = y - V
    return np.where(
        V <= -1.0,
        0.0,
        np.where(V <= 0.0, (V + 1.0) ** 2, np.where(V <= y, fvmax - e * e / np.maximum(_MJMINVAL, y), fvmax)),
    )


def active_fiber_force(act, lnorm, vnorm, fmax, lmin=0.5, lmax=1.6, vmax=1.5, fvmax=1.2):
    """Active fibre tension ``max(act, 0) · fmax · FL(l̃) · FV(ṽ)`` in N (>= 0).

    Equals ``-mju_muscleGain(len, vel, lengthrange, acc0, gainprm) · act`` for ``act >= 0``
    (MuJoCo's gain is negative: actuator force < 0 is tension).  ``act`` is not clipped above 1
    (MuJoCo does not clamp it unless ``actlimited``); an undershoot below 0 counts as 0.
    """
    fl = active_force_length(lnorm, lmin, lmax)
    fv = force_velocity(vnorm, vmax, fvmax)
    return np.maximum(np.asarray(act, dtype=float), 0.0) * np.asarray(fmax, dtype=float) * fl * fv


def passive_fiber_force(lnorm, fmax, lmax=1.6, fpmax=1.3):
    """Passive fibre tension in N (>= 0), equal to ``-mju_muscleBias(...)``.

    Zero for ``l̃ <= 1``, half-quadratic up to ``b = (1 + lmax)/2``, linear beyond.
    """
    lnorm = np.asarray(lnorm, dtype=float)
    lmax = np.asarray(lmax, dtype=float)
    w = np.maximum(_MJMINVAL, 0.5 * (lmax - 1.0))
    x = (lnorm - 1.0) / w
    shape = np.where(lnorm <= 1.0, 0.0, np.where(x <= 1.0, 0.5 * x * x, x - 0.5))
    return np.asarray(fmax, dtype=float) * np.asarray(fpmax, dtype=float) * shape


def maintenance_length_dependence(lnorm):
    """Bhargava maintenance-heat length dependence ``g(l̃)`` (dimensionless).

    OpenSim ``Bhargava2004MuscleMetabolicsProbe`` default: piecewise linear through (0, 0.5),
    (0.5, 0.5), (1, 1), (1.5, 0), (2, 0); 0.5 below 0.5 and 0 above 1.5.
    """
    return np.interp(lnorm, _G_X, _G_Y)


# ---------------------------------------------------------------------------- metabolic model


def _recruitment(x):
    """(sin(πx/2), 1 - cos(πx/2)) with x clipped to [0, 1]."""
    h = _HALF_PI * np.clip(x, 0.0, 1.0)
    return np.sin(h), 1.0 - np.cos(h)


def energy_terms(
    excitation,
    activation,
    lnorm,
    fiber_velocity_mps,
    active_force,
    muscle_mass,
    slow_twitch_fraction=0.5,
    lengthening_heat_coef=0.0,
    count_negative_work=False,
):
    """Per-muscle metabolic power terms (W), each shaped like the broadcast inputs.

    Inputs: excitation ``u`` and activation ``a`` (clipped to [0, 1] for the recruitment
    functions), normalised fibre length ``l̃``, fibre velocity in m/s (negative = shortening),
    active fibre tension ``F`` in N, muscle mass in kg, slow-twitch fraction ``r``.

    Returns a dict with ``activation`` (Ȧ), ``maintenance`` (Ṁ), ``shortening`` (Ṡ = 0.25·F·v_s),
    ``lengthening`` (-c_len·F·v_l, zero by default), ``work`` (Ẇ) and ``total``
    (= max(Ȧ + Ṁ + Ṡ + lengthening + Ẇ, 0)).
    """
    m = np.asarray(muscle_mass, dtype=float)
    r = np.asarray(slow_twitch_fraction, dtype=float)
    F = np.asarray(active_force, dtype=float)
    v = np.asarray(fiber_velocity_mps, dtype=float)
    su, fu = _recruitment(np.asarray(excitation, dtype=float))
    sa, fa = _recruitment(np.asarray(activation, dtype=float))
    g = maintenance_length_dependence(lnorm)

    a_dot = m * (ACTIVATION_SLOW * r * su + ACTIVATION_FAST * (1.0 - r) * fu)
    m_dot = m * g * (MAINTENANCE_SLOW * r * sa + MAINTENANCE_FAST * (1.0 - r) * fa)
    v_s = np.maximum(-v, 0.0)
    s_dot = SHORTENING_COEF * F * v_s
    l_dot = -float(lengthening_heat_coef) * F * np.maximum(v, 0.0)
    w_dot = -F * v if count_negative_work else F * v_s
    total = np.maximum(a_dot + m_dot + s_dot + l_dot + w_dot, 0.0)
    return {
        "activation": a_dot,
        "maintenance": m_dot,
        "shortening": s_dot,
        "lengthening": l_dot,
        "work": w_dot,
        "total": total,
    }


def metabolic_rate(
    excitation,
    activation,
    lnorm,
    fiber_velocity_mps,
    active_force,
    muscle_mass,
    body_mass,
    slow_twitch_fraction=0.5,
    basal_rate=BASAL_RATE,
    lengthening_heat_coef=0.0,
    count_negative_work=False,
):
    """Whole-body metabolic rate in W/kg: ``Σ_muscles total / body_mass + basal_rate``.

    Sums :func:`energy_terms` ``["total"]`` over the last axis; ``body_mass`` in kg,
    ``basal_rate`` in W/kg.  Returns an array of the leading shape.
    """
    terms = energy_terms(
        excitation,
        activation,
        lnorm,
        fiber_velocity_mps,
        active_force,
        muscle_mass,
        slow_twitch_fraction,
        lengthening_heat_coef,
        count_negative_work,
    )
    return terms["total"].sum(axis=-1) / body_mass + basal_rate


def cost_of_transport(energy_rates_wkg, dt, distance, net=False, basal_rate=BASAL_RATE):
    """Cost of transport in J/kg/m: ``Σ_t rate_t · dt / distance``.

    ``energy_rates_wkg``: ``(..., T)`` whole-body rates (W/kg, basal included) sampled every
    ``dt`` seconds (rectangle rule); ``distance`` in m (> 0), broadcast against the leading
    shape.  ``net=True`` subtracts ``basal_rate`` (W/kg) from every sample first.
    """
    dist = np.asarray(distance, dtype=float)
    if np.any(~(dist > 0.0)):
        raise ValueError(f"distance must be > 0, got {distance!r}")
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0, got {dt!r}")
    rates = np.asarray(energy_rates_wkg, dtype=float)
    if net:
        rates = rates - basal_rate
    energy = rates.sum(axis=-1) * dt  # J/kg
    out = energy / dist
    return float(out) if out.ndim == 0 else out


def measured_cost_of_transport(energy_rates_wkg, dt, distance, min_distance=0.05):
    """``(gross, net)`` cost of transport (J/kg/m, net: ``BASAL_RATE`` removed) of a recorded walk;
    ``(nan, nan)`` when it covered less than ``min_distance`` m or a rate is not finite (a character
    that stood still or blew up has no cost per metre)."""
    rates = np.asarray(energy_rates_wkg, dtype=float)
    if not distance >= min_distance or rates.size == 0 or not np.isfinite(rates).all():
        return float("nan"), float("nan")
    return (float(cost_of_transport(rates, dt, distance)),
            float(cost_of_transport(rates, dt, distance, net=True, basal_rate=BASAL_RATE)))


# ------------------------------------------------------------------------------------- model


class MuscleEnergyModel:
    """Metabolic rate straight from MuJoCo run-time quantities.

    Static per-muscle parameters are broadcast to ``(n_muscles,)`` and combined once.
    :meth:`rate` takes ``data.ctrl``, ``data.act``, ``data.actuator_length`` and
    ``data.actuator_velocity`` restricted to the muscles (index them with ``actuator_ids`` and
    ``act_ids``; when every actuator is a muscle these are ``arange(n)``), shaped
    ``(..., n_muscles)``, and returns W/kg (basal included) shaped ``(...)``.

    Parameters: ``fmax`` peak force (N), ``lengthrange`` ``(n, 2)`` actuator length range (m),
    ``body_mass`` (kg), ``range_`` ``(2,)`` or ``(n, 2)``, ``lmin``, ``lmax``, ``vmax`` (L0/s),
    ``fvmax`` (MuJoCo ``gainprm``), ``slow_twitch`` fraction r in [0, 1], ``basal`` (W/kg),
    ``lengthening_heat_coef`` and ``count_negative_work`` (see the module docstring),
    ``density`` (kg/m³) and ``specific_tension`` (N/m²) for the muscle masses, or
    ``muscle_mass_kg`` ``(n,)`` to give the masses directly.
    """

    def __init__(
        self,
        fmax,
        lengthrange,
        body_mass,
        range_=(0.75, 1.05),
        lmin=0.5,
        lmax=1.6,
        vmax=1.5,
        fvmax=1.2,
        slow_twitch=0.5,
        basal=BASAL_RATE,
        lengthening_heat_coef=0.0,
        count_negative_work=False,
        density=DENSITY,
        specific_tension=SPECIFIC_TENSION,
        actuator_ids=None,
        act_ids=None,
        muscle_mass_kg=None,
    ):
        fmax = np.atleast_1d(np.asarray(fmax, dtype=float)).reshape(-1)
        n = fmax.shape[0]

        def vec(x):
            return np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()

        lr = np.broadcast_to(np.asarray(lengthrange, dtype=float), (n, 2)).copy()
        rg = np.broadcast_to(np.asarray(range_, dtype=float), (n, 2)).copy()
        if body_mass is None or not float(body_mass) > 0.0:
            raise ValueError(f"body_mass must be > 0, got {body_mass!r}")
        if np.any(~(fmax > 0.0)):
            raise ValueError("fmax must be > 0 for every muscle")
        if np.any(~(lr[:, 1] > lr[:, 0])):
            raise ValueError("lengthrange must satisfy lengthrange[:, 1] > lengthrange[:, 0]")
        if np.any(~(rg[:, 1] > rg[:, 0])):
            raise ValueError("range_ must satisfy range_[..., 1] > range_[..., 0]")
        r = vec(slow_twitch)
        if np.any((r < 0.0) | (r > 1.0)):
            raise ValueError("slow_twitch must lie in [0, 1]")

        self.n_muscles = n
        self.fmax = fmax.copy()
        self.lengthrange = lr
        self.range_ = rg
        self.lmin, self.lmax = vec(lmin), vec(lmax)
        self.vmax, self.fvmax = vec(vmax), vec(fvmax)
        self.slow_twitch = r
        self.body_mass = float(body_mass)
        self.basal = float(basal)
        self.lengthening_heat_coef = float(lengthening_heat_coef)
        self.count_negative_work = bool(count_negative_work)
        self.actuator_ids = np.arange(n) if actuator_ids is None else np.asarray(actuator_ids, dtype=int)
        self.act_ids = np.arange(n) if act_ids is None else np.asarray(act_ids, dtype=int)

        L0 = (lr[:, 1] - lr[:, 0]) / (rg[:, 1] - rg[:, 0])
        self.optimal_fiber_length = L0  # m
        self.muscle_mass = muscle_mass(fmax, L0, density, specific_tension)  # kg
        if muscle_mass_kg is not None:
            # MuJoCo's L0 follows from the sampled length range and can be far longer than a
            # physiological fibre; callers with a better fibre-length estimate pass the masses.
            override = np.broadcast_to(np.asarray(muscle_mass_kg, dtype=float), (n,)).copy()
            if np.any(~(override > 0.0)):
                raise ValueError("muscle_mass_kg must be > 0 for every muscle")
            self.muscle_mass = override

        # Constants of the fast path in rate().
        m = self.muscle_mass
        self._inv_L0 = 1.0 / L0
        self._d_offset = rg[:, 0] - lr[:, 0] / L0 - 1.0  # l̃ - 1 = len / L0 + offset
        self._inv_L0vmax = 1.0 / np.maximum(_MJMINVAL, L0 * self.vmax)
        # FL: each side's two half-quadratics share one width, 1 - a = a - lmin = (1 - lmin)/2
        # and b - 1 = lmax - b = (lmax - 1)/2; with t = |l̃ - 1|/width and p = min(t, 2):
        # FL = 1 - p²/2 + max(p - 1, 0)² (= 1 - t²/2 for t <= 1, (2 - t)²/2 up to t = 2, then 0).
        self._neg_inv_wl = -1.0 / np.maximum(_MJMINVAL, 0.5 * (1.0 - self.lmin))
        self._inv_wr = 1.0 / np.maximum(_MJMINVAL, 0.5 * (self.lmax - 1.0))
        # Ṡ + Ẇ = 1.25·F·v_s = 1.25·fmax·act·FL·FV·(-min(v, 0)); only v <= 0 matters, where
        # FV = max(V + 1, 0)².
        self._neg_power_coef = -(1.0 + SHORTENING_COEF) * self.fmax
        # Recruitment by the half-angle tangent τ = tan(πx/4):
        # sin(πx/2) = 2τ/(1+τ²), 1 - cos(πx/2) = 2τ²/(1+τ²), so
        # c_s·sin + c_f·(1 - cos) = 2c_f + (2c_s·τ - 2c_f)/(1 + τ²).
        self._A_s = 2.0 * m * ACTIVATION_SLOW * r
        self._A_f = 2.0 * m * ACTIVATION_FAST * (1.0 - r)
        self._A_f_sum = float(self._A_f.sum())
        self._M_s = 2.0 * m * MAINTENANCE_SLOW * r
        self._M_f = 2.0 * m * MAINTENANCE_FAST * (1.0 - r)
        self._ones = np.ones(n)
        self._inv_body_mass = 1.0 / self.body_mass
        self._fast = self.lengthening_heat_coef == 0.0 and not self.count_negative_work
        self._tiles: dict[tuple[int, int], tuple] = {}  # rate_mean's tiled constants

    # -- construction from a compiled MuJoCo model -------------------------------------------

    @classmethod
    def from_mujoco(
        cls, model, body_mass=None, slow_twitch_fraction=0.5, basal_rate=BASAL_RATE, **kwargs
    ):
        """Build from a compiled ``mujoco.MjModel`` (duck-typed; ``mujoco`` is not imported).

        Takes the actuators with muscle gain (``gaintype == mjGAIN_MUSCLE``), reading
        ``actuator_gainprm`` = (range0, range1, force, scale, lmin, lmax, vmax, fpmax, fvmax) and
        ``actuator_lengthrange``; where ``force < 0`` the peak force is ``scale / actuator_acc0``
        as in MuJoCo.  ``actuator_dynprm`` (activation time constants) is not needed.
        ``body_mass`` defaults to ``sum(model.body_mass)`` (kg); ``slow_twitch_fraction`` and
        ``basal_rate`` (W/kg) become the constructor's ``slow_twitch`` and ``basal``.  The result's
        ``actuator_ids`` index ``data.ctrl`` / ``actuator_length`` / ``actuator_velocity``, and
        ``act_ids`` index ``data.act``.  Extra keyword arguments go to the constructor.
        """
        gaintype = np.asarray(model.actuator_gaintype).reshape(-1)
        ids = np.flatnonzero(gaintype == _MJ_GAIN_MUSCLE)
        if ids.size == 0:
            raise ValueError("model has no muscle actuators (gaintype muscle)")
        prm = np.asarray(model.actuator_gainprm, dtype=float)[ids]
        force = prm[:, 2].copy()
        neg = force < 0.0
        if np.any(neg):
            acc0 = np.asarray(model.actuator_acc0, dtype=float).reshape(-1)[ids]
            force[neg] = prm[neg, 3] / np.maximum(_MJMINVAL, acc0[neg])
        lr = np.asarray(model.actuator_lengthrange, dtype=float).reshape(-1, 2)[ids]
        empty = ~(lr[:, 1] > lr[:, 0])
        if np.any(empty):
            raise ValueError(f"muscle actuators {ids[empty].tolist()} have an empty lengthrange")
        actadr = np.asarray(model.actuator_actadr).reshape(-1)[ids]
        actnum = np.asarray(model.actuator_actnum).reshape(-1)[ids]
        if np.any(actnum < 1):
            raise ValueError("muscle actuators without an activation state (dyntype none)")
        act_ids = actadr + actnum - 1  # a muscle's activation is its actuator's last act state
        if body_mass is None:
            body_mass = float(np.sum(model.body_mass))
        return cls(
            fmax=force,
            lengthrange=lr,
            body_mass=body_mass,
            range_=prm[:, 0:2],
            lmin=prm[:, 4],
            lmax=prm[:, 5],
            vmax=prm[:, 6],
            fvmax=prm[:, 8],
            slow_twitch=slow_twitch_fraction,
            basal=basal_rate,
            actuator_ids=ids,
            act_ids=act_ids,
            **kwargs,
        )

    # -- evaluation ---------------------------------------------------------------------------

    def fiber_state(self, actuator_length, actuator_velocity):
        """``(l̃, ṽ)``: normalised length and velocity (L0/s), as :func:`normalized_fiber_state`."""
        lnorm, _, vnorm = normalized_fiber_state(
            actuator_length, actuator_velocity, self.lengthrange, self.range_
        )
        return lnorm, vnorm

    def active_force(self, act, actuator_length, actuator_velocity):
        """Active fibre tension (N, ``= -gain·act``), shaped ``(..., n_muscles)``."""
        lnorm, vnorm = self.fiber_state(actuator_length, actuator_velocity)
        return active_fiber_force(
            act, lnorm, vnorm, self.fmax, self.lmin, self.lmax, self.vmax, self.fvmax
        )

    def terms(self, ctrl, act, actuator_length, actuator_velocity):
        """Per-muscle power terms (W) as in :func:`energy_terms`, from raw MuJoCo quantities."""
        lnorm, vnorm = self.fiber_state(actuator_length, actuator_velocity)
        F = active_fiber_force(act, lnorm, vnorm, self.fmax, self.lmin, self.lmax, self.vmax, self.fvmax)
        return energy_terms(
            ctrl,
            act,
            lnorm,
            actuator_velocity,
            F,
            self.muscle_mass,
            self.slow_twitch,
            self.lengthening_heat_coef,
            self.count_negative_work,
        )

    def rate(self, ctrl, act, actuator_length, actuator_velocity):
        """Whole-body metabolic rate in W/kg (basal included), shaped like the leading axes.

        Equals :func:`metabolic_rate` on :meth:`terms`' inputs (to rounding).  With the default
        options every term is >= 0, so the per-muscle clamp cannot act and the sum is taken
        directly, through algebraically rearranged formulas with precomputed constants.
        """
        if not self._fast:
            total = self.terms(ctrl, act, actuator_length, actuator_velocity)["total"]
            return total.sum(axis=-1) * self._inv_body_mass + self.basal
        ctrl = np.asarray(ctrl, dtype=float)
        act = np.asarray(act, dtype=float)
        vel = np.asarray(actuator_velocity, dtype=float)

        d = np.asarray(actuator_length, dtype=float) * self._inv_L0
        d += self._d_offset  # l̃ - 1
        # active force-length
        p = np.maximum(d * self._neg_inv_wl, d * self._inv_wr)
        np.minimum(p, 2.0, out=p)
        e = p - 1.0
        np.maximum(e, 0.0, out=e)
        p *= p
        p *= -0.5
        p += 1.0
        e *= e
        p += e  # FL
        # shortening heat + positive work: 1.25·fmax·act·FL·FV·v_s
        nv = np.minimum(vel, 0.0)  # -v_s
        fv = nv * self._inv_L0vmax
        fv += 1.0
        np.maximum(fv, 0.0, out=fv)
        fv *= fv
        a0 = np.maximum(act, 0.0)
        p *= a0
        p *= fv
        p *= nv
        power = np.dot(p, self._neg_power_coef)
        # activation heat (its constant part summed in _A_f_sum)
        tu = np.maximum(ctrl, 0.0)
        np.minimum(tu, 1.0, out=tu)
        tu *= _QUARTER_PI
        np.tan(tu, out=tu)
        den = tu * tu
        den += 1.0
        tu *= self._A_s
        tu -= self._A_f
        tu /= den
        # maintenance heat
        ta = np.minimum(a0, 1.0)
        ta *= _QUARTER_PI
        np.tan(ta, out=ta)
        np.multiply(ta, ta, out=den)
        den += 1.0
        ta *= self._M_s
        ta -= self._M_f
        ta /= den
        ta += self._M_f
        ta *= np.interp(d, _G_X_MINUS_1, _G_Y)
        ta += tu
        heat = np.dot(ta, self._ones)
        return (heat + power + self._A_f_sum) * self._inv_body_mass + self.basal

    def _tiled(self, T, R):
        """Constants of :meth:`rate_mean` as contiguous arrays shaped like its operands: ``T``
        sample rows, and ``T + R`` rows for the activation-shaped block (``R`` excitation rows).
        Same-shape ufuncs skip broadcasting and scalar conversion (about 2x faster on the small
        arrays of one control step)."""
        w = self._tiles.get((T, R))
        if w is None:
            n = self.n_muscles

            def tile(rows, *xs):
                a = np.empty((rows, n))
                a[...] = xs[0] if len(xs) == 1 else np.concatenate(
                    [np.broadcast_to(x, (r, n)) for x, r in zip(xs, (T, R))])
                a.flags.writeable = False
                return a

            w = (
                # (T, n): fibre length and velocity
                tile(T, self._inv_L0), tile(T, self._d_offset), tile(T, self._neg_inv_wl),
                tile(T, self._inv_wr), tile(T, self._inv_L0vmax), tile(T, 0.0), tile(T, 0.5),
                tile(T, 1.0), tile(T, 2.0), tile(T, -1.0), tile(T, -2.0),
                tile(T, 0.5 * self._neg_power_coef),
                # (T + R, n): activations, then excitations
                tile(T + R, 0.0), tile(T + R, 1.0), tile(T + R, _QUARTER_PI),
                tile(T + R, self._M_s, self._A_s), tile(T + R, self._M_f, self._A_f),
                np.full((R, n), T / R),
            )
            self._tiles[(T, R)] = w
        return w

    def rate_mean(self, ctrl, act, actuator_length, actuator_velocity):
        """Mean whole-body rate (W/kg, a float) over the samples of one control step.

        ``act``, ``actuator_length`` and ``actuator_velocity`` are ``(T, n_muscles)``, one row per
        physics substep; ``ctrl`` is ``(n_muscles,)`` when the excitation is held over the samples
        (as in the env) or ``(T, n_muscles)``.  Equals
        ``rate(broadcast(ctrl), act, actuator_length, actuator_velocity).mean()`` to rounding
        (``tests/test_env_fast_path.py``).  The same formulas as :meth:`rate`, arranged for fewer array
        operations: the excitation-only activation heat is evaluated once per row of ``ctrl``,
        in the same array operations as the maintenance heat (both are
        ``c_f + (c_s·τ - c_f) / (1 + τ²)`` of a clipped activation-like value), the force-length
        curve is written with ``σ = 1 - min(t, 2)`` as ``FL = (1 + σ·(2 - |σ|)) / 2``, and every
        sum over samples and muscles is one dot product.
        """
        act = np.asarray(act, dtype=float)
        ctrl = np.asarray(ctrl, dtype=float)
        n = self.n_muscles
        if act.ndim != 2 or not self._fast or ctrl.shape[-1:] != (n,) or ctrl.ndim > 2:
            ctrl = np.broadcast_to(ctrl, act.shape)
            return float(np.mean(self.rate(ctrl, act, actuator_length, actuator_velocity)))
        ctrl = ctrl.reshape(-1, n)
        T, R = act.shape[0], ctrl.shape[0]
        (inv_L0, d_off, n_iwl, iwr, ivmax, zero, half, one, two, mone, mtwo, pcoef,
         zero_a, one_a, qpi_a, slow_a, fast_a, w_ctrl) = self._tiled(T, R)
        mul, add, sub, mx, mn = np.multiply, np.add, np.subtract, np.maximum, np.minimum
        # l̃ - 1, t = |l̃ - 1| / width, σ = 1 - min(t, 2), 2·FL = 1 + σ·(2 - |σ|)
        d = mul(np.asarray(actuator_length, dtype=float), inv_L0)
        add(d, d_off, out=d)
        p = mul(d, n_iwl)
        e = mul(d, iwr)
        mx(p, e, out=p)
        sub(one, p, out=p)
        mx(p, mone, out=p)
        np.abs(p, out=e)
        sub(two, e, out=e)
        mul(p, e, out=p)
        add(p, one, out=p)  # 2·FL
        # shortening heat + positive work: 1.25·fmax·act·FL·FV·v_s (pcoef has the 1/2 of 2·FL)
        nv = mn(np.asarray(actuator_velocity, dtype=float), zero)  # -v_s
        fv = mul(nv, ivmax)
        add(fv, one, out=fv)
        mx(fv, zero, out=fv)
        mul(fv, fv, out=fv)
        x = np.concatenate((act, ctrl))  # activations, then excitations
        mx(x, zero_a, out=x)
        mul(p, x[:T], out=p)
        mul(p, fv, out=p)
        mul(p, nv, out=p)
        power = np.vdot(p, pcoef)  # vdot: the dot product of the flattened arrays
        # maintenance (activation rows) and activation (excitation rows) heat:
        # c_f + (c_s·τ - c_f) / (1 + τ²), τ = tan(π/4·clip(x, 0, 1))
        mn(x, one_a, out=x)
        mul(x, qpi_a, out=x)
        np.tan(x, out=x)
        den = mul(x, x)
        add(den, one_a, out=den)
        mul(x, slow_a, out=x)
        sub(x, fast_a, out=x)
        np.divide(x, den, out=x)
        add(x, fast_a, out=x)
        # weights: g(l̃) = min(max(l̃, 0.5), max(3 - 2·l̃, 0)) (the _G_X/_G_Y curve) for the
        # maintenance rows, T / R for the excitation rows (the sum is divided by T)
        wts = den
        g = add(d, one, out=wts[:T])
        mx(g, half, out=g)
        mul(d, mtwo, out=e)
        add(e, one, out=e)
        mx(e, zero, out=e)
        mn(g, e, out=g)
        wts[T:] = w_ctrl
        heat = np.vdot(x, wts)
        return float((heat + power) / T * self._inv_body_mass + self.basal)

    def __repr__(self):
        return (
            f"MuscleEnergyModel(n_muscles={self.n_muscles}, body_mass={self.body_mass:g} kg, "
            f"muscle_mass={self.muscle_mass.sum():.3g} kg, basal={self.basal:g} W/kg)"
        )
