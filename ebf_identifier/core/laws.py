"""Robust modifications of the adaptive laws (eq. 30, 31) against parameter drift.

The thesis's law ``Gdot = -Gamma (*) (P e x^T)``, ``Hdot = -Lambda (*) (P e u^T)`` makes
``V = e^T P e + sum phi^2 / gamma`` (eq. 9) non-increasing only for exact measurements: with
measurement noise ``nu`` the error equation gets a forcing term, ``Vdot = -e^T Q e + 2 e^T P
w`` with ``w`` driven by ``nu``, and nothing bounds the parameter errors any more. Over a long
run G and H drift (Ioannou & Sun, *Robust Adaptive Control*, ch. 8.3: "parameter drift").
This module adds the standard remedies of that chapter, each on a group of elements. Write
``theta`` for one varying element (``g_ij`` with regressor ``phi = x_j``, or ``h_ij`` with
``phi = u_j``), ``gamma`` for its gain, ``theta0`` for its leakage target and ``g = -gamma
(P e)_i phi`` for the thesis's update, so the plain law is ``thetadot = g``:

- **sigma-modification** (Ioannou & Sun, ch. 8.4.1, "fixed sigma-modification")::

      thetadot = g - sigma (theta - theta0)

  With ``theta*`` the true value, ``-sigma (theta~)(theta - theta0) <= -sigma/2 theta~^2 +
  sigma/2 (theta* - theta0)^2``, so ``Vdot < 0`` whenever ``|theta~|`` is large: V, hence
  theta, is bounded whatever the (bounded) noise. Directly, by the comparison lemma,
  ``d|theta - theta0|/dt <= |g| - sigma |theta - theta0|`` gives
  ``|theta - theta0| <= max(|theta(0) - theta0|, sup |g| / sigma)``. The price: a bias
  towards theta0 of order ``sigma |theta* - theta0| / (sigma + excitation)``.
- **e1-modification** (Narendra & Annaswamy; Ioannou & Sun, ch. 8.4.1)::

      thetadot = g - nu0 |e| (theta - theta0)

  The leakage vanishes with the error, so it biases less when the fit is good. The same
  argument with ``sigma = nu0 |e|`` and ``|g| <= gamma |P_i| |e| |phi|`` gives
  ``|theta - theta0| <= max(|theta(0) - theta0|, gamma |P_i| sup |phi| / nu0)``
  (``|P_i|``: the norm of row i of P): bounded however the error behaves.
- **dead zone** (Ioannou & Sun, ch. 8.4.4)::

      thetadot = g   if e^T P e >= d0,   else 0

  Outside the zone the error is large against the noise, so ``Vdot = -e^T Q e + 2 e^T P w <
  0`` there (for ``d0`` above the noise's contribution); inside, theta does not move. So V
  never grows while theta moves: theta stays bounded. ``d0`` is given, or derived from the
  noise standard deviations ``s`` of the states as ``d0 = factor * sum_i P_ii s_i^2``
  (the expectation of ``nu^T P nu`` is ``tr(P diag(s^2))``).
- **parameter projection** onto a box ``[lo, hi]`` (Ioannou & Sun, ch. 4.11 and 8.4.3)::

      thetadot = 0   if (theta >= hi and g > 0) or (theta <= lo and g < 0),   else g

  With theta* in the box, the update is removed only where ``theta~ g >= 0`` (theta at a
  bound and pointing out), i.e. where the term ``theta~ thetadot / gamma`` of Vdot was >= 0,
  so ``Vdot`` is unchanged or smaller: the Lyapunov property of eq. 15 holds, and theta is
  bounded by the box. A step of finite length can still carry theta past a bound (the
  derivative is zeroed only once theta is there), so after every step, of the sampled and of
  the joint integration alike, theta is clipped into the box (:func:`clip`). The clip is the
  projection onto a convex set that contains theta*, in the metric ``sum theta~^2 / gamma``
  of V (a box is projected element by element in any diagonal metric), so it never increases
  ``|theta~|``, and V with it: the property holds across the clip too. The clipped state is
  not on the path that a multistep integrator's history (Hamming: four past values and three
  past derivatives) describes; extrapolating that history from it drives the error up by
  orders of magnitude, so whenever the clip moves an element the history is restarted (RK4
  steps from the clipped state, as at the start).
- **normalisation** (Ioannou & Sun, ch. 8.5, the normalised gradient)::

      thetadot = g / m^2,    m^2 = 1 + x^T x + u^T u

  Since ``|phi| / m^2 <= 1/2``, ``|thetadot| <= gamma |(P e)_i| / 2``: the adaptation rate is
  bounded by the error alone, however large the regressor, so
  ``|theta(t) - theta(0)| <= t gamma sup |(P e)_i| / 2``. For this dynamic (series-parallel)
  identifier the factor ``1/m^2`` spoils the exact cancellation of the cross term in Vdot, so
  normalisation is a rate limit to combine with leakage, a dead zone or projection (as ch. 8.5
  does), not a drift remedy by itself.

The order in one evaluation of the right-hand side: normalisation, dead zone, leakage, the
freeze mask of the identifiability monitor (:mod:`.identifiability`), projection last (so the
box is never left). :class:`LawConfig` is the validated setting (all off: the thesis law);
:func:`make_law` resolves it against an identifier configuration into a :class:`Law`, or
``None`` when nothing is on, in which case the identifier evaluates exactly what it did
without this module. The joint integration (:func:`~.simulate.run_joint`) uses the same
right-hand side, so the same modifications, and the same clip after each step.
"""

