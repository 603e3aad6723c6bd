"""Issue 13 (scene-graph soak): what a long run keeps per frame is small and exact. Rooms are kept as runs,
frame sets of folded members as merged runs, the TUM index streams its frames; each against a plain reference."""
import tracemalloc
from collections import Counter

import numpy as np
import pytest

from holoscene.io.tum_rgbd import TumFrameIndex, read_tum_rgbd
from holoscene.scenegraph.model import SCENE_TYPES
from holoscene.scenegraph.rooms import RoomTracker
from holoscene.scenegraph.summary import expand_ranges, to_ranges, union_ranges


def test_room_runs_answer_as_the_per_frame_list():
    rng = np.random.default_rng(4)
    rt, ref = RoomTracker(), []
    for k in range(600):  # long stays in a room, then a strong change of scene type
        t = SCENE_TYPES[(k // 150) % 3]
        post = None if rng.random() < 0.3 else {t: 0.95, SCENE_TYPES[4]: 0.05}
        ref.append(rt.add_frame(post))
    assert rt.n_frames == 600 and rt.frame_room == ref and len(set(ref)) >= 3
    for _ in range(50):
        frames = sorted(rng.choice(600, int(rng.integers(1, 40)), replace=False).tolist())
        expect = Counter(ref[f] for f in frames).most_common(1)[0][0]
        assert rt.room_of(frames) == expect
    rooms, types = rt.final_rooms([[0, 1, 2], [160, 170], [590]])
    assert len(rooms) == 3 and all(t in SCENE_TYPES for t in types)


def test_room_tracker_memory_does_not_grow_with_frames_in_one_room():
    rt = RoomTracker()
    rt.add_frame({SCENE_TYPES[0]: 0.9})
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for _ in range(20000):
        rt.add_frame({SCENE_TYPES[0]: 0.9})
    grown = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    assert rt.n_frames == 20001 and grown < 4096  # one list entry a frame would be 160 KB


@pytest.mark.parametrize("seed", range(5))
def test_union_ranges_is_the_set_union(seed):
    rng = np.random.default_rng(seed)
    parts = [sorted(set(rng.integers(0, 300, int(rng.integers(0, 60))).tolist())) for _ in range(4)]
    got = union_ranges(*(to_ranges(p) for p in parts))
    assert expand_ranges(got) == sorted(set().union(*parts))
    assert got.dtype == np.int64 and got.shape[1:] == (2,)
    assert (got[1:, 0] > got[:-1, 1]).all()  # disjoint and not touching: one run per gap


def test_tum_frame_index_streams_the_same_frames(tmp_path):
    lines = lambda fmt, n: "".join(fmt.format(1000 + k / 30) for k in range(n))
    (tmp_path / "rgb.txt").write_text("# rgb\n" + lines("{:.6f} rgb/x.png\n", 50))
    (tmp_path / "depth.txt").write_text(lines("{:.6f} depth/d.png\n", 50))
    (tmp_path / "groundtruth.txt").write_text(lines("{:.6f} 1 2 3 0 0 0 1\n", 40))  # the last 10 without a pose
    seq = read_tum_rgbd(tmp_path)
    assert isinstance(seq.frames, TumFrameIndex) and len(seq) == 50
    f = seq.frames[3]
    assert f.rgb_path == tmp_path / "rgb/x.png" and f.depth_path == tmp_path / "depth/d.png"
    assert abs(f.timestamp - (1000 + 3 / 30)) < 1e-6 and np.allclose(f.T_world_cam[:3, 3], [1, 2, 3])
    f.T_world_cam[0, 3] = 99  # a copy: the index is not changed through a frame
    assert seq.frames[3].T_world_cam[0, 3] == 1
    part = seq.frames[10:45]
    assert len(part) == 35 and part[0].timestamp == seq.frames[10].timestamp and part[-1].T_world_cam is None
    assert [fr.timestamp for fr in part] == [seq.frames[k].timestamp for k in range(10, 45)]
    assert seq.frames[-1].timestamp == seq.frames[49].timestamp and not seq.frames.has_poses
    with pytest.raises(IndexError):
        seq.frames[50]


def test_reservoir_rows_give_back_the_observations_exactly():
    from holoscene.scenegraph.extraction import ExtractedObject, Observation
    from holoscene.scenegraph.model import Box3D
    from holoscene.scenegraph.summary import MemberSummary, thin_evenly

    rng = np.random.default_rng(2)
    obs = [Observation(k, "cup", float(rng.random()), Box3D(tuple(rng.normal(size=3)), tuple(rng.random(3) + 0.1),
                                                            float(rng.normal())),
                       None if k % 3 == 0 else tuple(rng.random(3) * 255), 7 if k % 4 == 0 else None,
                       None if k % 5 == 0 else tuple(rng.random(4) * 100)) for k in range(50)]
    member = ExtractedObject("cup", obs[0].box, 0.9, None, list(range(50)), obs)
    s = MemberSummary("cup", 16)
    s.add([member])
    assert s.observations == thin_evenly(obs, 16) and s.n_obs == 50
    assert s.rows.nbytes == 16 * 136  # 136 bytes an observation kept, not an object graph
