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
  ``F`` the *active* fibre force (N).  Optional lengthening heat ``-c_len · F · v_l`` with
  ``v_l = max(v, 0)``; ``c_len = 0`` by default, Bhargava's force-dependent variant uses 0.157
  (a negative heat rate: energy absorbed during eccentric work).
* mechanical work rate ``Ẇ = F · v_s``: positive (concentric) work only by default; negative work
  returns no energy.  ``count_negative_work=True`` uses ``Ẇ = -F · v`` instead.
* each muscle's total ``Ȧ + Ṁ + Ṡ + Ẇ`` is clamped at >= 0 W (OpenSim instead floors the heat at
  1 W/kg of muscle; we use the simpler non-negativity clamp).
* whole body (W/kg): ``Σ_muscles total / body_mass + basal_rate`` with ``basal_rate = 1.2 W/kg``
  (OpenSim's default basal coefficient, Umberger et al. 2003).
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

_MJMINVAL = 1e-15  # MuJoCo's mjMINVAL (double precision)
_MJ_GAIN_MUSCLE = 2  # mjtGain.mjGAIN_MUSCLE
_HALF_PI = 0.5 * np.pi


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


def _fl_kernel(lnorm, inv_wl, inv_wr):
    # MuJoCo's four half-quadratics share one width per side: 1 - a = a - lmin = (1 - lmin)/2 and
    # b - 1 = lmax - b = (lmax - 1)/2.  With t = |l̃ - 1| / width:
    #   t <= 1: 1 - t²/2;  1 < t <= 2: (2 - t)²/2;  t > 2: 0.
    d = lnorm - 1.0
    t = np.abs(d) * np.where(d <= 0.0, inv_wl, inv_wr)
    inner = 1.0 - 0.5 * t * t
    outer = np.maximum(2.0 - t, 0.0)
    return np.where(t <= 1.0, inner, 0.5 * outer * outer)


def _fl_widths(lmin, lmax):
    lmin = np.asarray(lmin, dtype=float)
    lmax = np.asarray(lmax, dtype=float)
    inv_wl = 1.0 / np.maximum(_MJMINVAL, 0.5 * (1.0 - lmin))
    inv_wr = 1.0 / np.maximum(_MJMINVAL, 0.5 * (lmax - 1.0))
    return inv_wl, inv_wr


def active_force_length(lnorm, lmin=0.5, lmax=1.6):
    """MuJoCo's active force-length curve ``mju_muscleGainLength`` (dimensionless, in [0, 1]).

    Four half-quadratics with maximum 1 at ``l̃ = 1``, zero outside ``[lmin, lmax]``.
    """
    inv_wl, inv_wr = _fl_widths(lmin, lmax)
    return _fl_kernel(np.asarray(lnorm, dtype=float), inv_wl, inv_wr)


def _fv_kernel(V, y, inv_y, fvmax):
    # V <= -1: 0;  -1 < V <= 0: (V+1)²;  0 < V <= y: fvmax - (y-V)²/y;  V > y: fvmax.
    s = np.maximum(V + 1.0, 0.0)
    e = y - np.minimum(V, y)
    return np.where(V <= 0.0, s * s, fvmax - e * e * inv_y)


def force_velocity(vnorm, vmax=1.5, fvmax=1.2):
    """MuJoCo's force-velocity curve (the FV part of ``mju_muscleGain``), dimensionless.

    ``vnorm`` in ``L0/s``; ``vmax`` is the maximal shortening velocity in ``L0/s``; ``fvmax`` the
    eccentric force plateau.  0 when shortening at ``vmax`` or faster, 1 isometric, ``fvmax``
    when lengthening at ``(fvmax - 1)·vmax`` or faster.
    """
    vmax = np.asarray(vmax, dtype=float)
    fvmax = np.asarray(fvmax, dtype=float)
    V = np.asarray(vnorm, dtype=float) / np.maximum(_MJMINVAL, vmax)
    y = fvmax - 1.0
    return _fv_kernel(V, y, 1.0 / np.maximum(_MJMINVAL, y), fvmax)


def active_fiber_force(act, lnorm, vnorm, fmax, lmin=0.5, lmax=1.6, vmax=1.5, fvmax=1.2):
    """Active fibre tension ``act · fmax · FL(l̃) · FV(ṽ)`` in N (>= 0 for act >= 0).

    Equals ``-mju_muscleGain(...) · act`` (MuJoCo's gain is negative: force < 0 is tension).
    ``act`` is used as given (MuJoCo does not clamp it unless ``actlimited``).
    """
    fl = active_force_length(lnorm, lmin, lmax)
    fv = force_velocity(vnorm, vmax, fvmax)
    return np.asarray(act, dtype=float) * np.asarray(fmax, dtype=float) * fl * fv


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


# ------------------------------------------------------------------------------------- model


class MuscleEnergyModel:
    """Metabolic rate straight from MuJoCo run-time quantities.

    Static per-muscle parameters are broadcast to ``(n_muscles,)`` and combined once; :meth:`rate`
    then takes ``data.ctrl``, ``data.act``, ``data.actuator_length``, ``data.actuator_velocity``
    (restricted to the muscles, see ``actuator_ids`` / ``act_ids``) shaped ``(..., n_muscles)``
    and returns W/kg shaped ``(...)``.

    Parameters: ``fmax`` (N), ``lengthrange`` ``(n, 2)`` (m), ``range_`` ``(2,)`` or ``(n, 2)``,
    ``lmin``, ``lmax``, ``vmax`` (L0/s), ``fvmax``, ``body_mass`` (kg), ``slow_twitch`` (r),
    ``basal`` (W/kg), ``lengthening_heat_coef``, ``count_negative_work`` (see module docstring),
    ``density`` and ``specific_tension`` for the muscle masses.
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
    ):
        fmax = np.atleast_1d(np.asarray(fmax, dtype=float))
        n = fmax.shape[-1]
        lr = np.broadcast_to(np.asarray(lengthrange, dtype=float), (n, 2))
        rg = np.broadcast_to(np.asarray(range_, dtype=float), (n, 2))

        def vec(x):
            return np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()

        if body_mass is None or not float(body_mass) > 0.0:
            raise ValueError(f"body_mass must be > 0, got {body_mass!r}")
        self.n_muscles = n
        self.fmax = fmax.copy()
        self.lengthrange = lr.copy()
        self.range_ = rg.copy()
        self.lmin, self.lmax = vec(lmin), vec(lmax)
        self.vmax, self.fvmax = vec(vmax), vec(fvmax)
        self.slow_twitch = vec(slow_twitch)
        self.body_mass = float(body_mass)
        self.basal = float(basal)
        self.lengthening_heat_coef = float(lengthening_heat_coef)
        self.count_negative_work = bool(count_negative_work)
        self.actuator_ids = None if actuator_ids is None else np.asarray(actuator_ids, dtype=int)
        self.act_ids = None if act_ids is None else np.asarray(act_ids, dtype=int)

        self.optimal_fiber_length = (lr[:, 1] - lr[:, 0]) / np.maximum(_MJMINVAL, rg[:, 1] - rg[:, 0])
        self.muscle_mass = muscle_mass(self.fmax, self.optimal_fiber_length, density, specific_tension)

        # Precomputed kernels' constants.
        L0c = np.maximum(_MJMINVAL, self.optimal_fiber_length)
        self._inv_L0 = 1.0 / L0c
        self._l_offset = rg[:, 0] - lr[:, 0] / L0c  # l̃ = len/L0 + offset
        self._inv_L0vmax = 1.0 / np.maximum(_MJMINVAL, L0c * self.vmax)
        self._inv_wl, self._inv_wr = _fl_widths(self.lmin, self.lmax)
        self._y = self.fvmax - 1.0
        self._inv_y = 1.0 / np.maximum(_MJMINVAL, self._y)
        m, r = self.muscle_mass, self.slow_twitch
        self._cA = np.stack([m * ACTIVATION_SLOW * r, m * ACTIVATION_FAST * (1.0 - r)])
        self._cM = np.stack([m * MAINTENANCE_SLOW * r, m * MAINTENANCE_FAST * (1.0 - r)])
        self._inv_body_mass = 1.0 / self.body_mass

    # -- construction from a compiled MuJoCo model -------------------------------------------

    @classmethod
    def from_mujoco(cls, model, body_mass=None, **kwargs):
        """Build from a compiled ``mujoco.MjModel`` (duck-typed; ``mujoco`` is not imported).

        Uses the actuators with muscle gain (``gaintype == mjGAIN_MUSCLE``), reading
        ``actuator_gainprm`` = (range0, range1, force, scale, lmin, lmax, vmax, fpmax, fvmax),
        ``actuator_lengthrange`` and, where ``force < 0``, ``force = scale / actuator_acc0`` as
        MuJoCo does.  ``body_mass`` defaults to ``sum(model.body_mass)``.  The result's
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
            acc0 = np.asarray(model.actuator_acc0, dtype=float)[ids]
            force[neg] = prm[neg, 3] / np.maximum(_MJMINVAL, acc0[neg])
        lr = np.asarray(model.actuator_lengthrange, dtype=float)[ids]
        if np.any(lr[:, 1] - lr[:, 0] <= 0.0):
            bad = ids[lr[:, 1] - lr[:, 0] <= 0.0]
            raise ValueError(f"muscle actuators {bad.tolist()} have an empty lengthrange")
        actadr = np.asarray(model.actuator_actadr).reshape(-1)[ids]
        actnum = np.asarray(model.actuator_actnum).reshape(-1)[ids]
        act_ids = actadr + actnum - 1  # the muscle activation is the actuator's last act state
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
            actuator_ids=ids,
            act_ids=act_ids,
            **kwargs,
        )

    # -- evaluation ---------------------------------------------------------------------------

    def fiber_state(self, actuator_length, actuator_velocity):
        """``(l̃, V)``: normalised length and MuJoCo's velocity ``vel / (L0·vmax)``."""
        lnorm = np.asarray(actuator_length, dtype=float) * self._inv_L0 + self._l_offset
        V = np.asarray(actuator_velocity, dtype=float) * self._inv_L0vmax
        return lnorm, V

    def active_force(self, act, actuator_length, actuator_velocity):
        """Active fibre tension (N, ``= -gain·act``), shaped ``(..., n_muscles)``."""
        lnorm, V = self.fiber_state(actuator_length, actuator_velocity)
        fl = _fl_kernel(lnorm, self._inv_wl, self._inv_wr)
        fv = _fv_kernel(V, self._y, self._inv_y, self.fvmax)
        return np.asarray(act, dtype=float) * self.fmax * fl * fv

    def terms(self, ctrl, act, actuator_length, actuator_velocity):
        """Per-muscle terms (W) as in :func:`energy_terms`, from raw MuJoCo quantities."""
        lnorm, _ = self.fiber_state(actuator_length, actuator_velocity)
        F = self.active_force(act, actuator_length, actuator_velocity)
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
        """Whole-body metabolic rate (W/kg, basal included), shaped like the leading axes.

        Fast path of :func:`metabolic_rate` with precomputed per-muscle constants.
        """
        ctrl = np.asarray(ctrl, dtype=float)
        act = np.asarray(act, dtype=float)
        vel = np.asarray(actuator_velocity, dtype=float)
        lnorm = np.asarray(actuator_length, dtype=float) * self._inv_L0 + self._l_offset

        # active fibre tension, MuJoCo's FL·FV
        fl = _fl_kernel(lnorm, self._inv_wl, self._inv_wr)
        fv = _fv_kernel(vel * self._inv_L0vmax, self._y, self._inv_y, self.fvmax)
        F = act * self.fmax * fl * fv

        hu = _HALF_PI * np.clip(ctrl, 0.0, 1.0)
        ha = _HALF_PI * np.clip(act, 0.0, 1.0)
        heat = self._cA[0] * np.sin(hu) + self._cA[1] * (1.0 - np.cos(hu))
        heat += np.interp(lnorm, _G_X, _G_Y) * (
            self._cM[0] * np.sin(ha) + self._cM[1] * (1.0 - np.cos(ha))
        )
        v_s = np.maximum(-vel, 0.0)
        if self.count_negative_work:
            heat += (SHORTENING_COEF * F) * v_s - F * vel
        else:
            heat += ((1.0 + SHORTENING_COEF) * F) * v_s  # Ṡ + Ẇ
        if self.lengthening_heat_coef:
            heat -= (self.lengthening_heat_coef * F) * np.maximum(vel, 0.0)
        total = np.maximum(heat, 0.0, out=heat)
        return total.sum(axis=-1) * self._inv_body_mass + self.basal

    def __repr__(self):
        return (
            f"MuscleEnergyModel(n_muscles={self.n_muscles}, body_mass={self.body_mass:g}, "
            f"muscle_mass={self.muscle_mass.sum():.3g} kg, basal={self.basal:g})"
        )
