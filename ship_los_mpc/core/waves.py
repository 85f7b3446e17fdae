# Copyright 2026 ship_los_mpc maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Irregular long-crested waves: spectrum, first-order wave-frequency motion, mean drift.

The model is the superposition model of Fossen (2021, Handbook of Marine Craft
Hydrodynamics and Motion Control, 2nd ed., ch. 10; MSS ``waveMotionRAO``): the ship's
total motion is the low-frequency (LF) motion of the manoeuvring model, driven by the
slowly varying second-order drift force, plus a first-order wave-frequency (WF) motion
that is superposed on what the sensors see::

    y_eta = eta_LF + eta_WF,        y_nu = nu_LF + nu_WF

Sea state
    A one-sided spectrum S(omega) in m^2 s: JONSWAP with the DNV-RP-C205 normalisation
    ``A_gamma = 1 - 0.287 ln(gamma)`` (so that ``4 sqrt(m0)`` is Hs to about 1 %), or
    Pierson-Moskowitz (JONSWAP with gamma = 1), both in significant height Hs and peak
    period Tp. The realisation is a sum of ``components`` cosines on equal frequency
    bins over [0.5, 6] omega_p (99.9 % of the energy, 98 % of the drift), each at a seeded random
    frequency inside its bin (no repetition period) with a seeded random phase and the
    amplitude ``a_i = sqrt(2 S(omega_i) d_omega)``. Waves travel towards ``direction``
    (NED, clockwise from north, the convention of the current); deep water,
    ``k = omega^2 / g``.

First-order motion (closed-form motion RAOs)
    The model ship has no RAO tables, so the horizontal-plane RAOs are those of a slender
    hull that follows the water particles, the long-wave limit of the motion RAOs: the
    orbital excursion ``a sin(theta)`` of the water along the wave direction, averaged
    over the draft (``(1 - exp(-k T)) / (k T)``) and over the hull length
    (``sinc(k L cos(beta) / 2)``), gives surge ``cos(beta)`` and sway ``sin(beta)`` times
    that; the yaw is the least-squares rotation of the transverse excursion along the
    hull. beta is the wave direction relative to the heading (0: following sea,
    pi: head sea). The phase is taken at the ship's LF position, so the response comes at
    the encounter frequency.

Mean and slowly varying drift (second order)
    Per component the mean drift force of a wall-sided hull in the short-wave asymptote
    (Faltinsen 1990, Sea Loads, ch. 5) times the reflected energy: sway
    ``0.5 rho g a^2 R^2 L sin(beta) |sin(beta)|``, surge with the breadth B and
    ``cos(beta) |cos(beta)|``, no yaw moment (a fore-aft symmetric hull). R is the
    reflection coefficient of a fixed thin vertical barrier reaching the draft T in deep
    water (Ursell 1947, exact): ``R = pi I1(kT) / sqrt(pi^2 I1(kT)^2 + K1(kT)^2)``. It
    ignores the beam and the roll motion, so it is a lower bound for long waves.
    The slowly varying part uses Newman's approximation ``T_ij = sqrt(T_ii T_jj)`` of the
    difference-frequency transfer function (sum frequencies dropped):
    ``F(t) = 0.5 rho g L s|s| (C(t)^2 + S(t)^2)`` with
    ``C + i S = sum_i a_i R_i exp(i theta_i)``, whose mean is the sum of the component
    means.

Froude scaling (:func:`froude_scale`): lengths by 1/lambda, times by 1/sqrt(lambda).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

#: Acceleration of gravity, m/s^2.
GRAVITY = 9.81
#: Density of the water of the model basin (fresh water), kg/m^3.
WATER_DENSITY = 1000.0
#: Spectrum shapes.
SPECTRA = ('jonswap', 'pierson_moskowitz')
#: Frequency band of the realisation, in units of the peak frequency.
BAND = (0.5, 6.0)
#: Hull breadth and draft over length where the vessel model gives none (the 1:50 OSV:
#: B/L = 0.38/1.6; T from its 30 kg displacement with a block coefficient of 0.7).
BREADTH_RATIO = 0.2375
DRAFT_RATIO = 0.044


def wave_spectrum(omega, hs: float, tp: float, kind: str = 'jonswap',
                  gamma: float = 3.3) -> np.ndarray:
    """
    Return the one-sided wave spectrum S(omega).

    Parameters
    ----------
    omega : array_like
        Wave frequencies, rad/s (> 0).
    hs : float
        Significant wave height Hs = 4 sqrt(m0), m.
    tp : float
        Peak period, s.
    kind : str
        ``'jonswap'`` or ``'pierson_moskowitz'`` (JONSWAP with gamma = 1).
    gamma : float
        JONSWAP peak enhancement factor (1 to 7), 1.

    Returns
    -------
    numpy.ndarray
        S(omega), m^2 s.

    """
    if kind not in SPECTRA:
        raise ValueError(f'wave spectrum must be one of {SPECTRA}, got {kind!r}')
    if kind == 'pierson_moskowitz':
        gamma = 1.0
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / tp
    pm = 5.0 / 16.0 * hs * hs * wp ** 4 * w ** -5.0 * np.exp(-1.25 * (wp / w) ** 4)
    if gamma == 1.0:
        return pm
    sigma = np.where(w <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-((w - wp) ** 2) / (2.0 * (sigma * wp) ** 2))
    return (1.0 - 0.287 * math.log(gamma)) * pm * peak