from dataclasses import dataclass
import math

import numpy as np

from ebf_identifier.core.schedule import element_index
from ebf_identifier.core.errors import ConfigError

__all__ = ['LEAKAGE', 'Law', 'LawConfig', 'clip', 'make_law', 'modify']

#: The leakage kinds.
LEAKAGE = ('none', 'sigma', 'e1')


def _number(value, name: str, low: float = 0.0, strict: bool = False) -> float:
    ok = (not isinstance(value, bool) and isinstance(value, (int, float))
          and math.isfinite(value) and (value > low if strict else value >= low))
    if not ok:
        raise ConfigError(f'expected a finite number {">" if strict else ">="} {low:g}, got '
                          f'{value!r}', field=name)
    return float(value)


def _strings(value, name: str) -> tuple[str, ...]:
    if isinstance(value, str) or not all(isinstance(v, str) for v in value):
        raise ConfigError(f'expected a list of element names, got {value!r}', field=name)
    return tuple(v.strip().lower() for v in value)


def _floats(value, name: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f'expected a list of numbers, got {value!r}', field=name) from None
    if not all(math.isfinite(v) for v in out):
        raise ConfigError(f'expected finite numbers, got {list(value)!r}', field=name)
    return out


@dataclass(frozen=True, kw_only=True)
class LawConfig:
    """Which modifications of the adaptive law are on, and on which elements.

    Element lists name G/H elements (``'g21'``); an empty list means every varying element.
    Fields are named as the scenario parameters ``identifier.law.<group>.<key>``.

    :param leakage: ``'none'``, ``'sigma'`` or ``'e1'``.
    :param leakage_rate: sigma, 1/s (``'sigma'``), or nu0, 1/(s state) (``'e1'``); > 0 when on.
    :param leakage_target: ``'initial'`` (G0, H0) or ``'zero'``.
    :param leakage_elements: elements that leak.
    :param dead_zone: threshold d0 of ``e^T P e`` (state^2); 0: off unless ``dead_zone_noise``.
    :param dead_zone_noise: per-state noise standard deviation (n values or one for all,
        units of the states); with ``dead_zone = 0`` the threshold is
        ``dead_zone_factor * sum_i P_ii s_i^2``.
    :param dead_zone_factor: that factor, > 0.
    :param dead_zone_elements: elements the dead zone applies to.
    :param projection_names: elements kept in a box; ``projection_min`` /
        ``projection_max``: its bounds, one per name, min <= max.
    :param normalise: divide the update by ``1 + x^T x + u^T u``.
    :param normalise_elements: elements normalised.
    """

    leakage: str = 'none'
    leakage_rate: float = 0.0
    leakage_target: str = 'initial'
    leakage_elements: tuple[str, ...] = ()
    dead_zone: float = 0.0
    dead_zone_noise: tuple[float, ...] = ()
    dead_zone_factor: float = 4.0
    dead_zone_elements: tuple[str, ...] = ()
    projection_names: tuple[str, ...] = ()
    projection_min: tuple[float, ...] = ()
    projection_max: tuple[float, ...] = ()
    normalise: bool = False
    normalise_elements: tuple[str, ...] = ()

    def __post_init__(self):
        set_ = object.__setattr__
        if not isinstance(self.leakage, str) or self.leakage not in LEAKAGE:
            raise ConfigError(f'expected one of {list(LEAKAGE)}, got {self.leakage!r}',
                              field='law.leakage.kind')
        set_(self, 'leakage_rate', _number(self.leakage_rate, 'law.leakage.rate'))
        if self.leakage != 'none' and self.leakage_rate <= 0.0:
            raise ConfigError(f'expected a rate > 0 for leakage {self.leakage!r}, got '
                              f'{self.leakage_rate!r}', field='law.leakage.rate')
        if self.leakage_target not in ('initial', 'zero'):
            raise ConfigError(f"expected 'initial' or 'zero', got {self.leakage_target!r}",
                              field='law.leakage.target')
        set_(self, 'dead_zone', _number(self.dead_zone, 'law.dead_zone.threshold'))
        noise = _floats(self.dead_zone_noise, 'law.dead_zone.noise')
        if any(v < 0 for v in noise):
            raise ConfigError(f'expected standard deviations >= 0, got {list(noise)!r}',
                              field='law.dead_zone.noise')
        set_(self, 'dead_zone_noise', noise)
        set_(self, 'dead_zone_factor', _number(self.dead_zone_factor, 'law.dead_zone.factor',
                                               strict=True))
        for group in ('leakage', 'dead_zone', 'normalise', 'projection'):
            key = 'projection_names' if group == 'projection' else f'{group}_elements'
            set_(self, key, _strings(getattr(self, key), f'law.{group}.'
                                     f'{"names" if group == "projection" else "elements"}'))
        lo = _floats(self.projection_min, 'law.projection.min')
        hi = _floats(self.projection_max, 'law.projection.max')
        k = len(self.projection_names)
        for name, vals in (('min', lo), ('max', hi)):
            if len(vals) != k:
                raise ConfigError(f'expected {k} values (one per identifier.law.projection.'
                                  f'names), got {len(vals)}', field=f'law.projection.{name}')
        bad = [i for i in range(k) if lo[i] > hi[i]]
        if bad:
            i = bad[0]
            raise ConfigError(f'expected min <= max, got [{lo[i]!r}, {hi[i]!r}] for '
                              f'{self.projection_names[i]}', field='law.projection.max')
        set_(self, 'projection_min', lo)
        set_(self, 'projection_max', hi)
        if not isinstance(self.normalise, bool):
            raise ConfigError(f'expected true or false, got {self.normalise!r}',
                              field='law.normalise.enabled')

    @property
    def active(self) -> bool:
        """Whether any modification is on (else: the thesis law)."""
        return bool(self.leakage != 'none' or self.dead_zone > 0 or any(self.dead_zone_noise)
                    or self.projection_names or self.normalise)


