"""Helpers of the design tests: planar chains of the papers, written as URDF + config mappings.

The oracles here are the papers' closed forms, written out by hand (not the code under test).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from conftest import joint_xml, link_xml, robot_xml
from spring_balance_ros.core import BalanceConfig, parse_config

G = 9.8  # the second paper's g


def chain_urdf(lengths: Sequence[float], masses: Sequence[float]) -> str:
    """A planar chain: ground link1, moving links 2.. along x, CoM at mid-link, axes -y."""
    parts = [link_xml('link1', 1.0, (0.0, 0.0, 0.0))]
    offset = 0.0
    for index, (length, mass) in enumerate(zip(lengths, masses)):
        parts.append(link_xml(f'link{index + 2}', mass, (length / 2, 0.0, 0.0)))
        parts.append(joint_xml(f'joint{index + 1}', f'link{index + 1}', f'link{index + 2}',
                               origin=(offset, 0.0, 0.0)))
        offset = length
    return robot_xml(*parts)


def spring(name: str, k: float, proximal: str, a: float, alpha: float, distal: str, b: float,
           beta: float, adjustable: Sequence[str] = ()) -> dict:
    entry = {'name': name, 'stiffness': float(k),
             'proximal': {'link': proximal, 'a': float(a), 'alpha_deg': float(alpha)},
             'distal': {'link': distal, 'b': float(b), 'beta_deg': float(beta)}}
    if adjustable:
        entry['adjustable'] = list(adjustable)
    return entry


def chain_config(folder: Path, lengths: Sequence[float], masses: Sequence[float],
                 springs: Sequence[dict], *, g: float = G,
                 workspace: dict | None = None) -> BalanceConfig:
    """The config of a chain written to ``folder`` (payload on the end link, at its CoM)."""
    (folder / 'chain.urdf').write_text(chain_urdf(lengths, masses))
    end = f'link{len(lengths) + 1}'
    raw = {
        'robot': {'urdf': 'chain.urdf', 'base_link': 'link1', 'gravity': [0.0, 0.0, -g],
                  'link_lengths': {end: lengths[-1]}},
        'workspace': workspace or {f'joint{index + 1}': [-150, 150]
                                   for index in range(len(lengths))},
        'payload': {'link': end, 'mass': 0.0, 'com': [lengths[-1] / 2, 0.0, 0.0]},
        'springs': list(springs),
    }
    return parse_config(raw, source=str(folder / 'chain.yaml'), base_dir=folder)


def gravitational_pseudo_stiffness(lengths: Sequence[float], masses: Sequence[float],
                                   payload: float = 0.0, g: float = G) -> list[float]:
    """abs(G_1,u) for u = 2..n+1, second paper eq. 7, with a payload at the end CoM (eq. 32).

    CoM at mid-link (s_u / r_u = 1/2), r_1 = 1 m.
    """
    count = len(masses)
    values = []
    for index in range(count):
        beyond = sum(masses[index + 1:])
        value = masses[index] * g * 0.5 + g * beyond
        value += payload * g * (0.5 if index == count - 1 else 1.0)
        values.append(value)
    return values