def froude_scale(hs_full: float, tp_full: float, scale: float) -> tuple[float, float]:
    """
    Return the model-scale (Hs, Tp) of a full-scale sea state.

    Parameters
    ----------
    hs_full : float
        Full-scale significant height, m.
    tp_full : float
        Full-scale peak period, s.
    scale : float
        Geometric scale lambda (50 for a 1:50 model).

    Returns
    -------
    tuple of float
        (Hs / lambda in m, Tp / sqrt(lambda) in s).

    """
    return hs_full / scale, tp_full / math.sqrt(scale)


def reflection_coefficient(k, draft: float) -> np.ndarray:
    """
    Return Ursell's reflection coefficient of a thin vertical barrier of depth ``draft``.

    Parameters
    ----------
    k : array_like
        Wave numbers, 1/m (deep water).
    draft : float
        Depth of the barrier (hull draft), m.

    """
    # Imported here: scipy costs every node that loads the vessel package 0.2-0.5 s of
    # start-up, and only a run with waves needs the Bessel functions.
    from scipy import special
    kd = np.maximum(np.asarray(k, dtype=float) * draft, 1e-9)
    # Scaled Bessel functions keep the ratio finite for large kd.
    i1 = special.i1e(kd)
    k1 = special.k1e(kd) * np.exp(-2.0 * kd)
    return math.pi * i1 / np.sqrt((math.pi * i1) ** 2 + k1 ** 2)


@dataclass(frozen=True)
class WaveResponse:
    """
    Wave-frequency motion of the hull at one instant.

    Attributes
    ----------
    position : tuple of float
        WF displacement (north, east), m, NED.
    heading : float
        WF yaw, rad (clockwise).
    velocity : tuple of float
        WF velocity (surge, sway, yaw rate) in body axes, m/s, m/s, rad/s.

    """

    position: tuple
    heading: float
    velocity: tuple


