"""Terrain boards for the LittleDog classes, and the 1-D hopper's sine terrain.

    terrain = TerrainSpec("gap", height_cm=8.0, seed=3)   # other seeds: unseen "B" boards
    spec = mujoco.MjSpec.from_file("robot.xml")
    heights = add_terrain(spec, terrain)                   # geom "terrain": hfield or plane
    model = spec.compile()
    z_feet = height_at(heights, terrain, feet_xy[:, 0], feet_xy[:, 1])   # [m]

A board is centred on the world origin and spans x in [-Lx/2, Lx/2], y in [-Ly/2, Ly/2]
(`size_m = (Lx, Ly)`). The robot starts at `terrain.start_x` (0.5 m from the back edge,
x = -1.5 m on the default 4 x 2 m board) facing +x; everything behind
`terrain.course_start_x` (1 m from the back edge, x = -1.0 m by default) is flat at z = 0,
so a robot can stand there. Obstacles lie between that line and the front edge. Boards of
one class differ only by `seed`: develop on some seeds ("A" boards) and test on others
("B" boards).

`generate` returns heights[row, col] in metres, rows along +y and columns along +x, the
order of MuJoCo's hfield data (row 0 at y = -Ly/2, column 0 at x = -Lx/2). `add_to_spec`
places the hfield so that world height equals `heights` at every grid node: MuJoCo
normalizes hfield data to [0, 1], so the geom is lowered to min(heights) and the elevation
is max - min. Between nodes MuJoCo's surface is two triangles per cell, split along the
diagonal from (row, col) to (row + 1, col + 1); `height_at` interpolates on the same
triangles, so it agrees with ray casts and contacts exactly (a bilinear lookup is off by
up to 1.6 cm at the corners of rocks). Outside the board `height_at` returns the nearest
edge height, although MuJoCo has no ground there.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeAlias

import mujoco
import numpy as np

from robots.errors import UserError, did_you_mean

logger = logging.getLogger(__name__)

LITTLEDOG_EVAL_HEIGHTS_CM = (6.4, 8.0, 10.5, 11.7)
"""Maximum obstacle heights of the LittleDog evaluation boards [cm]."""

START_OFFSET_M = 0.5
"""Distance of the robot's start from the board's back edge (x = -Lx/2) [m]."""
FLAT_LENGTH_M = 1.0
"""Length of the flat start zone from the back edge [m]."""
BASE_DEPTH_M = 0.1
"""Depth of the solid box MuJoCo adds under the lowest point of an hfield [m]."""


class TerrainError(UserError, ValueError):
    """A bad terrain argument; a ValueError, and a one-line UserError for the CLI."""


@dataclass(frozen=True)
class TerrainSpec:
    """One terrain board; all of its randomness comes from `seed`."""

    kind: str
    """Board class, one of KINDS."""
    height_cm: float
    """Difficulty: maximum obstacle height (gap: depth; slope: total rise) [cm]."""
    seed: int
    """Seed of the placement and sizes of the obstacles."""
    size_m: tuple[float, float] = (4.0, 2.0)
    """(x length, y width) of the board [m]; the robot walks along +x."""
    resolution_m: float = 0.02
    """Grid spacing of the heightmap [m]; rounded so the grid spans the board exactly."""
    scale: float = 1.0
    """Geometric scale of the obstacles: the board is the scale-1 board of size size_m / scale
    and height height_cm / scale (same seed), stretched by scale in every direction, start
    and flat zone included; boards for a robot of another size are LittleDog's, similar."""

    def __post_init__(self) -> None:
        if self.kind not in _GENERATORS:
            raise TerrainError(
                f"unknown terrain kind {self.kind!r}{did_you_mean(self.kind, KINDS)}; "
                f"valid kinds: {', '.join(KINDS)}"
            )
        length, width = self.size_m
        if not self.scale > 0:
            raise TerrainError(f"scale={self.scale}: must be > 0 (1: LittleDog-sized obstacles)")
        if min(length, width) <= 0:
            raise TerrainError(f"size_m={self.size_m}: both (x length, y width) must be > 0 m")
        if length < (FLAT_LENGTH_M + 1.0) * self.scale:
            raise TerrainError(
                f"size_m={self.size_m}: x length must be >= {(FLAT_LENGTH_M + 1.0) * self.scale:g} m "
                f"({FLAT_LENGTH_M * self.scale:g} m flat start zone plus at least {self.scale:g} m of course)"
            )
        if not 0 < self.resolution_m <= min(length, width) / 4:
            raise TerrainError(
                f"resolution_m={self.resolution_m}: must be > 0 m and at most a quarter of "
                f"the board's smaller side ({min(length, width) / 4} m); 0.02 is typical"
            )
        if self.height_cm < 0 or (self.kind != "flat" and self.height_cm == 0):
            raise TerrainError(
                f"height_cm={self.height_cm}: must be > 0 for kind {self.kind!r} "
                "(use kind='flat' for level ground)"
            )

    @property
    def start_x(self) -> float:
        """Where the robot starts, on the flat zone [m]."""
        return -self.size_m[0] / 2 + START_OFFSET_M * self.scale

    @property
    def course_start_x(self) -> float:
        """Obstacles begin at this x; the board is flat behind it [m]."""
        return -self.size_m[0] / 2 + FLAT_LENGTH_M * self.scale

    @property
    def cross_distance_m(self) -> float:
        """Forward progress from the start to 10 cm (× scale) before the far edge: every obstacle crossed [m]."""
        return self.size_m[0] / 2 - 0.1 * self.scale - self.start_x

    @property
    def shape(self) -> tuple[int, int]:
        """(nrow, ncol) of the heightmap: rows along y, columns along x."""
        width, length = self.size_m[1], self.size_m[0]
        return round(width / self.resolution_m) + 1, round(length / self.resolution_m) + 1


