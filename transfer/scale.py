"""How big a robot is next to LittleDog: the factors that carry LittleDog's defaults to it.

    s = RobotScale.of(graph)             # length: leg / LittleDog's leg; mass: total mass / LittleDog's
    s.factor((1, 1))                     # a torque's factor: mass · length
    s.speed                              # sqrt(length): the same Froude number

The defaults of the project (DR ranges, boards, held-out targets, gaits) are written
for LittleDog; relative amounts (`*0.85`, `mode: scale`) carry over as they are, and
absolute amounts scale by their unit's (mass, length) exponents (`robots.params.KINDS`
`dims`): a 2 cm CoM offset is 2 cm × length, a 0.3 N·s push 0.3 N·s × mass, a 10 ms
delay stays 10 ms. Length is the legs' thigh plus shin (`robots.legs`),
or the nominal base height for a robot without legs the gait can read. The reference
quantities are LittleDog's own, computed from its shipped model, so every factor of
LittleDog is exactly 1 and its defaults are unchanged.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from robots.graph import BodyGraph

REFERENCE_ROBOT = "littledog"


@dataclass(frozen=True)
class RobotScale:
    """Length and mass of a robot over LittleDog's [-]."""

    length: float = 1.0
    mass: float = 1.0

    @staticmethod
    def of(graph: BodyGraph) -> RobotScale:
        ref = _size(REFERENCE_ROBOT)
        if graph.name == REFERENCE_ROBOT:
            return RobotScale()
        length, base_height, mass = _measure(graph)
        ratio = length / ref[0] if length is not None else base_height / ref[1]
        return RobotScale(ratio, mass / ref[2])

    @property
    def speed(self) -> float:
        """Factor of speeds (and of times): the square root of length's, the same Froude number."""
        return math.sqrt(self.length)

    def factor(self, dims: tuple[int, int]) -> float:
        """Factor of an absolute amount whose unit has (mass, length) exponents dims."""
        m, k = dims
        return self.mass**m * self.length**k


@functools.cache
def _size(name: str) -> tuple[float, float, float]:
    from robots.graph import load_robot

    length, base_height, mass = _measure(load_robot(name))
    assert length is not None
    return length, base_height, mass


def _measure(graph: BodyGraph) -> tuple[float | None, float, float]:
    """(leg length or None, nominal base height, total mass) of graph [m, m, kg]."""
    from robots.legs import LegError, Legs

    model = graph.compile()
    try:
        length: float | None = Legs.from_model(graph, model).leg_length_m
    except LegError:
        length = None
    return length, float(graph.meta.base_height_m), float(model.body_subtreemass[0])
