"""Height scan: the terrain around the base on a yaw-aligned grid, as a perceptive policy sees it.

    grid = ScanGrid.for_leg(legs.leg_length_m)      # 17 x 11 points, sized by the leg
    scan = HeightScan(grid, leg_length_m, nominal_height_m)
    values = scan.observe(sim, base_pos, yaw)       # (n, 187) normalized heights, clipped to +-1

The grid is legged_gym's and Isaac Lab's for ANYmal (17 x 11 points, 0.1 m apart,
+-0.8 m along the base's heading, +-0.5 m across it), scaled by the robot's leg length
over ANYmal's (`ANYMAL_LEG_M`): LittleDog's 0.15 m leg gives 2.7 cm spacing over
+-21 x +-13 cm. Points follow the base's yaw, not its roll and pitch (a scan is a map
lookup around the base, as those anchors do it).

Each value is (base height - terrain height at the point - nominal base height) / leg
length, clipped to +-1: 0 on flat ground at the nominal height, positive over a hole,
negative in front of a step. The terrain height is read from the board exactly as
MuJoCo collides with it: the two triangles per heightfield cell
(`transfer.sim.Sim.ground_height`, vectorized over every environment's board); on a
plane it is 0. Every board here is a heightfield or a plane, so nothing is rasterized.

`points(base_xy, yaw)` gives the world (x, y) of every grid point, `heights(sim, ...)`
the terrain under them; `observe` the normalized values. A map error (the registration
error of a scanned map, `transfer.dr.ScanNoise`) moves the points the map is read at
and shifts the heights read, so the policy sees the terrain displaced.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ANYMAL_LEG_M = 0.564
"""ANYmal's leg (thigh + shank, `robots.legs`; example-robot-data's ANYmal B), which the anchors' grid is for."""
ANYMAL_GRID = (17, 11, 0.1)
"""(points along the heading, points across, spacing [m]) of legged_gym's and Isaac Lab's scan for ANYmal."""


@dataclass(frozen=True)
class ScanGrid:
    """A rectangular grid of nx x ny points, `spacing_m` apart, centred on the base."""

    nx: int = 17
    ny: int = 11
    spacing_m: float = 0.1

    def __post_init__(self) -> None:
        if self.nx < 1 or self.ny < 1 or not self.spacing_m > 0:
            raise ValueError(f"ScanGrid needs nx, ny >= 1 and spacing_m > 0, not {self}")

    @staticmethod
    def for_leg(leg_length_m: float) -> ScanGrid:
        """The anchors' grid for ANYmal, spacing scaled by leg_length_m / ANYMAL_LEG_M."""
        nx, ny, spacing = ANYMAL_GRID
        return ScanGrid(nx, ny, spacing * leg_length_m / ANYMAL_LEG_M)

    @property
    def size(self) -> int:
        return self.nx * self.ny

    @property
    def offsets(self) -> np.ndarray:
        """(P, 2) points in the base's yaw frame [m]: x (heading) varies slowest."""
        x = (np.arange(self.nx) - (self.nx - 1) / 2) * self.spacing_m
        y = (np.arange(self.ny) - (self.ny - 1) / 2) * self.spacing_m
        return np.stack(np.meshgrid(x, y, indexing="ij"), axis=-1).reshape(-1, 2)


class HeightScan:
    """The scan of one robot (see the module docstring)."""

    def __init__(self, grid: ScanGrid, leg_length_m: float, nominal_height_m: float):
        self.grid = grid
        self.leg_length_m = float(leg_length_m)
        self.nominal_height_m = float(nominal_height_m)
        self._offsets = grid.offsets

    @staticmethod
    def of(graph, model) -> HeightScan:
        """The scan of a legged robot: the anchors' grid at its leg length, around its nominal height."""
        from robots.errors import UserError
        from robots.legs import LegError, Legs

        try:
            leg = Legs.from_model(graph, model).leg_length_m
        except LegError as err:
            raise UserError(f"task.height_scan needs the robot's legs to size its grid: {err}") from None
        return HeightScan(ScanGrid.for_leg(leg), leg, float(graph.meta.base_height_m))

    @property
    def size(self) -> int:
        return self.grid.size

    def points(self, base_xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """(n, P, 2) world (x, y) of the grid around bases at base_xy (n, 2) headed yaw (n,)."""
        return np.stack(self._xy(base_xy, yaw), axis=-1)

    def heights(self, sim, base_xy: np.ndarray, yaw: np.ndarray, map_error: np.ndarray | None = None) -> np.ndarray:
        """(n, P) terrain height [m] under the grid, read from a map displaced by map_error.

        map_error (n, 4): (dx, dy, dz [m], dyaw [rad]) of the map against the terrain: the
        map's point p shows the terrain at R(-dyaw)(p - (dx, dy)), raised by dz.
        """
        return map_ground(sim, *self._xy(base_xy, yaw), map_error)

    def _xy(self, base_xy: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        ox, oy = self._offsets[:, 0][None], self._offsets[:, 1][None]
        return base_xy[:, :1] + c * ox - s * oy, base_xy[:, 1:2] + s * ox + c * oy

    def normalize(self, base_z: np.ndarray, ground: np.ndarray) -> np.ndarray:
        """(n, P) observation values from base heights (n,) and terrain heights (n, P)."""
        return np.clip((base_z[:, None] - ground - self.nominal_height_m) / self.leg_length_m, -1.0, 1.0)

    def observe(self, sim, base_pos: np.ndarray, yaw: np.ndarray, map_error: np.ndarray | None = None) -> np.ndarray:
        """(n, P) normalized scan of bases at base_pos (n, 3) headed yaw (n,)."""
        return self.normalize(base_pos[:, 2], self.heights(sim, base_pos[:, :2], yaw, map_error))


def map_ground(sim, x: np.ndarray, y: np.ndarray, map_error: np.ndarray | None = None,
               ids: np.ndarray | None = None) -> np.ndarray:
    """(n, P) terrain heights [m] a map displaced by map_error shows at world points x, y (n, P).

    map_error (n, 4): (dx, dy, dz [m], dyaw [rad]) of the map against the terrain: the map's
    point p shows the terrain at R(-dyaw)(p - (dx, dy)), raised by dz. Rows are environments
    (ids: those environments' rows, map_error for all of them).
    """
    if map_error is None:
        return sim.ground_height_rows(x, y, ids)
    error = map_error if ids is None else map_error[ids]
    c, s = np.cos(error[:, 3])[:, None], np.sin(error[:, 3])[:, None]
    x, y = x - error[:, :1], y - error[:, 1:2]
    return sim.ground_height_rows(c * x + s * y, -s * x + c * y, ids) + error[:, 2:3]