Generator: TypeAlias = Callable[
    [np.random.Generator, np.ndarray, np.ndarray, float, float], np.ndarray
]
"""(rng, s, y, h, course_m) -> heights [m]. s: distance into the course along x (< 0 in the
start zone) [m], y [m], both (nrow, ncol); h: height_cm in metres; course_m: course length."""


def _flat(rng, s, y, h, course):
    return np.zeros_like(s)


def _rough(rng, s, y, h, course):
    sigma = 0.05 / (s[0, 1] - s[0, 0])  # 5 cm correlation length, in cells
    k = np.exp(-0.5 * (np.arange(-3 * int(sigma), 3 * int(sigma) + 1) / sigma) ** 2)
    z = rng.standard_normal(s.shape)
    for axis in (0, 1):
        z = np.apply_along_axis(np.convolve, axis, z, k / k.sum(), mode="same")
    z *= np.clip(s / 0.2, 0.0, 1.0)  # ease in over 20 cm
    return h * z / np.abs(z).max()


def _slope(rng, s, y, h, course):
    s0, run = rng.uniform(0.0, 0.2) * course, rng.uniform(0.35, 0.5) * course
    return h * np.clip((s - s0) / run, 0.0, 1.0)


def _steps(rng, s, y, h, course):
    n, s0 = int(rng.integers(3, 6)), rng.uniform(0.05, 0.2) * course
    widths = rng.uniform(0.25, 0.5, n)
    widths *= min(1.0, (0.8 * course - s0) / widths.sum())
    levels = rng.uniform(0.3, 1.0, n) * h  # up and down between levels
    levels[rng.integers(n)] = h
    edges = s0 + np.concatenate([[0.0], np.cumsum(widths[:-1])])
    return np.concatenate([[0.0], levels])[np.searchsorted(edges, s, side="right")]


def _stairs(rng, s, y, h, course):
    n, s0 = int(rng.integers(4, 7)), rng.uniform(0.05, 0.3)
    tread = min(rng.uniform(0.2, 0.35), (0.9 * course - s0) / n)
    return h / n * np.clip(np.floor((s - s0) / tread) + 1, 0, n)


def _gap(rng, s, y, h, course):
    width, centre = (1.25 * h + 0.04) * rng.uniform(0.9, 1.1), rng.uniform(0.3, 0.7) * course
    return np.where(np.abs(s - centre) <= width / 2, -h, 0.0)


def _barrier(rng, s, y, h, course):
    res = s[0, 1] - s[0, 0]  # at least two nodes wide, so coarse grids keep the bar
    thickness, centre = max(rng.uniform(0.04, 0.08), 2 * res), rng.uniform(0.3, 0.7) * course
    return np.where(np.abs(s - centre) <= thickness / 2, h, 0.0)


def _logs(rng, s, y, h, course):
    n = int(rng.integers(2, 4))
    radii = rng.uniform(0.7, 1.0, n) * h
    radii[0] = h
    centres = course * (np.arange(1, n + 1) / (n + 1)) + rng.uniform(-0.1, 0.1, n)
    yaws = rng.uniform(-0.25, 0.25, n)  # logs lie roughly along y
    z = np.zeros_like(s)
    for r, c, yaw in zip(radii, centres, yaws):
        d = (s - c) * math.cos(yaw) + y * math.sin(yaw)
        z = np.maximum(z, np.sqrt(np.clip(r**2 - d**2, 0.0, None)))
    return z


