"""Rollout logs (transfer.logs): exact round trips; files cut at every kind of point,
killed writers and corrupted chunks give back every complete chunk and say what they
lost; foreign files and bad input are one-line errors; the excitation's signals; and
`s2r rollout` / `s2r log info` as a user runs them.

The chunk contents that cuts are checked against come from `mcap`'s own reader, not
from the reader under test.
"""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pool, message_factory
from google.protobuf.descriptor_pb2 import FileDescriptorSet
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk

from robots.errors import UserError
from transfer.excitation import ExcitationController, fixed_base
from transfer.log_view import field_names
from transfer.logs import LogWriter, read_log, write_log
from transfer.rollouts import Episode, EpisodeMeta

ROOT = Path(__file__).resolve().parents[1]
QPOS = ["root.x", "root.y", "root.z", "root.qw", "root.qx", "root.qy", "root.qz"] + [f"j{i}" for i in range(12)]


def episodes(n: int = 3, rows: int = 350, seed: int = 0) -> list[Episode]:
    """Littledog-shaped episodes of smooth random signals (different lengths)."""
    rng = np.random.default_rng(seed)
    out = []
    for e in range(n):
        t = rows + 17 * e
        sig = {"time": np.arange(t) * 0.01, "qpos": np.cumsum(rng.normal(size=(t, 19)), 0) * 0.01,
               "qvel": rng.normal(size=(t, 18)), "ctrl": rng.normal(size=(t, 12)),
               "actuator_force": rng.normal(size=(t, 12)), "contacts": rng.integers(0, 2, (t, 4)).astype(np.uint8)}
        meta = EpisodeMeta(robot="littledog", controller="test", seed=e, params={"body/trunk/mass": [2.3]},
                           target=f"t/m{e}", joint_names=("root",), feet=("FL", "FR", "HL", "HR"))
        out.append(Episode(meta, sig))
    return out


def same(ep: Episode, ref: Episode, rows: slice = slice(None)) -> bool:
    """ep holds exactly ref's rows (cast to the stored dtype)."""
    return set(ep.signals) == set(ref.signals) and all(
        np.array_equal(ep.signals[k], ref.signals[k][rows].astype(ep.signals[k].dtype)) for k in ref.signals)


def chunk_table(path: Path) -> list[tuple[int, int, dict[int, int]]]:
    """Per chunk, from mcap's reader: (start offset, end offset, {episode: rows in it})."""
    data = path.read_bytes()
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    topics = {c.id: c.topic for c in summary.channels.values()}
    table = []
    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        body = data[ci.chunk_start_offset + 9 : ci.chunk_start_offset + ci.chunk_length]
        rows: dict[int, int] = {}
        for rec in breakup_chunk(Chunk.read(ReadDataStream(io.BytesIO(body)))):
            if isinstance(rec, Message) and topics[rec.channel_id].endswith("/bulk"):
                ep = int(topics[rec.channel_id].split("/")[2][2:])
                rows[ep] = rows.get(ep, 0) + int(np.frombuffer(rec.data, "<u4", 1, 8)[0])
        table.append((ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length, rows))
    return table


def test_round_trip_is_exact_and_keeps_meta(tmp_path):
    eps = episodes()
    path = write_log(tmp_path / "a.mcap", eps, recording=[{"noise": {"qpos_std": 0.01}}] * 3,
                     columns=[{"qpos": QPOS}] * 3)
    log = read_log(path, robot="littledog", require=["actuator_force", "contacts"])
    assert not log.report.recovered and log.report.complete and log.report.notes == ()
    assert len(log.episodes) == 3
    for ep, ref, info in zip(log.episodes, eps, log.info):
        assert same(ep, ref) and ep.meta == ref.meta
        assert ep.signals["qpos"].dtype == np.float32 and ep.signals["time"].dtype == np.float64
        assert info.columns["qpos"] == QPOS and info.recording["noise"] == {"qpos_std": 0.01}
    assert sorted(read_log(path, signals=["contacts"]).episodes[0].signals) == ["contacts", "ctrl", "qpos", "qvel", "time"]


