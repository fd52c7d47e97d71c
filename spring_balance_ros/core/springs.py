"""Spring laws: tension and stored energy as functions of the spring's length l = abs(L).

Tension is positive when the spring pulls its two points together. Each law is a frozen dataclass
whose ``tension`` and ``energy`` take arrays of lengths; ``energy`` is the integral of ``tension``
(``dE/dl = T``), so the spring torque ``-dU_s/dq`` follows from the tension alone.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import ClassVar, Union

import numpy as np


@dataclass(frozen=True)
class ZeroFreeLength:
    """Zero-free-length spring (the first two papers): T = k l, E = 1/2 k l^2."""

    stiffness: float
    law: ClassVar[str] = 'zero_free_length'

    def tension(self, length: np.ndarray) -> np.ndarray:
        return self.stiffness * length

    def energy(self, length: np.ndarray) -> np.ndarray:
        return 0.5 * self.stiffness * length**2


@dataclass(frozen=True)
class Linear:
    """Linear spring with free length L0 and preload F0 (third paper).

    T = F0 + k (l - L0),  E = F0 (l - L0) + 1/2 k (l - L0)^2  (zero at the free length).
    """

    stiffness: float
    free_length: float
    preload: float = 0.0
    law: ClassVar[str] = 'linear'

    def tension(self, length: np.ndarray) -> np.ndarray:
        return self.preload + self.stiffness * (length - self.free_length)

    def energy(self, length: np.ndarray) -> np.ndarray:
        stretch = length - self.free_length
        return self.preload * stretch + 0.5 * self.stiffness * stretch**2


@dataclass(frozen=True)
class ConstantForce:
    """Constant-force spring (pneumatic with a large auxiliary volume): T = F, E = F l."""

    force: float
    law: ClassVar[str] = 'constant_force'

    def tension(self, length: np.ndarray) -> np.ndarray:
        return np.full_like(np.asarray(length, dtype=float), self.force)

    def energy(self, length: np.ndarray) -> np.ndarray:
        return self.force * np.asarray(length, dtype=float)


@dataclass(frozen=True)
class Pneumatic:
    """Gas spring: cylinder of piston ``area`` A with an auxiliary volume (third paper eq. 37-38).

    The stroke x grows as the gas expands: x = l - l_ref for ``acts='push'`` (the spring pushes its
    points apart) and x = l_ref - l for ``acts='pull'``. With the gas volume V = V_aux + A x, charge
    pressure P0 at x = 0 and polytropic index n (1: the paper's P V = const; 1.4: adiabatic air),

        P = P0 (V_aux / V)^n,     magnitude of the force P A,
        T = -P A (push) or +P A (pull),
        E = -int_0^x P A dx = -P0 V_aux ln(V / V_aux)                      (n = 1)
                            = -P0 V_aux^n (V^(1-n) - V_aux^(1-n)) / (1 - n)   (n != 1).

    Strokes that empty the gas volume (V <= 0) give NaN.
    """

    area: float
    aux_volume: float
    charge_pressure: float
    reference_length: float
    polytropic_index: float = 1.0
    acts: str = 'push'
    law: ClassVar[str] = 'pneumatic'

    def _volume(self, length: np.ndarray) -> np.ndarray:
        stroke = np.asarray(length, dtype=float) - self.reference_length
        if self.acts == 'pull':
            stroke = -stroke
        volume = self.aux_volume + self.area * stroke
        return np.where(volume > 0.0, volume, np.nan)

    def pressure(self, length: np.ndarray) -> np.ndarray:
        return self.charge_pressure * (self.aux_volume / self._volume(length))**self.polytropic_index

    def tension(self, length: np.ndarray) -> np.ndarray:
        force = self.pressure(length) * self.area
        return force if self.acts == 'pull' else -force

    def energy(self, length: np.ndarray) -> np.ndarray:
        volume = self._volume(length)
        index = self.polytropic_index
        if index == 1.0:
            return -self.charge_pressure * self.aux_volume * np.log(volume / self.aux_volume)
        return (-self.charge_pressure * self.aux_volume**index
                * (volume**(1.0 - index) - self.aux_volume**(1.0 - index)) / (1.0 - index))


SpringLaw = Union[ZeroFreeLength, Linear, ConstantForce, Pneumatic]
LAWS: dict[str, type] = {
    law.law: law for law in (ZeroFreeLength, Linear, ConstantForce, Pneumatic)
}


def law_to_dict(law: SpringLaw) -> dict[str, object]:
    """The law's config fields (``law`` first), as the YAML config writes them."""
    return {'law': law.law, **asdict(law)}