def _rocks(rng, s, y, h, course):
    half_width = y.max()
    n = int(25 * course * 2 * half_width)  # 25 rocks per square metre
    z = np.zeros_like(s)
    for i in range(n):
        cs, cy = rng.uniform(0.1, course), rng.uniform(-half_width, half_width)
        half, top = rng.uniform(0.03, 0.08), h if i == 0 else rng.uniform(0.2, 1.0) * h
        if rng.random() < 0.5:  # block
            rock = np.where((np.abs(s - cs) <= half) & (np.abs(y - cy) <= half), top, 0.0)
        else:  # rounded bump
            rock = top * np.exp(-0.5 * ((s - cs) ** 2 + (y - cy) ** 2) / (half / 2) ** 2)
        z = np.maximum(z, rock)
    return z


def _sine(rng, s, y, h, course):
    # the hopper's 1-D terrain (SEEDS.md): seed 0 is the nominal terrain, other seeds
    # draw its random family; scaled so that a1 + a2 = h (15 cm reproduces the seed)
    sine = SineTerrain() if rng.bit_generator.seed_seq.entropy == 0 else random_sine_params(rng)
    return sine(s + 0 * y) * (h / (sine.a1 + sine.a2))


_GENERATORS: dict[str, Generator] = {
    "flat": _flat,
    "rough": _rough,
    "slope": _slope,
    "steps": _steps,
    "stairs": _stairs,
    "gap": _gap,
    "barrier": _barrier,
    "logs": _logs,
    "rocks": _rocks,
    "sine": _sine,
}
KINDS = tuple(_GENERATORS)
"""Every terrain kind `TerrainSpec.kind` accepts."""
BOARD_CLASSES = ("rocks", "slope", "steps", "barrier", "logs", "gap")
"""The LittleDog board classes that these kinds model (evaluate each at every height)."""


def grid(terrain: TerrainSpec) -> tuple[np.ndarray, np.ndarray]:
    """World x and y [m] of the heightmap's nodes, each (nrow, ncol)."""
    (nrow, ncol), (length, width) = terrain.shape, terrain.size_m
    return np.meshgrid(
        np.linspace(-length / 2, length / 2, ncol), np.linspace(-width / 2, width / 2, nrow)
    )


def generate(terrain: TerrainSpec) -> np.ndarray:
    """Heights [m] of the board, (nrow, ncol), rows along y and columns along x."""
    x, y = grid(terrain)
    k = terrain.scale  # the scale-1 board's coordinates, then its heights stretched back
    s = (x - terrain.course_start_x) / k
    course = (terrain.size_m[0] - FLAT_LENGTH_M * k) / k
    rng = np.random.default_rng(terrain.seed)
    heights = _GENERATORS[terrain.kind](rng, s, y / k, terrain.height_cm / 100 / k, course) * k
    heights = np.where(s < 0, 0.0, heights).astype(np.float64)
    logger.debug("terrain %s: heights in [%.4f, %.4f] m", terrain, heights.min(), heights.max())
    return heights


def _check_heights(heights: np.ndarray, terrain: TerrainSpec) -> None:
    if heights.shape != terrain.shape:
        raise TerrainError(
            f"heights has shape {heights.shape} but {terrain} needs {terrain.shape} "
            "(nrow along y, ncol along x); pass generate(terrain)"
        )


def add_to_spec(
    spec: mujoco.MjSpec, heights: np.ndarray, terrain: TerrainSpec, name: str = "terrain"
) -> None:
    """Add an hfield asset `{name}_hfield` and a world geom `name` whose surface is `heights`.

    Raises:
        TerrainError (a ValueError): heights does not have terrain.shape.
    """
    _check_heights(heights, terrain)
    nrow, ncol = heights.shape
    low, high = float(heights.min()), float(heights.max())
    elevation = high - low if high > low else 1e-6  # MuJoCo requires a positive elevation
    spec.add_hfield(
        name=f"{name}_hfield",
        size=[terrain.size_m[0] / 2, terrain.size_m[1] / 2, elevation, BASE_DEPTH_M],
        nrow=nrow,
        ncol=ncol,
        userdata=((heights - low) / elevation).ravel().tolist(),
    )
    spec.worldbody.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_HFIELD,
        hfieldname=f"{name}_hfield",
        pos=[0.0, 0.0, low],
        condim=3,
    )


