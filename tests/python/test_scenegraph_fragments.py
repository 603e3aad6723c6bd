"""Global merge on scripted sequences: a piece of furniture seen in parts is one object, real neighbours stay
apart (the image boxes of one frame tell two objects from one), a duplicate never seen beside its twin joins
(``merge.apart``, ``duplicate_overlap``, ``fragment_ratio``: off by default, BENCHMARKS.md sgobj8)."""
import numpy as np

from holoscene.scenegraph import Box3D
from holoscene.scenegraph.extraction import ExtractedObject, Observation
from holoscene.scenegraph.keyframes import KeyframeGroupFilter, KGFConfig
from holoscene.scenegraph.merge import GlobalGraphBuilder, MergeConfig

ON = dict(apart=True, duplicate_overlap=0.15, fragment_ratio=0.5)  # the rules under test (off by default)


def on(**kw) -> MergeConfig:
    return MergeConfig(**{**ON, **kw})

K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
T = np.eye(4)
T[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)  # camera at (0, 0, 1.2) looking along world x
T[2, 3] = 1.2


def box2d(box: Box3D) -> tuple:
    """The image box of a world box seen from T (its corners projected)."""
    c = np.linalg.inv(T) @ np.c_[box.corners(), np.ones(8)].T
    uv = (K @ c[:3]) / c[2]
    return (float(uv[0].min()), float(uv[1].min()), float(uv[0].max()), float(uv[1].max()))


def seen(frame, cat, y0, y1, x=3.0, depth_x=0.6, h=0.74, z0=0.0, rng=None):
    """An observation of the part y0..y1 of an object whose front is at x, as its box and image box."""
    rng = rng or np.random.default_rng(frame)
    n = rng.normal(0, 0.005, 3)
    b = Box3D((x + 0.5 * depth_x + n[0], 0.5 * (y0 + y1) + n[1], z0 + 0.5 * h + n[2]), (depth_x, y1 - y0, h))
    return Observation(frame, cat, 0.9, b, None, None, box2d(b))


def run(frames: dict[int, list], config: MergeConfig | None = None, n: int = 200) -> GlobalGraphBuilder:
    """The full variant's path: the keyframe group filter, eq. 10-12 per group, the joins at the end."""
    builder = GlobalGraphBuilder(config or on())
    depth = np.full((480, 640), 6.0, np.float32)
    kgf = KeyframeGroupFilter(K, (640, 480), KGFConfig(group_size=50), lambda kept, fr: builder.add_local(kept))
    for i in range(n):
        kgf.add_frame(i, frames.get(i, []), T, depth)
    kgf.finish()
    builder.join_overlapping()
    return builder


def test_a_desk_seen_in_two_parts_in_different_frames_is_one_desk():
    # GT desk y in [-0.9, 0.9]: frames 0-79 see y -0.9..0.4 (a chair hides the end), frames 120-199 the end
    # alone (0.4..0.9, its image box inside the desk's): the two local nodes are 0.9 m apart, too far for
    # eq. 12, and do not overlap.
    frames = {i: [seen(i, "desk", -0.9, 0.42)] for i in range(80)}
    frames.update({i: [seen(i, "desk", 0.4, 0.9)] for i in range(120, 200)})
    b = run(frames)
    assert [n.category for n in b.nodes] == ["desk"]
    assert abs(b.objects()[0].box.center[1] - 0.0) < 0.5  # within the evaluation's gate of the GT desk
    # the rule off: two desks
    assert len(run(frames, on(fragment_ratio=0)).nodes) == 2
    assert len(run(frames, MergeConfig()).nodes) == 2  # the rules are off by default


def test_two_real_adjacent_desks_stay_two():
    # two 1.2 m desks end to end, each seen in its own frames: similar sizes, not a fragment
    frames = {i: [seen(i, "desk", -1.2, 0.0)] for i in range(80)}
    frames.update({i: [seen(i, "desk", 0.0, 1.2)] for i in range(120, 200)})
    assert len(run(frames).nodes) == 2
    # a small desk beside a large one, both in view of frames 60-79 (image boxes side by side): two
    frames = {i: [seen(i, "desk", -1.4, 0.0)] for i in range(80)}
    for i in range(60, 200):
        frames.setdefault(i, []).append(seen(i, "desk", 0.02, 0.6))
    assert len(run(frames).nodes) == 2
    assert len(run(frames, on(apart=False)).nodes) == 1  # without the image-box rule it is a fragment


