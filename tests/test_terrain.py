"""Terrain boards: shapes, seeds, and that MuJoCo sees exactly the heights we generate."""

import mujoco
import numpy as np
import pytest

from transfer.terrain import (
    BOARD_CLASSES,
    KINDS,
    LITTLEDOG_EVAL_HEIGHTS_CM,
    SineTerrain,
    TerrainSpec,
    add_terrain,
    add_to_spec,
    generate,
    grid,
    height_at,
    random_sine_params,
    sine_terrain,
)

OBSTACLE_KINDS = [k for k in KINDS if k != "flat"]


def _compile(terrain, extra_xml=""):
    spec = mujoco.MjSpec.from_string(f"<mujoco><worldbody>{extra_xml}</worldbody></mujoco>")
    heights = add_terrain(spec, terrain)
    model = spec.compile()
    return model, mujoco.MjData(model), heights


@pytest.mark.parametrize("kind", KINDS)
def test_heights_bounded_by_difficulty(kind):
    for height_cm in LITTLEDOG_EVAL_HEIGHTS_CM:
        for seed in range(3):
            terrain = TerrainSpec(kind, height_cm, seed)
            heights = generate(terrain)
            assert heights.shape == terrain.shape
            assert np.isfinite(heights).all()
            peak = np.abs(heights).max()
            if kind == "flat":
                assert peak == 0.0
            else:
                assert 0.5 * height_cm / 100 <= peak <= 1.05 * height_cm / 100, (height_cm, seed)


@pytest.mark.parametrize("kind", KINDS)
def test_seed_decides_the_board(kind):
    a = generate(TerrainSpec(kind, 8.0, seed=1))
    np.testing.assert_array_equal(a, generate(TerrainSpec(kind, 8.0, seed=1)))
    if kind != "flat":
        assert not np.array_equal(a, generate(TerrainSpec(kind, 8.0, seed=2)))


@pytest.mark.parametrize("kind", KINDS)
def test_start_area_is_flat(kind):
    terrain = TerrainSpec(kind, 11.7, seed=4)
    heights = generate(terrain)
    x, _ = grid(terrain)
    assert terrain.start_x == -1.5 and terrain.course_start_x == -1.0
    assert np.all(heights[x < terrain.course_start_x] == 0.0)
    if kind != "flat":  # the course is not
        assert np.any(heights[x > terrain.course_start_x] != 0.0)


def test_rows_run_along_y_and_columns_along_x():
    terrain = TerrainSpec("slope", 10.0, seed=0)
    heights = generate(terrain)
    assert heights.shape == (101, 201)
    assert np.all(np.diff(heights, axis=1) >= 0)  # rises along +x
    assert np.all(heights == heights[:1])  # constant along y


@pytest.mark.parametrize("kind", KINDS)
def test_ray_cast_hits_height_at(kind):
    terrain = TerrainSpec(kind, 10.5, seed=7)
    model, data, heights = _compile(terrain)
    mujoco.mj_forward(model, data)
    geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "terrain")
    rng = np.random.default_rng(0)
    xs = np.concatenate([rng.uniform(-1.9, 1.9, 40), [-1.5, 0.37, 1.21]])
    ys = np.concatenate([rng.uniform(-0.9, 0.9, 40), [0.0, -0.63, 0.48]])
    expected = height_at(heights, terrain, xs, ys)
    hit = np.zeros(1, np.int32)
    for x, y, z in zip(xs, ys, expected):
        dist = mujoco.mj_ray(
            model, data, np.array([x, y, 1.0]), np.array([0, 0, -1.0]), None, 1, -1, hit
        )
        assert hit[0] == geom
        assert abs((1.0 - dist) - z) < 1e-3, (x, y)


def test_height_at_hits_grid_nodes_and_clamps_outside():
    terrain = TerrainSpec("rocks", 8.0, seed=0)
    heights = generate(terrain)
    x, y = grid(terrain)
    np.testing.assert_allclose(height_at(heights, terrain, x, y), heights, atol=1e-12)
    assert height_at(heights, terrain, 5.0, 5.0) == pytest.approx(heights[-1, -1], abs=1e-12)


def _rest_height(terrain, x):
    ball = f'<body pos="{x} 0 0.15"><freejoint/><geom type="sphere" size="0.02"/></body>'
    model, data, heights = _compile(terrain, ball)
    for _ in range(750):  # 1.5 s
        mujoco.mj_step(model, data)
    assert np.abs(data.qvel).max() < 1e-2
    return data.qpos[2], heights


def test_ball_rests_in_gap_and_on_step():
    gap = TerrainSpec("gap", 8.0, seed=3)
    x, _ = grid(gap)
    trench = x[0, generate(gap)[0] < 0]
    z, _ = _rest_height(gap, trench.mean())
    assert z == pytest.approx(-0.08 + 0.02, abs=2e-3)

    steps = TerrainSpec("steps", 8.0, seed=3)
    top = x[0, generate(steps)[0] == 0.08]
    z, _ = _rest_height(steps, top.mean())
    assert z == pytest.approx(0.08 + 0.02, abs=2e-3)


def test_errors_say_what_to_fix():
    with pytest.raises(ValueError, match="unknown terrain kind 'rocsk'.*did you mean 'rocks'"):
        TerrainSpec("rocsk", 8.0, 0)
    with pytest.raises(ValueError, match="valid kinds: flat, rough"):
        TerrainSpec("grass", 8.0, 0)
    with pytest.raises(ValueError, match=r"size_m=\(0.0, 2.0\).*> 0 m"):
        TerrainSpec("gap", 8.0, 0, size_m=(0.0, 2.0))
    with pytest.raises(ValueError, match="resolution_m=0.*must be > 0"):
        TerrainSpec("gap", 8.0, 0, resolution_m=0.0)
    with pytest.raises(ValueError, match="height_cm=0.*kind='flat'"):
        TerrainSpec("gap", 0.0, 0)
    terrain = TerrainSpec("gap", 8.0, 0)
    with pytest.raises(ValueError, match=r"shape \(3, 3\).*pass generate\(terrain\)"):
        add_to_spec(mujoco.MjSpec(), np.zeros((3, 3)), terrain)


def test_constants():
    assert set(BOARD_CLASSES) <= set(KINDS)
    assert LITTLEDOG_EVAL_HEIGHTS_CM == (6.4, 8.0, 10.5, 11.7)


def test_sine_terrain():
    x = np.array([0.0, 1.0, 0.325])
    expected = 0.10 * np.sin(2 * np.pi * x / 4.0) + 0.05 * np.sin(2 * np.pi * x / 1.3)
    np.testing.assert_allclose(sine_terrain(x), expected)
    np.testing.assert_allclose(SineTerrain()(x), expected)
    draws = [random_sine_params(np.random.default_rng(i)) for i in range(200)]
    for field, lo, hi in [("a1", 0.05, 0.15), ("a2", 0.02, 0.08), ("w1", 3, 6), ("w2", 1, 2)]:
        values = np.array([getattr(d, field) for d in draws])
        assert values.min() >= lo and values.max() <= hi and values.std() > 0
    assert random_sine_params(np.random.default_rng(5)) == random_sine_params(
        np.random.default_rng(5)
    )