@dataclass(frozen=True)
class Law:
    """A :class:`LawConfig` resolved for one identifier: masks (n, n) / (n, m) of 0.0 / 1.0
    per modification, the leakage targets, the dead-zone threshold and the box.

    Built by :func:`make_law`; ``None`` stands for "off" in each group.
    """

    leak: tuple | None          # (mask_G, mask_H, target_G, target_H, rate, kind)
    dead: tuple | None          # (keep_G, keep_H, d0): keep = 1 - mask
    norm: tuple | None          # (mask_G, mask_H)
    box: tuple | None           # (lo_G, hi_G, lo_H, hi_H), +-inf where unbounded


def _mask(names, n: int, m: int, varying, group: str):
    """Masks of the elements ``names`` (empty: every varying element); each must vary."""
    mg, mh = np.zeros((n, n)), np.zeros((n, m))
    for name in names or varying:
        try:
            which, r, c = element_index(name, n, m)
        except ConfigError as exc:
            raise ConfigError(exc.detail, field=group) from None
        if name not in varying:
            raise ConfigError(f'{name} is not a varying element (identifier.vary: '
                              f'{list(varying)})', field=group)
        (mg if which == 'G' else mh)[r, c] = 1.0
    return mg, mh


def make_law(law: LawConfig | None, config) -> Law | None:
    """Resolve ``law`` for an identifier configuration (``n``, ``m``, ``P``, ``G0``, ``H0``,
    ``varying()``); ``None`` when no modification is on.

    :raises ConfigError: an element that is not varying, a box not containing G0/H0, a noise
        list of the wrong length; ``field`` names the law's key (``law.projection.names``).
    """
    if law is not None and not isinstance(law, LawConfig):
        raise ConfigError(f'expected a LawConfig or None, got {law!r}', field='law')
    if law is None or not law.active:
        return None
    n, m = config.n, config.m
    varying = tuple(config.varying())
    leak = dead = norm = box = None
    if law.leakage != 'none':
        mg, mh = _mask(law.leakage_elements, n, m, varying, 'law.leakage.elements')
        zero = law.leakage_target == 'zero'
        tg = np.zeros((n, n)) if zero else np.array(config.G0)
        th = np.zeros((n, m)) if zero else np.array(config.H0)
        leak = (mg, mh, tg, th, law.leakage_rate, law.leakage)
    if law.dead_zone > 0 or any(law.dead_zone_noise):
        d0 = law.dead_zone
        if d0 == 0.0:
            s = np.array(law.dead_zone_noise)
            if s.size == 1:
                s = np.full(n, s[0])
            if s.shape != (n,):
                raise ConfigError(f'expected {n} values (or one for all), got {s.size}',
                                  field='law.dead_zone.noise')
            # d0 = factor * tr(P diag(s^2)), the expectation of nu^T P nu times the factor
            d0 = law.dead_zone_factor * float(np.diag(config.P) @ s ** 2)
        mg, mh = _mask(law.dead_zone_elements, n, m, varying, 'law.dead_zone.elements')
        dead = (1.0 - mg, 1.0 - mh, d0)
    if law.normalise:
        norm = _mask(law.normalise_elements, n, m, varying, 'law.normalise.elements')
    if law.projection_names:
        lo_g, hi_g = np.full((n, n), -np.inf), np.full((n, n), np.inf)
        lo_h, hi_h = np.full((n, m), -np.inf), np.full((n, m), np.inf)
        for name, lo, hi in zip(law.projection_names, law.projection_min, law.projection_max):
            _mask((name,), n, m, varying, 'law.projection.names')
            which, r, c = element_index(name, n, m)
            init = (config.G0 if which == 'G' else config.H0)[r, c]
            if not lo <= init <= hi:
                raise ConfigError(f'the initial {name} = {init!r} is outside its box '
                                  f'[{lo!r}, {hi!r}]', field='law.projection.names')
            (lo_g if which == 'G' else lo_h)[r, c] = lo
            (hi_g if which == 'G' else hi_h)[r, c] = hi
        box = (lo_g, hi_g, lo_h, hi_h)
    return Law(leak=leak, dead=dead, norm=norm, box=box)


