"""The logs' Foxglove 3D channels (transfer.log_3d): decoded with Foxglove's own schemas.

A second of LittleDog trotting on a rocks board, heavier than nominal, is recorded as
`s2r rollout` records it. Its transforms must put every body where MuJoCo's kinematics
of the logged qpos, on the attached model, puts it; its scene must hold every body's
geoms and the board's surface at the heights the board was built from; the attached
model must load back to the model simulated (the Param change included); and the bulk
channel must be byte for byte the one a log without the 3D channels has.
"""

from __future__ import annotations

from collections import defaultdict

import mujoco
import numpy as np
import pytest
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf import descriptor_pool, message_factory
from google.protobuf.descriptor_pb2 import FileDescriptorSet
from mcap.reader import make_reader

from robots.graph import load_robot
from transfer.apps.log_info import summary
from transfer.controllers.trot import TrotController
from transfer.foxglove_scene import PLANE_HALF_M, body_entities
from transfer.log_3d import LAYOUT_GAP_M, MODEL_MEDIA_TYPE, SCENE_TOPIC, TF_TOPIC, read_models
from transfer.logs import LogWriter, read_log, write_log
from transfer.parameter_set import ParameterSet
from transfer.recorder import columns, episode_meta, record, with_touch_sensors
from transfer.rollouts import EpisodeMeta
from transfer.sim import Sim
from transfer.terrain import TerrainSpec, generate

BOARD = TerrainSpec("rocks", 6.4, 1000, size_m=(2.0, 1.0))
HEAVY = ParameterSet.from_dict({"body/trunk/mass": "*1.15"})


def rollout(path, boards=(BOARD,), seconds: float = 1.0, **options) -> list[Sim]:
    """One env per board, trotting for seconds, recorded into path; the Sims, for the truth."""
    graph = with_touch_sensors(load_robot("littledog"))
    sims = []
    with LogWriter(path, **options) as w:
        for k, board in enumerate(boards):
            sim = Sim(graph, 1, terrain=board, nthread=1, seed=k)
            sim.apply(HEAVY)
            ids = [w.begin_episode(episode_meta(sim, graph, "m", HEAVY.values, "t", "trot", 0, 0), {}, columns(sim.model))]
            record(sim, TrotController(graph, sim.model), int(round(seconds / sim.dt)), w, ids,
                   {"qpos_std": 0.0, "qvel_std": 0.0}, np.random.default_rng(0))
            sims.append(sim)
    return sims


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("fox") / "log.mcap"
    (sim,) = rollout(path)
    return path, sim


def messages(path, topic: str) -> list[tuple[int, bytes]]:
    with open(path, "rb") as f:
        return [(m.log_time, bytes(m.data)) for _, _, m in make_reader(f).iter_messages(topics=[topic])]


def body_names(model: mujoco.MjModel) -> list[str]:
    return [model.body(b).name for b in range(model.nbody)]


def test_the_schemas_decode_without_the_package(recorded):
    """Each protobuf channel's schema alone (a FileDescriptorSet, as Foxglove reads it) decodes its messages."""
    path, _ = recorded
    with open(path, "rb") as f:
        summary_ = make_reader(f).get_summary()
    assert summary_ is not None
    by_topic = {c.topic: c for c in summary_.channels.values()}
    for topic, name in ((TF_TOPIC, "foxglove.FrameTransforms"), (SCENE_TOPIC, "foxglove.SceneUpdate")):
        channel = by_topic[topic]
        schema = summary_.schemas[channel.schema_id]
        assert (channel.message_encoding, schema.encoding, schema.name) == ("protobuf", "protobuf", name)
        pool = descriptor_pool.DescriptorPool()
        for file in FileDescriptorSet.FromString(schema.data).file:  # imports come first
            pool.Add(file)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
        _, data = messages(path, topic)[0]
        assert cls.FromString(data).ListFields(), f"{topic}: nothing decoded"