def test_books_side_by_side_stay_two_whatever_their_boxes_overlap():
    # two 4 cm books 1 cm apart on a shelf, their boxes fitted 5 cm too wide (mostly overlapping), seen together
    # in frames 0-99 (apart in the image), then the right one alone
    frames = {}
    for i in range(100):
        frames[i] = [seen(i, "book", -0.065, 0.025, depth_x=0.2, h=0.25, z0=1.0),
                     seen(i, "book", -0.025, 0.065, depth_x=0.2, h=0.25, z0=1.0)]
    for i in range(100, 200):
        frames[i] = [seen(i, "book", -0.025, 0.065, depth_x=0.2, h=0.25, z0=1.0)]
    for f in frames.values():  # image boxes from the true 4 cm books: apart
        for o, (y0, y1) in zip(f, [(-0.045, -0.005), (0.005, 0.045)][-len(f):]):
            o.box2d = box2d(Box3D((3.1, 0.5 * (y0 + y1), 1.125), (0.2, y1 - y0, 0.25)))
    assert len(run(frames).nodes) == 2
    assert len(run(frames, on(apart=False)).nodes) == 1
    assert len(run(frames, on(apart=False, side_by_side_joins=0.5)).nodes) == 2  # the joins' side-by-side rule


def test_a_duplicate_never_seen_beside_its_twin_is_joined():
    # one 2 m shelf fitted 1.2 m off in later groups (too far for eq. 12): the boxes share 40 % of their volume
    def shelf(cx, frames, apart_box=None):
        b = Box3D((cx, 0.0, 0.2), (2.0, 0.3, 0.4))
        obs = [Observation(f, "shelf", 0.9, b, None, None, apart_box or (100.0, 100.0, 200.0, 200.0)) for f in frames]
        return ExtractedObject("shelf", b, 0.9, None, list(frames), obs)

    for cfg, n in ((on(), 1), (on(duplicate_overlap=1.0), 2)):
        b = GlobalGraphBuilder(cfg)
        b.add_local([shelf(0.0, range(0, 50))])
        b.add_local([shelf(1.2, range(100, 150))])
        assert len(b.nodes) == 2
        b.join_overlapping()
        assert len(b.nodes) == n
    # the same two boxes detected side by side in frames 40-49 (image boxes apart): two shelves
    b = GlobalGraphBuilder(on())
    b.add_local([shelf(0.0, range(0, 50))])
    b.add_local([shelf(1.2, range(40, 60), (300.0, 100.0, 400.0, 200.0))])
    b.join_overlapping()
    assert len(b.nodes) == 2


def test_one_stray_box_beside_the_object_does_not_split_it():
    # a fridge whose later node overlaps the first by 60 %; in one frame the later node's box is a sliver at the
    # image's top right of the fridge's own box: one frame apart is not evidence of two fridges, two frames are
    def fridge(cx, frames, sliver_frames=()):
        b = Box3D((cx, 0.0, 0.9), (0.6, 0.6, 1.8))
        obs = [Observation(f, "refrigerator", 0.9, b, None, None,
                           (610.0, 0.0, 640.0, 60.0) if f in sliver_frames else (300.0, 0.0, 600.0, 370.0))
               for f in frames]
        return ExtractedObject("refrigerator", b, 0.9, None, list(frames), obs)

    for sliver, n in (((45,), 1), ((45, 46), 2)):
        b = GlobalGraphBuilder(on())
        b.add_local([fridge(0.0, range(0, 50))])
        b.add_local([fridge(0.24, list(range(45, 47)) + list(range(100, 150)), sliver)])
        b.join_overlapping()
        assert len(b.nodes) == n


def test_a_duplicate_join_needs_the_two_never_seen_apart():
    # two books of a row whose boxes share 30 % (too little for the 50 % join): detected side by side in one
    # common frame, so not duplicates of one book
    def book(cy, frames, box):
        b = Box3D((3.0, cy, 1.1), (0.2, 0.06, 0.24))
        obs = [Observation(f, "book", 0.9, b, None, None, box) for f in frames]
        return ExtractedObject("book", b, 0.9, None, list(frames), obs)

    for common, n in ((False, 1), (True, 2)):
        b = GlobalGraphBuilder(on(alpha0=20.0))  # eq. 12 strict: the two stay apart until the joins
        b.add_local([book(0.0, range(0, 50), (300.0, 200.0, 310.0, 260.0))])
        b.add_local([book(0.042, ([49] if common else []) + list(range(100, 150)), (312.0, 200.0, 322.0, 260.0))])
        assert len(b.nodes) == 2
        b.join_overlapping()
        assert len(b.nodes) == n