def modify(law: Law | None, frozen, Gdot, Hdot, G, H, e, Pe, x, u) -> None:
    """Apply the modifications to the thesis's update ``Gdot`` (n, n), ``Hdot`` (n, m), in place.

    :param law: the resolved law, or None (only ``frozen`` applies).
    :param frozen: None, or ``(keep_G, keep_H)``: 0.0 where adaptation is frozen
        (:mod:`.identifiability`), 1.0 elsewhere.
    :param G: current G (n, n); ``H`` (n, m); ``e`` = y - x (n,); ``Pe`` = P e (n,);
        ``x`` (n,), ``u`` (m,) the regressor at this evaluation.
    """
    if law is not None and law.norm is not None:
        mg, mh = law.norm
        # thetadot = g / m^2, m^2 = 1 + x^T x + u^T u          (Ioannou & Sun, ch. 8.5)
        shrink = 1.0 - 1.0 / (1.0 + x @ x + u @ u)
        Gdot -= shrink * mg * Gdot
        Hdot -= shrink * mh * Hdot
    if law is not None and law.dead is not None:
        keep_g, keep_h, d0 = law.dead
        # thetadot = 0 while e^T P e < d0                       (ch. 8.4.4)
        if e @ Pe < d0:
            Gdot *= keep_g
            Hdot *= keep_h
    if law is not None and law.leak is not None:
        mg, mh, tg, th, rate, kind = law.leak
        # sigma: thetadot = g - sigma (theta - theta0); e1: sigma = nu0 |e|   (ch. 8.4.1)
        r = rate if kind == 'sigma' else rate * math.sqrt(e @ e)
        Gdot -= r * mg * (G - tg)
        Hdot -= r * mh * (H - th)
    if frozen is not None:
        Gdot *= frozen[0]
        Hdot *= frozen[1]
    if law is not None and law.box is not None:
        lo_g, hi_g, lo_h, hi_h = law.box
        # projection: no update at a bound pointing out           (ch. 4.11)
        Gdot[((G >= hi_g) & (Gdot > 0)) | ((G <= lo_g) & (Gdot < 0))] = 0.0
        Hdot[((H >= hi_h) & (Hdot > 0)) | ((H <= lo_h) & (Hdot < 0))] = 0.0


def clip(law: Law | None, G, H) -> bool:
    """Keep G (n, n) and H (n, m) in the projection box, in place (after each step).

    :return: whether an element was outside and has been moved onto its bound; the caller
        then restarts a multistep integrator's history (:meth:`~.integrators.Hamming.reset`),
        whose past values and derivatives belong to the unclipped path.
    """
    if law is None or law.box is None:
        return False
    lo_g, hi_g, lo_h, hi_h = law.box
    # NaN compares False: a non-finite value is left for the divergence guard
    out = bool(((G < lo_g) | (G > hi_g)).any() or ((H < lo_h) | (H > hi_h)).any())
    if out:
        np.clip(G, lo_g, hi_g, out=G)
        np.clip(H, lo_h, hi_h, out=H)
    return out