def test_a_frame_per_body_where_mujoco_puts_it(recorded):
    path, sim = recorded
    log = read_log(path)
    (ep,) = log.episodes
    model = read_models(path)[0]
    tf = messages(path, TF_TOPIC)
    state = messages(path, "/s2r/ep0000/state")
    assert [t for t, _ in tf] == [t for t, _ in state]  # the view's rate and rows
    assert len(tf) == 50  # 1 s at 50 Hz
    frames = ["m0/world", *(f"ep0000/{n}" for n in body_names(model)[1:])]
    data = mujoco.MjData(model)
    rows = np.rint(ep.signals["time"] * 1e9).astype(np.int64)
    for t, raw in tf:
        msg = FrameTransforms.FromString(raw)
        assert [x.child_frame_id for x in msg.transforms] == frames
        assert [x.parent_frame_id for x in msg.transforms] == ["world"] + ["m0/world"] * (model.nbody - 1)
        assert all(x.timestamp.seconds * 10**9 + x.timestamp.nanos == t for x in msg.transforms)
        qpos = ep.signals["qpos"][np.flatnonzero(rows == t)[0]]
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        pos = np.array([[x.translation.x, x.translation.y, x.translation.z] for x in msg.transforms])
        quat = np.array([[x.rotation.w, x.rotation.x, x.rotation.y, x.rotation.z] for x in msg.transforms])
        np.testing.assert_array_equal(pos[1], qpos[:3])  # the trunk: the free joint, both float32
        np.testing.assert_allclose(pos[1:], data.xpos[1:], atol=2e-6)
        np.testing.assert_allclose(np.abs(np.sum(quat[1:] * data.xquat[1:], axis=1)), 1.0, atol=1e-6)
        np.testing.assert_array_equal(quat[0], [1, 0, 0, 0])
    trunk = [FrameTransforms.FromString(raw).transforms[1].translation.x for _, raw in tf]
    assert trunk[-1] - trunk[0] > 0.02, "the robot should walk forward"


def test_an_entity_per_body_with_its_geoms(recorded):
    path, sim = recorded
    model = sim.model
    updates = [SceneUpdate.FromString(raw) for _, raw in messages(path, SCENE_TOPIC)]
    entities = {e.id: e for u in updates for e in u.entities}
    frames = {0: "m0/world", **{b: f"ep0000/{n}" for b, n in enumerate(body_names(model)) if b}}
    assert set(entities) == set(frames.values())
    expect = {mujoco.mjtGeom.mjGEOM_BOX: (1, 0, 0, 0), mujoco.mjtGeom.mjGEOM_SPHERE: (0, 1, 0, 0),
              mujoco.mjtGeom.mjGEOM_CAPSULE: (0, 2, 1, 0), mujoco.mjtGeom.mjGEOM_HFIELD: (1, 0, 0, 1)}
    for b, frame in frames.items():
        e = entities[frame]
        assert e.frame_id == frame and e.frame_locked
        geoms = range(model.body_geomadr[b], model.body_geomadr[b] + model.body_geomnum[b])
        want = np.sum([expect[mujoco.mjtGeom(model.geom_type[g])] for g in geoms], axis=0)
        assert (len(e.cubes), len(e.spheres), len(e.cylinders), len(e.triangles)) == tuple(want), frame
    trunk = entities["ep0000/trunk"].cubes[0]
    np.testing.assert_allclose([trunk.size.x, trunk.size.y, trunk.size.z], 2 * model.geom("trunk_geom").size)
    # the board's surface: the heights it was generated from, node for node
    board = entities["m0/world"].triangles[0]
    heights = generate(BOARD)
    assert len(board.points) == heights.size and len(board.indices) == 6 * (heights.shape[0] - 1) * (heights.shape[1] - 1)
    z = np.array([p.z for p in board.points]) + board.pose.position.z
    np.testing.assert_allclose(z.reshape(heights.shape), heights, atol=1e-9)
    x = np.array([p.x for p in board.points]).reshape(heights.shape)
    np.testing.assert_allclose(x[0, [0, -1]], [-BOARD.size_m[0] / 2, BOARD.size_m[0] / 2])


def test_the_attached_model_is_the_one_simulated(recorded, tmp_path):
    path, sim = recorded
    simulated = sim.batch.get_model(0)
    with open(path, "rb") as f:
        reader = make_reader(f)
        attachments = list(reader.iter_attachments())
        meta = [m.metadata for m in reader.iter_metadata() if m.name == "s2r.model"]
    assert [(a.name, a.media_type) for a in attachments] == [("model0.mjb", MODEL_MEDIA_TYPE)]
    assert meta[0]["mujoco"] == mujoco.__version__ and meta[0]["episode"] == "0"
    model = read_models(path)[0]
    assert (model.nbody, model.ngeom, model.nq, model.nu) == (simulated.nbody, simulated.ngeom, simulated.nq, simulated.nu)
    np.testing.assert_array_equal(model.body_mass, simulated.body_mass)
    assert model.body("trunk").mass[0] == pytest.approx(1.15 * sim.nominal("body/trunk/mass").ravel()[0])
    np.testing.assert_array_equal(model.geom_size, simulated.geom_size)
    np.testing.assert_array_equal(model.hfield_data, simulated.hfield_data)
    np.testing.assert_array_equal(model.actuator_gainprm, simulated.actuator_gainprm)
    cut = tmp_path / "cut.mcap"  # a writer killed before the summary: the model is still there
    cut.write_bytes(path.read_bytes()[:-2000])
    np.testing.assert_array_equal(read_models(cut)[0].body_mass, simulated.body_mass)