def test_files_written_are_valid_mcap_with_foxglove_channels(tmp_path):
    path = write_log(tmp_path / "a.mcap", episodes(1), columns=[{"qpos": QPOS}])
    with path.open("rb") as f:
        messages = list(make_reader(f, validate_crcs=True).iter_messages(topics=["/s2r/ep0000/state"]))
    assert {(s.name, s.encoding, ch.message_encoding) for s, ch, _ in messages} == {("s2r.State", "protobuf", "protobuf")}
    assert len(messages) == 175  # 350 rows at 100 Hz, viewed at 50 Hz
    pool = descriptor_pool.DescriptorPool()
    for file in FileDescriptorSet.FromString(messages[0][0].data).file:
        pool.Add(file)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("s2r.State"))
    ref = episodes(1)[0].signals
    for k in (0, 1, 174):
        state = cls.FromString(messages[k][2].data)
        row = 2 * k
        assert state.t == ref["time"][row] and messages[k][2].log_time == round(ref["time"][row] * 1e9)
        # the bulk channel's float32 values, exactly
        assert state.q.j0 == np.float32(ref["qpos"][row, 7]) and state.base.z == np.float32(ref["qpos"][row, 2])
        assert state.contact.contacts_1_ == ref["contacts"][row, 1]
    fields = {f.name for f in pool.FindMessageTypeByName("s2r.State.Q").fields}
    assert fields == set(QPOS[7:]) and "root_x" not in fields


def test_view_field_names_are_protobuf_identifiers():
    assert field_names(["FL_knee", "qpos[3]", "3rd", "a.b", "a_b", ""]) == ["FL_knee", "qpos_3_", "c_3rd", "a_b", "a_b_2", "c_"]


def test_view_messages_carry_nan_and_zero(tmp_path):
    eps = episodes(1)
    eps[0].signals["qpos"][4, 8] = np.nan
    eps[0].signals["qpos"][4, 9] = 0.0
    path = write_log(tmp_path / "a.mcap", eps, columns=[{"qpos": QPOS}])
    with path.open("rb") as f:
        (schema, _, msg), = [m for m in make_reader(f).iter_messages(topics=["/s2r/ep0000/state"]) if m[2].log_time == round(eps[0].signals["time"][4] * 1e9)]
    pool = descriptor_pool.DescriptorPool()
    for file in FileDescriptorSet.FromString(schema.data).file:
        pool.Add(file)
    state = message_factory.GetMessageClass(pool.FindMessageTypeByName("s2r.State")).FromString(msg.data)
    assert np.isnan(state.q.j1) and state.q.j2 == 0.0 and state.HasField("ctrl")


def test_file_cut_inside_its_header_is_a_clear_error(tmp_path):
    path = write_log(tmp_path / "a.mcap", episodes(1))
    (tmp_path / "cut.mcap").write_bytes(path.read_bytes()[:20])
    with pytest.raises(UserError, match=r"it is cut off at byte 8 of 20"):
        read_log(tmp_path / "cut.mcap")


@pytest.mark.parametrize("where", ["header", "mid_first", "boundary", "boundary-1", "mid_later", "summary", "last_byte"])
def test_cut_file_gives_back_every_complete_chunk_exactly(tmp_path, where):
    eps = episodes()
    path = write_log(tmp_path / "a.mcap", eps)
    table = chunk_table(path)
    size = path.stat().st_size
    cut = {"header": 60, "mid_first": (table[0][0] + table[0][1]) // 2, "boundary": table[4][1],
           "boundary-1": table[4][1] - 1, "mid_later": (table[7][0] + table[7][1]) // 2,
           "summary": table[-1][1] + 30, "last_byte": size - 1}[where]
    cut_path = tmp_path / "cut.mcap"
    cut_path.write_bytes(path.read_bytes()[:cut])
    with pytest.raises(McapError):  # the seeking reader, for contrast, reads nothing
        with cut_path.open("rb") as f:
            list(make_reader(f).iter_messages())
    log = read_log(cut_path)
    complete = [rows for start, end, rows in table if end <= cut]
    expected = {e: sum(r.get(e, 0) for r in complete) for e in range(3)}
    got = {i.index: ep for ep, i in zip(log.episodes, log.info)}
    assert sorted(got) == [e for e in range(3) if expected[e]]
    for e, ep in got.items():
        assert ep.steps == expected[e] and same(ep, eps[e], slice(0, expected[e]))
    assert log.report.recovered and not log.report.complete and log.report.chunks_read == len(complete)
    assert f"file cut off at byte {log.report.bytes_read} of {cut}" in log.report.message