def flat_floor(spec: mujoco.MjSpec, name: str = "terrain") -> None:
    """Add an infinite plane geom `name` at z = 0: the cheap ground for flat terrain."""
    spec.worldbody.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05], condim=3
    )


def add_terrain(spec: mujoco.MjSpec, terrain: TerrainSpec, name: str = "terrain") -> np.ndarray:
    """Add the board as geom `name` (plane if flat, else hfield); return its heights [m]."""
    heights = generate(terrain)
    if terrain.kind == "flat":
        flat_floor(spec, name)
    else:
        add_to_spec(spec, heights, terrain, name)
    return heights


def height_at(
    heights: np.ndarray, terrain: TerrainSpec, x: np.ndarray, y: np.ndarray
) -> np.ndarray:
    """Terrain height [m] at world (x, y) [m], any broadcastable shapes, on MuJoCo's triangles."""
    _check_heights(heights, terrain)
    (nrow, ncol), (length, width) = heights.shape, terrain.size_m
    u = (np.asarray(x, dtype=float) + length / 2) * ((ncol - 1) / length)
    v = (np.asarray(y, dtype=float) + width / 2) * ((nrow - 1) / width)
    c = np.clip(np.floor(u), 0, ncol - 2).astype(int)
    r = np.clip(np.floor(v), 0, nrow - 2).astype(int)
    fu, fv = np.clip(u - c, 0.0, 1.0), np.clip(v - r, 0.0, 1.0)
    return triangle_height(heights[r, c], heights[r, c + 1], heights[r + 1, c], heights[r + 1, c + 1], fu, fv)


def triangle_height(h00, h01, h10, h11, fu: np.ndarray, fv: np.ndarray) -> np.ndarray:
    """Height inside a heightfield cell as MuJoCo collides with it, from its corners and (fu, fv) in [0, 1].

    h00 is the corner at (row r, column c), h01 at (r, c + 1), h10 at (r + 1, c); fu runs
    along the columns (x), fv along the rows (y). The cell is split along the
    (r, c)-(r+1, c+1) diagonal into two triangles; each is a plane through its corners.
    """
    lower = h00 + fu * (h01 - h00) + fv * (h11 - h01)
    upper = h00 + fv * (h10 - h00) + fu * (h11 - h10)
    return np.where(fu >= fv, lower, upper)


def sine_terrain(
    x: np.ndarray, a1: float = 0.10, a2: float = 0.05, w1: float = 4.0, w2: float = 1.3
) -> np.ndarray:
    """Hopper terrain h(x) = a1 sin(2πx/w1) + a2 sin(2πx/w2) [m]; a1, a2, w1, w2 in [m]."""
    x = np.asarray(x, dtype=float)
    return a1 * np.sin(2 * np.pi * x / w1) + a2 * np.sin(2 * np.pi * x / w2)


@dataclass(frozen=True)
class SineTerrain:
    """The hopper's terrain as a value; defaults are the nominal terrain."""

    a1: float = 0.10
    """Amplitude of the long wave [m]."""
    a2: float = 0.05
    """Amplitude of the short wave [m]."""
    w1: float = 4.0
    """Wavelength of the long wave [m]."""
    w2: float = 1.3
    """Wavelength of the short wave [m]."""

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Height [m] at horizontal position x [m]."""
        return sine_terrain(x, self.a1, self.a2, self.w1, self.w2)


def random_sine_params(rng: np.random.Generator) -> SineTerrain:
    """Random hopper terrain: a1 ~ U[0.05, 0.15], a2 ~ U[0.02, 0.08], w1 ~ U[3, 6], w2 ~ U[1, 2]."""
    return SineTerrain(
        a1=rng.uniform(0.05, 0.15),
        a2=rng.uniform(0.02, 0.08),
        w1=rng.uniform(3.0, 6.0),
        w2=rng.uniform(1.0, 2.0),
    )


def board(terrain: TerrainSpec | None):
    """A `robots.graph.GroundBuilder` for this board: adds it and returns the start x."""

    def build(spec: mujoco.MjSpec, name: str) -> float:
        if terrain is None or terrain.kind == "flat":
            flat_floor(spec, name)
            return 0.0
        add_terrain(spec, terrain, name)
        return terrain.start_x

    return build


def compile_world(graph, terrain: TerrainSpec | None = None) -> mujoco.MjModel:
    """graph's robot on this board (flat ground for None), with its nominal keyframe."""
    return graph.compile(board(terrain))