def test_bulk_channel_unchanged_and_3d_switch(recorded, tmp_path):
    """foxglove_3d=False writes the old log: the same bulk bytes, no 3D topics, no attachments; both read."""
    path, _ = recorded
    off = tmp_path / "off.mcap"
    rollout(off, foxglove_3d=False)
    assert messages(off, "/s2r/ep0000/bulk") == messages(path, "/s2r/ep0000/bulk")
    old, new = read_log(off), read_log(path)
    assert not new.report.recovered
    for k, v in old.episodes[0].signals.items():
        np.testing.assert_array_equal(new.episodes[0].signals[k], v)
    assert TF_TOPIC not in old.report.topics and {TF_TOPIC, SCENE_TOPIC} <= set(new.report.topics)
    assert read_models(off) == {} and messages(off, TF_TOPIC) == []
    assert "no 3D scene" in summary(old) and f"3D scene on {SCENE_TOPIC} and {TF_TOPIC}" in summary(new)


def test_poses_must_fit_the_model(tmp_path, littledog):
    model = littledog.compile()
    with LogWriter(tmp_path / "bad.mcap") as w:
        ep = w.begin_episode(EpisodeMeta(robot="littledog"))
        w.add_model(ep, model)
        rows = {"time": np.zeros(2), "qpos": np.zeros((2, model.nq)), "qvel": np.zeros((2, model.nv)),
                "ctrl": np.zeros((2, model.nu))}
        with pytest.raises(ValueError, match=rf"poses \(2, 3, 7\) are not \(rows, nbody, 7\) = \(2, {model.nbody}, 7\)"):
            w.append(ep, rows, np.zeros((2, 3, 7)))


def test_boards_side_by_side_and_poses_from_qpos(recorded, tmp_path):
    """Two boards get two models laid out along +y; write_log draws a converted log from its qpos alone."""
    path = tmp_path / "two.mcap"
    other = TerrainSpec("steps", 8.0, 1020, size_m=(2.0, 1.4))
    sims = rollout(path, boards=(BOARD, other), seconds=0.2)
    models = read_models(path)
    np.testing.assert_array_equal(models[1].hfield_data, sims[1].model.hfield_data)
    first = FrameTransforms.FromString(messages(path, TF_TOPIC)[-1][1])
    assert first.transforms[0].child_frame_id == "m1/world" and first.transforms[1].child_frame_id == "ep0001/trunk"
    assert first.transforms[0].translation.y == pytest.approx(BOARD.size_m[1] / 2 + LAYOUT_GAP_M + other.size_m[1] / 2)
    # a log converted from elsewhere: episodes and models only, poses from qpos by kinematics
    recorded_path, sim = recorded
    ep = read_log(recorded_path).episodes[0]
    converted = write_log(tmp_path / "converted.mcap", [ep], models=[sim.batch.get_model(0)])
    poses: dict[str, list] = defaultdict(list)
    for source in (recorded_path, converted):
        for _, raw in messages(source, TF_TOPIC):
            poses[str(source)].append([[x.translation.x, x.translation.y, x.translation.z]
                                       for x in FrameTransforms.FromString(raw).transforms])
    np.testing.assert_allclose(poses[str(converted)], poses[str(recorded_path)], atol=2e-6)