class WaveField:
    """
    A seeded realisation of a long-crested irregular sea acting on one hull.

    Parameters
    ----------
    hs : float
        Significant wave height, m (0: calm, every output zero).
    tp : float
        Peak period, s.
    direction : float
        Direction the waves travel towards, rad, clockwise from north (NED).
    kind : str
        Spectrum shape, see :func:`wave_spectrum`.
    gamma : float
        JONSWAP peak enhancement factor, 1.
    components : int
        Number of frequency components.
    seed : int
        Seed of the random frequencies and phases.
    length, breadth, draft : float
        Hull length, breadth and draft, m.
    first_order : bool
        Superpose the first-order wave-frequency motion.
    drift : bool
        Apply the mean and slowly varying drift force.

    """

    def __init__(self, hs: float, tp: float, direction: float, kind: str, gamma: float,
                 components: int, seed: int, length: float, breadth: float, draft: float,
                 first_order: bool = True, drift: bool = True) -> None:
        for label, value in (('tp', tp), ('length', length), ('breadth', breadth),
                             ('draft', draft)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{label} must be finite and positive, got {value!r}')
        if not (math.isfinite(hs) and hs >= 0.0):
            raise ValueError(f'hs must be finite and >= 0, got {hs!r}')
        if components < 1:
            raise ValueError(f'components must be >= 1, got {components!r}')
        self.hs, self.tp, self.direction = float(hs), float(tp), float(direction)
        self.length, self.breadth, self.draft = float(length), float(breadth), float(draft)
        self.first_order, self.drift = bool(first_order), bool(drift)
        rng = np.random.default_rng(seed)
        wp = 2.0 * math.pi / tp
        edges = np.linspace(BAND[0] * wp, BAND[1] * wp, components + 1)
        width = edges[1] - edges[0]
        self.omega = edges[:-1] + width * rng.random(components)
        self.phase = 2.0 * math.pi * rng.random(components)
        self.spectrum = wave_spectrum(self.omega, hs, tp, kind, gamma)
        self.amplitude = np.sqrt(2.0 * self.spectrum * width)
        self.k = self.omega ** 2 / GRAVITY
        self._kn = self.k * math.cos(direction)
        self._ke = self.k * math.sin(direction)
        kt = self.k * self.draft
        self._depth_average = (1.0 - np.exp(-kt)) / kt
        self._reflected = self.amplitude * reflection_coefficient(self.k, self.draft)
        self.calm = hs == 0.0

    def phases(self, t: float, north: float, east: float) -> np.ndarray:
        """Return theta_i = omega_i t - k_i . x + eps_i at a point (m, NED) and time (s)."""
        return self.omega * t - self._kn * north - self._ke * east + self.phase

    def elevation(self, t: float, north: float = 0.0, east: float = 0.0) -> float:
        """Return the surface elevation zeta at a point, m (positive up)."""
        if self.calm:
            return 0.0
        return float(self.amplitude @ np.cos(self.phases(t, north, east)))

    def relative_direction(self, psi: float) -> float:
        """Return beta = direction - psi, rad: 0 following sea, pi head sea."""
        return self.direction - psi

    def mean_drift_coefficients(self, psi: float) -> tuple[float, float]:
        """
        Return the mean drift force per unit 0.5 rho g a^2 R^2 in surge and sway.

        Parameters
        ----------
        psi : float
            Heading, rad, NED.

        Returns
        -------
        tuple of float
            (B cos(beta)|cos(beta)|, L sin(beta)|sin(beta)|), m, body axes.

        """
        beta = self.relative_direction(psi)
        c, s = math.cos(beta), math.sin(beta)
        return self.breadth * c * abs(c), self.length * s * abs(s)

    def drift_force(self, t: float, north: float, east: float, psi: float) -> tuple:
        """
        Return the slowly varying drift force and moment on the hull, body axes.

        Parameters
        ----------
        t : float
            Time, s.
        north, east : float
            LF position, m, NED.
        psi : float
            LF heading, rad, NED.

        Returns
        -------
        tuple of float
            (X in N, Y in N, N in N m), x forward, y starboard.

        """
        if self.calm or not self.drift:
            return 0.0, 0.0, 0.0
        theta = self.phases(t, north, east)
        envelope = (self._reflected @ np.cos(theta)) ** 2 + (self._reflected @ np.sin(theta)) ** 2
        cx, cy = self.mean_drift_coefficients(psi)
        scale = 0.5 * WATER_DENSITY * GRAVITY * envelope
        return scale * cx, scale * cy, 0.0

    def mean_drift_force(self, psi: float) -> tuple[float, float]:
        """Return the mean of :meth:`drift_force` over time (X, Y), N, body axes."""
        if self.calm or not self.drift:
            return 0.0, 0.0
        cx, cy = self.mean_drift_coefficients(psi)
        energy = float(self._reflected @ self._reflected)
        return 0.5 * WATER_DENSITY * GRAVITY * energy * cx, \
            0.5 * WATER_DENSITY * GRAVITY * energy * cy

    def motion(self, t: float, north: float, east: float, psi: float,
               ground_velocity: tuple = (0.0, 0.0)) -> WaveResponse:
        """
        Return the first-order wave-frequency motion of the hull.

        Parameters
        ----------
        t : float
            Time, s.
        north, east : float
            LF position, m, NED.
        psi : float
            LF heading, rad, NED.
        ground_velocity : tuple of float
            LF velocity over ground (north, east), m/s, for the encounter frequency.

        Returns
        -------
        WaveResponse
            Displacement (NED), yaw and body velocities of the WF motion.

        """
        if self.calm or not self.first_order:
            return WaveResponse((0.0, 0.0), 0.0, (0.0, 0.0, 0.0))
        theta = self.phases(t, north, east)
        encounter = (self.omega - self._kn * ground_velocity[0]
                     - self._ke * ground_velocity[1])
        beta = self.relative_direction(psi)
        cb, sb = math.cos(beta), math.sin(beta)
        kappa = self.k * cb
        half = 0.5 * kappa * self.length
        # sinc(k L cos(beta) / 2): np.sinc is sin(pi x) / (pi x).
        along = self.amplitude * self._depth_average * np.sinc(half / math.pi)
        # int_{-L/2}^{L/2} s sin(kappa s) ds, and its small-kappa limit kappa L^3 / 12.
        small = np.abs(half) < 1e-4
        safe = np.where(small, 1.0, kappa)
        moment = np.where(small, kappa * self.length ** 3 / 12.0,
                          2.0 * (np.sin(half) / safe ** 2 - 0.5 * self.length * np.cos(half)
                                 / safe))
        yaw_amplitude = -12.0 / self.length ** 3 * sb * self.amplitude * self._depth_average \
            * moment
        sin_t, cos_t = np.sin(theta), np.cos(theta)
        excursion = float(along @ sin_t)
        excursion_rate = float((along * encounter) @ cos_t)
        yaw = float(yaw_amplitude @ cos_t)
        yaw_rate = float(-(yaw_amplitude * encounter) @ sin_t)
        surge, sway = cb * excursion, sb * excursion
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
        return WaveResponse(
            position=(cos_psi * surge - sin_psi * sway, sin_psi * surge + cos_psi * sway),
            heading=yaw, velocity=(cb * excursion_rate, sb * excursion_rate, yaw_rate))


def hull_dimensions(model) -> tuple[float, float, float]:
    """
    Return (length, breadth, draft) of a vessel model, m.

    Breadth and draft come from the model where it has them, else from
    :data:`BREADTH_RATIO` and :data:`DRAFT_RATIO` times the length.
    """
    length = float(model.length)
    breadth = float(getattr(model, 'breadth', BREADTH_RATIO * length))
    draft = float(getattr(model, 'draft', DRAFT_RATIO * length))
    return length, breadth, draft


__all__ = ['GRAVITY', 'WATER_DENSITY', 'SPECTRA', 'WaveField', 'WaveResponse',
           'froude_scale', 'hull_dimensions', 'reflection_coefficient', 'wave_spectrum']
