"""The MCAP export, read back with the ``mcap`` reader: topics, Foxglove schema names, one message
per topic per recorded frame at the frame's time, and the positions and indicators written."""

from __future__ import annotations

import json

import numpy as np
import pytest

import swarmnav as sn
from swarmnav.frames.metrics import targets_at

pytest.importorskip("foxglove", reason="the MCAP export needs foxglove-sdk (a dependency)")
reader_module = pytest.importorskip("mcap.reader", reason="the test reads MCAP with `mcap`")
protobuf_decoder = pytest.importorskip(
    "mcap_protobuf.decoder", reason="the test decodes protobuf with mcap-protobuf-support"
)

from swarmnav.results import mcap_export  # noqa: E402


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    result = sn.simulate(sn.load_scenario("paper").with_changes(duration=30.0))
    path = mcap_export.export_mcap(result, tmp_path_factory.mktemp("mcap") / "run.mcap")
    with open(path, "rb") as handle:
        reader = reader_module.make_reader(
            handle, decoder_factories=[protobuf_decoder.DecoderFactory()]
        )
        summary = reader.get_summary()
        raw = [(c, m) for _, c, m in reader.iter_messages()]
        scenes = [d for *_, d in reader.iter_decoded_messages(topics=["/swarm/scene"])]
    return result, path, summary, (raw, scenes)


def test_topics_and_foxglove_schemas(written):
    _, path, summary, _ = written
    assert sorted(path.parent.iterdir()) == [path]  # no temporary file left
    by_topic = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    assert {t: (s.name, s.encoding) for t, s in by_topic.items()} == {
        "/swarm/scene": ("foxglove.SceneUpdate", "protobuf"),
        "/followers/indicators": ("swarmnav.FollowerIndicators", "jsonschema"),
        "/swarm/metrics": ("swarmnav.SwarmMetrics", "jsonschema"),
    }


def test_one_message_per_topic_per_frame_at_its_time(written):
    result, _, summary, messages = written
    frames = len(result.times)
    assert frames == 301  # 30 s recorded every 0.1 s
    assert set(summary.statistics.channel_message_counts.values()) == {frames}
    expected = [round(t * 1e9) for t in result.times]
    for topic in ("/swarm/scene", "/followers/indicators", "/swarm/metrics"):
        times = [m.log_time for c, m in messages[0] if c.topic == topic]
        assert times == expected, topic
    assert expected[1] == 100_000_000 and expected[-1] == 30_000_000_000


def test_scene_holds_every_agent_where_it_was(written):
    result, _, _, messages = written
    scenes = messages[1]
    for frame in (0, 150, 300):
        agents, links = scenes[frame].entities
        assert agents.id == "agents" and agents.frame_id == "world"
        got = np.array(
            [[s.pose.position.x, s.pose.position.y, s.pose.position.z] for s in agents.spheres]
        )
        np.testing.assert_allclose(got, result.positions[frame], rtol=0, atol=1e-12)
        held = targets_at(result.times[frame], result.targets, result.t_select)
        assert len(links.lines[0].points) == 2 * int((held[1:] >= 0).sum())
        assert agents.timestamp.seconds + agents.timestamp.nanos * 1e-9 == pytest.approx(
            result.times[frame], abs=1e-9
        )
    # before anyone selects, every follower is grey (resting) and the leader black
    first = scenes[0].entities[0].spheres
    assert (first[0].color.r, first[0].color.g, first[0].color.b) == (0.0, 0.0, 0.0)
    assert all((s.color.r, s.color.g) == pytest.approx((0.6, 0.6)) for s in first[1:])
    # by 30 s all ten followed; none beyond a bound (the paper run keeps every guarantee)
    last = scenes[-1].entities[0].spheres[1:]
    assert all(s.color.r < 1.0 or s.color.g > 0.4 for s in last)  # green or orange, never red
    assert len(scenes[-1].entities[1].lines[0].points) == 20


def test_indicators_and_metrics_are_the_runs(written):
    result, _, _, messages = written
    raw = messages[0]
    indicators = [json.loads(m.data) for c, m in raw if c.topic == "/followers/indicators"]
    metrics = [json.loads(m.data) for c, m in raw if c.topic == "/swarm/metrics"]
    frame = 300  # 30 s: all ten have selected (the last at 27.8 s)
    followers = indicators[frame]["followers"]
    assert [f["number"] for f in followers] == list(range(1, 11))
    for f in followers:
        i = f["number"]
        assert f["distance_ratio"] == result.distance_ratio[frame, i]
        assert f["speed_ratio"] == result.speed_ratio[frame, i]
        assert f["target"] == result.targets[i]
    # NaN (no target yet at t = 0) is JSON null
    assert all(f["distance_ratio"] is None for f in indicators[0]["followers"])
    assert metrics[0]["selected"] == 0 and metrics[-1]["selected"] == 10
    assert metrics[frame]["tree_depth"] == result.tree_depth[frame]