SHAPES_XML = """
<mujoco>
  <asset>
    <mesh name="tet" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/>
  </asset>
  <worldbody>
    <geom type="plane" size="0 0 0.1"/>
    <body name="b" pos="0 0 1">
      <freejoint/>
      <geom type="ellipsoid" size="0.1 0.2 0.3"/>
      <geom type="cylinder" size="0.05 0.2"/>
      <geom type="mesh" mesh="tet"/>
      <geom type="box" size="0.1 0.1 0.1" group="3"/>
      <geom type="sphere" size="0.1" rgba="1 0 0 0"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_every_geom_kind_and_only_visible_geoms():
    """Ellipsoid, cylinder, mesh and plane drawn; a group-3 (collision) geom and a transparent one not."""
    model = mujoco.MjModel.from_xml_string(SHAPES_XML)
    world, body = body_entities(model, range(model.nbody), lambda b: f"f{b}")
    assert (len(world.cubes), len(world.triangles)) == (1, 0)
    assert world.cubes[0].size.x == world.cubes[0].size.y == 2 * PLANE_HALF_M and world.cubes[0].pose.position.z < 0
    assert (len(body.cubes), len(body.spheres), len(body.cylinders), len(body.triangles)) == (0, 1, 1, 1)
    np.testing.assert_allclose([body.spheres[0].size.x, body.spheres[0].size.y, body.spheres[0].size.z], [0.2, 0.4, 0.6])
    np.testing.assert_allclose([body.cylinders[0].size.x, body.cylinders[0].size.z], [0.1, 0.4])
    mesh = body.triangles[0]
    assert len(mesh.points) == model.mesh_vertnum[0] and len(mesh.indices) == 3 * model.mesh_facenum[0]
    np.testing.assert_allclose([[p.x, p.y, p.z] for p in mesh.points], model.mesh_vert, atol=1e-6)


def test_frame_encoder_writes_what_protobuf_serializes():
    from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform

    from transfer.log_3d import FrameEncoder

    rng = np.random.default_rng(3)
    parents, children = ["world", "m0/world", "m0/world"], ["m0/world", "ep0000/trunk", "ep0000/FL_hip"]
    # timestamps whose varints differ in length (seconds 1 to 3 bytes, nanos 1 to 5), all non-zero:
    # proto3 leaves zero fields out, the encoder writes every field
    ns = np.array([1_000_000_001, 130 * 10**9 + 5, 20_000 * 10**9 + 999_999_999, 7 * 10**9 + 300])
    poses = rng.uniform(0.1, 1.0, (len(ns), 3, 7))
    encoded = FrameEncoder(parents, children).encode(ns, poses)
    for t, pose, data in zip(ns.tolist(), poses, encoded):
        msg = FrameTransforms()
        for p, c, (x, y, z, qw, qx, qy, qz) in zip(parents, children, pose):
            f = FrameTransform(parent_frame_id=p, child_frame_id=c)
            f.timestamp.seconds, f.timestamp.nanos = divmod(t, 10**9)
            f.translation.x, f.translation.y, f.translation.z = x, y, z
            f.rotation.x, f.rotation.y, f.rotation.z, f.rotation.w = qx, qy, qz, qw
            msg.transforms.append(f)
        assert data == msg.SerializeToString()


def test_parallel_episodes_share_a_message_per_row(tmp_path):
    """A Sim's environments, recorded together, write one FrameTransforms per row: every episode's bodies, in order."""
    path = tmp_path / "three.mcap"
    graph = with_touch_sensors(load_robot("littledog"))
    sim = Sim(graph, 3, terrain=BOARD, nthread=1, seed=0)
    with LogWriter(path) as w:
        ids = [w.begin_episode(episode_meta(sim, graph, "m", {}, "t", "trot", 0, e), {}, columns(sim.model))
               for e in range(3)]
        record(sim, TrotController(graph, sim.model), int(round(0.5 / sim.dt)), w, ids,
               {"qpos_std": 0.0, "qvel_std": 0.0}, np.random.default_rng(0))
    tf = messages(path, TF_TOPIC)
    assert [t for t, _ in tf] == [t for t, _ in messages(path, "/s2r/ep0002/state")]  # one message per view row
    names = body_names(sim.model)
    frames = [f for e in range(3) for f in ("m0/world", *(f"ep{e:04d}/{n}" for n in names[1:]))]
    log = read_log(path)
    for t, raw in tf:
        msg = FrameTransforms.FromString(raw)
        assert [x.child_frame_id for x in msg.transforms] == frames
        for e, ep in enumerate(log.episodes):  # each episode's trunk at its own logged base position
            row = np.flatnonzero(np.rint(ep.signals["time"] * 1e9).astype(np.int64) == t)[0]
            trunk = msg.transforms[e * sim.model.nbody + 1].translation
            np.testing.assert_array_equal([trunk.x, trunk.y, trunk.z], ep.signals["qpos"][row, :3])
