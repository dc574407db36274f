"""The parts of an SRDF the planning core reads: groups, named states, end effectors, disabled pairs.

Parsed with the standard library only, so listing robots never imports the planning stack.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class SrdfGroup:
    name: str
    joints: tuple[str, ...] = ()
    links: tuple[str, ...] = ()
    chains: tuple[tuple[str, str], ...] = ()
    """(base_link, tip_link) pairs."""
    subgroups: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class SrdfState:
    name: str
    group: str | None
    values: dict[str, float]


@dataclass(frozen=True, slots=True)
class Srdf:
    groups: tuple[SrdfGroup, ...] = ()
    states: tuple[SrdfState, ...] = ()
    end_effectors: tuple[tuple[str, str | None], ...] = ()
    """(parent_link, parent_group, else the effector's own group attribute, else None)."""
    disabled_pairs: tuple[tuple[str, str], ...] = ()
    extra: dict[str, str] = field(default_factory=dict)

    def group(self, name: str) -> SrdfGroup | None:
        return next((g for g in self.groups if g.name == name), None)


EMPTY = Srdf()


def parse_srdf(text: str | None) -> Srdf:
    """Parse SRDF XML text; ``None`` or empty text gives an empty description."""
    if not text or not text.strip():
        return EMPTY
    root = ET.fromstring(text)
    groups = []
    for g in root.findall("group"):
        groups.append(SrdfGroup(
            name=g.get("name", ""),
            joints=tuple(j.get("name", "") for j in g.findall("joint")),
            links=tuple(lk.get("name", "") for lk in g.findall("link")),
            chains=tuple((c.get("base_link", ""), c.get("tip_link", "")) for c in g.findall("chain")),
            subgroups=tuple(s.get("name", "") for s in g.findall("group")),
        ))
    states = []
    for s in root.findall("group_state"):
        values = {}
        for j in s.findall("joint"):
            try:
                values[j.get("name", "")] = float(j.get("value", "nan").split()[0])
            except ValueError:
                continue
        states.append(SrdfState(s.get("name", ""), s.get("group"), values))
    effectors = tuple((e.get("parent_link", ""), e.get("parent_group") or e.get("group"))
                      for e in root.findall("end_effector"))
    disabled = tuple((d.get("link1", ""), d.get("link2", "")) for d in root.findall("disable_collisions"))
    return Srdf(tuple(groups), tuple(states), effectors, disabled)