def test_killed_writer_loses_at_most_the_block_being_filled(tmp_path):
    path = tmp_path / "killed.mcap"
    code = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(ROOT)!r}); sys.path.insert(0, {str(ROOT / 'tests')!r})
        from test_logs import episodes
        from transfer.logs import LogWriter
        ep = episodes(1)[0]
        w = LogWriter({str(path)!r}, flush_every_s=1.0)
        k = w.begin_episode(ep.meta)
        for i in range(350):
            w.append(k, {{n: v[i : i + 1] for n, v in ep.signals.items()}})
        print("ready", flush=True)
        time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    log = read_log(path)
    (ep,) = log.episodes
    assert ep.steps == 300 and same(ep, episodes(1)[0], slice(0, 300))  # 3 whole 1-s blocks; 50 rows lost
    assert "300 rows recovered; the recording never ended it" in log.report.message


@pytest.mark.parametrize("compression", ["none", "zstd", "lz4"])
def test_corrupt_chunk_is_detected_skipped_and_reported(tmp_path, compression):
    eps = episodes()
    path = write_log(tmp_path / "a.mcap", eps, compression=compression, view_hz=0)
    table = chunk_table(path)
    with_rows = [c for c in table if c[2]]
    start, end, rows = with_rows[len(with_rows) // 2]  # a block in the middle of episode 1
    (victim,) = rows
    data = bytearray(path.read_bytes())
    data[(start + end) // 2 : (start + end) // 2 + 8] = b"\xff" * 8
    path.write_bytes(bytes(data))
    log = read_log(path)
    (bad,) = log.report.bad_records
    assert bad.offset == start and bad.kind == "chunk"
    assert "CRC mismatch" in bad.reason if compression == "none" else bad.reason
    assert log.report.recovered and log.report.complete
    before = sum(r.get(victim, 0) for s, e, r in table if e <= start)
    parts = [ep for ep, i in zip(log.episodes, log.info) if i.index == victim]
    assert [i.first_row for i in log.info if i.index == victim] == [0, before + rows[victim]]
    assert same(parts[0], eps[victim], slice(0, before))
    assert same(parts[1], eps[victim], slice(before + rows[victim], None))
    assert f"rows {before}-{before + rows[victim] - 1} lost; returned as 2 episodes" in log.report.message
    assert all(same(ep, eps[i.index]) for ep, i in zip(log.episodes, log.info) if i.index != victim)


def write_foreign(path: Path) -> Path:
    """An MCAP file of another program, written with the plain mcap writer."""
    from mcap.writer import Writer

    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("Temp", "jsonschema", b'{"type": "object"}')
        cid = w.register_channel("/temperature", "json", sid)
        w.add_message(cid, log_time=1, publish_time=1, data=b'{"c": 21.5}')
        w.finish()
    return path


def test_foreign_and_broken_files_are_one_line_errors(tmp_path):
    foreign = write_foreign(tmp_path / "foreign.mcap")
    with pytest.raises(UserError, match=r"not a sim2real-transfer log \(no s2r channels; its topics: /temperature"):
        read_log(foreign)
    text = tmp_path / "notes.mcap"
    text.write_text("hello\n")
    with pytest.raises(UserError, match="not an MCAP file"):
        read_log(text)
    with pytest.raises(UserError, match="no such file"):
        read_log(tmp_path / "missing.mcap")


def test_another_robot_and_missing_signals_are_one_line_errors(tmp_path):
    path = write_log(tmp_path / "a.mcap", episodes(1))
    with pytest.raises(UserError, match=r"a\.mcap: a log of littledog, not hopper; record one of hopper"):
        read_log(path, robot="hopper")
    with pytest.raises(UserError, match=r"episode 0 \(t/m0\) has no sensordata; it has time, qpos, qvel, ctrl"):
        read_log(path, require=["sensordata"])
    ep = episodes(1)[0]
    with pytest.raises(ValueError, match=r"missing signals \['ctrl'\]"):
        with LogWriter(tmp_path / "b.mcap") as w:
            w.append(w.begin_episode(ep.meta), {k: v for k, v in ep.signals.items() if k != "ctrl"})


def test_multisine_and_chirp_stay_in_amplitude_and_band(littledog):
    model = littledog.compile()
    t = np.arange(1000, 2000) * 0.01  # one 10 s period, after the ramp
    for kind in ("multisine", "chirp"):
        exc = ExcitationController(littledog, model, signal=kind, amplitude_rad=0.1, band_hz=(0.5, 5.0), seed=3)
        x = np.stack([exc.excitation(np.full(4, ti)) for ti in t])  # (T, env, nu)
        assert 0.09 < np.abs(x).max() <= 0.1002
        power = np.abs(np.fft.rfft(x, axis=0)) ** 2
        f = np.fft.rfftfreq(len(t), 0.01)
        inside = power[(f >= 0.45) & (f <= 5.05)].sum() / power.sum()
        assert inside > (0.999 if kind == "multisine" else 0.9)
        again = ExcitationController(littledog, model, signal=kind, amplitude_rad=0.1, seed=3)
        assert np.array_equal(again.excitation(np.full(2, 12.3)), x[230, :2])  # env e: same signal for any n
        assert not np.allclose(x[:, 0], x[:, 1])
    with pytest.raises(UserError, match=r"band_hz \[1.0, 80.0\]: need 0 < low < high < 50 Hz"):
        ExcitationController(littledog, model, band_hz=(1.0, 80.0))


def test_record_logs_truth_noise_and_contacts(littledog, tmp_path):
    from transfer.recorder import columns, episode_meta, label, record, with_touch_sensors
    from transfer.sim import Sim
    from transfer.targets import Target

    target = Target.from_config({"name": "t", "robot": "littledog", "members": {"slow": {"set": {"actuator/.*/delay": 0.02}}}})
    runs = {}
    for std in (0.0, 0.01):
        graph = with_touch_sensors(littledog)
        sim = Sim(graph, 2, nthread=1, seed=0)
        sim.apply(target.members[0].pset)
        exc = ExcitationController(graph, sim.model, amplitude_rad=0.05)
        with LogWriter(tmp_path / f"{std}.mcap") as w:
            member = target.members[0]
            ids = [w.begin_episode(episode_meta(sim, graph, member.name, member.values, target.name, label(exc), 0, e),
                                   {}, columns(sim.model)) for e in range(2)]
            record(sim, exc, 50, w, ids, {"qpos_std": std, "qvel_std": 0.0}, np.random.default_rng(0))
        runs[std] = read_log(tmp_path / f"{std}.mcap", robot="littledog", require=["contacts", "sensordata"])
    clean, noisy = runs[0.0].episodes[0], runs[0.01].episodes[0]
    assert clean.meta.params == {"actuator/.*/delay": [0.02] * 12}
    assert clean.meta.controller.startswith("excite/multisine/standing/0.05rad")
    assert clean.steps == 50 and clean.signals["contacts"][30:].all()  # standing, once settled: four feet down
    assert np.allclose(clean.signals["sensordata"][30:].sum(1), 3.0 * 9.81, rtol=0.1)  # touch forces carry the weight
    assert 0.007 < np.std(noisy.signals["qpos"][:, 7:] - clean.signals["qpos"][:, 7:]) < 0.013
    assert np.allclose(np.linalg.norm(noisy.signals["qpos"][:, 3:7], axis=1), 1.0, atol=1e-6)
    assert np.array_equal(noisy.signals["qvel"], clean.signals["qvel"])


def test_fixed_base_hangs_the_trunk_still(littledog):
    from transfer.sim import Sim

    graph = fixed_base(littledog)
    sim = Sim(graph, 1, nthread=1)
    assert sim.model.nq == 12 and "root" not in [sim.model.joint(j).name for j in range(sim.model.njnt)]
    exc = ExcitationController(graph, sim.model, amplitude_rad=0.3, base="fixed")
    xpos = sim.batch.bind("xpos")
    for _ in range(100):
        sim.step(exc(sim.time, sim.qpos, sim.qvel))
    assert np.allclose(xpos[0, sim.model.body("trunk").id], [0, 0, 0.434])
    assert np.ptp(sim.qpos[0]) > 0.1  # the legs did move


def s2r(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "S2R_ROBOTS": str(cwd / "user_robots")}
    return subprocess.run([sys.executable, "-m", "transfer.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_rollout_then_log_info_on_good_cut_and_foreign_files(tmp_path):
    r = s2r("rollout", "robot=littledog", "controller=excite", "target=littledog_actuators", "member=delay_20ms",
            "episodes=2", "duration_s=3", "out=roll.mcap", f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    good = s2r("log", "info", "roll.mcap", cwd=tmp_path)
    assert good.returncode == 0, good.stderr
    assert "complete" in good.stdout and "robot:     littledog" in good.stdout
    assert "episodes:  2, 6.0 s in all (3.00 s each), 600 steps at 100 Hz" in good.stdout
    assert "truth:     actuator/.*/delay" in good.stdout
    data = (tmp_path / "roll.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    cut = s2r("log", "info", "cut.mcap", cwd=tmp_path)
    assert cut.returncode == 0, cut.stderr
    assert "RECOVERED" in cut.stdout and "file cut off at byte" in cut.stdout
    write_foreign(tmp_path / "x.mcap")
    foreign = s2r("log", "info", "x.mcap", cwd=tmp_path)
    assert foreign.returncode == 1 and len(foreign.stderr.strip().splitlines()) == 1
    assert "not a sim2real-transfer log (no s2r channels" in foreign.stderr
    bad = s2r("rollout", "target=littledog_actuators", "member=delay_2ms", cwd=tmp_path)
    assert bad.returncode == 1 and "member=delay_2ms: no such member" in bad.stderr and "delay_20ms" in bad.stderr
    bad = s2r("rollout", "controller=excite", "controller.band_hz=[1,80]", "target=littledog_actuators", cwd=tmp_path)
    assert bad.returncode == 1 and bad.stderr.strip().splitlines() == [
        "s2r: error: excitation band_hz [1.0, 80.0]: need 0 < low < high < 50 Hz (half the control rate of littledog)"]


@pytest.mark.slow
def test_rollout_on_the_flat_floor_keeps_the_members_robot_but_not_its_board(tmp_path):
    from transfer.logs import read_log

    for floor in ("member", "flat"):
        r = s2r("rollout", "robot=littledog", "controller=excite", "target=littledog_b", "member=rocks_6.4",
                f"floor={floor}", "episodes=1", "duration_s=0.5", f"out={floor}.mcap",
                f"hydra.run.dir={tmp_path / floor}", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
    board, flat = (read_log(tmp_path / f"{f}.mcap") for f in ("member", "flat"))
    assert board.info[0].recording["terrain"]["kind"] == "rocks" and flat.info[0].recording["terrain"] is None
    # the member's Params are in force on both floors (littledog_b: kp x 0.85)
    assert board.episodes[0].meta.params["actuator/.*/kp"] == flat.episodes[0].meta.params["actuator/.*/kp"]
    assert np.allclose(flat.episodes[0].meta.params["actuator/.*/kp"], 12.0 * 0.85)
    bad = s2r("rollout", "target=littledog_b", "floor=lab", cwd=tmp_path)
    assert bad.returncode == 1 and "floor=lab: unknown" in bad.stderr


def test_orientation_noise_is_a_rotation_of_the_stated_std_per_axis():
    from transfer.spatial import noisy_qpos, quat_mul

    rng = np.random.default_rng(0)
    q0 = np.tile([0.0, 0.0, 0.1, np.cos(0.3), 0.0, 0.0, np.sin(0.3)], (20000, 1))
    noisy = noisy_qpos(q0, [slice(3, 7)], 0.01, rng)
    assert np.allclose(np.linalg.norm(noisy[:, 3:7], axis=1), 1.0)
    assert abs(np.std(noisy[:, :3] - q0[:, :3]) - 0.01) < 3e-4
    conj = q0[:, 3:7] * np.array([1.0, -1.0, -1.0, -1.0])
    turn = quat_mul(conj, noisy[:, 3:7])  # body-frame rotation from the true to the logged orientation
    angle_axis = 2.0 * turn[:, 1:] * np.sign(turn[:, :1])  # small angles: rotation vector
    assert np.allclose(np.std(angle_axis, axis=0), 0.01, rtol=0.03)  # 1 std per axis, not 2
