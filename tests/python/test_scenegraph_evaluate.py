"""Scene graph scoring against a GT graph: one-to-one matching by category and centre distance, relation TPs."""
import pytest

from holoscene.scenegraph import Box3D, ObjectNode, Relation, RoomNode, SceneGraph
from holoscene.scenegraph.evaluate import evaluate_graph, evaluate_rooms, match_objects


def graph(objs, rels=()):
    g = SceneGraph(rooms=[RoomNode("room_0", "office")])
    for oid, cat, c, s in objs:
        g.add_object(ObjectNode(oid, cat, Box3D(c, s), room="room_0"))
    for a, b, t in rels:
        g.add_relation(Relation(a, b, t))
    return g


GT = graph([("desk", "desk", (1, 1, 0.37), (1.4, 0.7, 0.74)), ("cup1", "cup", (1.2, 1.1, 0.8), (0.08, 0.08, 0.1)),
            ("cup2", "cup", (0.8, 1.0, 0.8), (0.08, 0.08, 0.1))],
           [("cup1", "desk", "support"), ("cup2", "desk", "support"), ("cup1", "cup2", "adjacency")])


def test_matching_is_one_to_one_by_category_within_the_gate():
    pred = graph([("a", "cup", (1.21, 1.1, 0.8), (0.08, 0.08, 0.1)), ("b", "cup", (1.19, 1.12, 0.8), (0.08, 0.08, 0.1)),
                  ("c", "bowl", (0.8, 1.0, 0.8), (0.08, 0.08, 0.1)), ("d", "desk", (1.3, 1.0, 0.37), (1.4, 0.7, 0.74))])
    m = match_objects(pred, GT)
    assert m["d"] == "desk"  # 0.3 m off, inside half the desk's diagonal
    assert {m.get("a"), m.get("b")} == {"cup1", None}  # two predictions near one GT cup: one pairs
    assert "c" not in m  # a bowl never matches a cup
    far = graph([("x", "cup", (3.0, 1.0, 0.8), (0.08, 0.08, 0.1))])
    assert match_objects(far, GT) == {}


def test_scores():
    pred = graph([("d", "desk", (1.02, 1.0, 0.37), (1.4, 0.7, 0.74)), ("a", "cup", (1.21, 1.1, 0.8), (0.08, 0.08, 0.1)),
                  ("f", "cup", (3.0, 3.0, 0.8), (0.08, 0.08, 0.1))],
                 [("a", "d", "support"), ("f", "d", "support"), ("d", "a", "adjacency")])
    m = evaluate_graph(pred, GT)
    assert m["object"]["tp"] == 2 and m["object"]["precision"] == pytest.approx(2 / 3, abs=1e-4)
    assert m["object"]["recall"] == pytest.approx(2 / 3, abs=1e-4)
    # cup->desk support is right, the unmatched cup's support is wrong, desk-cup adjacency is not in the GT.
    assert m["relation"]["tp"] == 1 and m["relation"]["predicted"] == 3 and m["relation"]["gt"] == 3
    assert m["relation"]["by_type"]["support"]["tp"] == 1
    assert evaluate_graph(GT, GT)["relation"]["f1"] == 1.0 and evaluate_graph(GT, GT)["object"]["f1"] == 1.0


def rooms_graph(rooms, objs):
    g = SceneGraph(rooms=[RoomNode(r, "office") for r in rooms])
    for oid, x, room in objs:
        g.add_object(ObjectNode(oid, "chair", Box3D((x, 1.0, 0.45), (0.5, 0.5, 0.9)), room=room))
    return g


def test_room_membership_pairs_rooms_one_to_one():
    gt = rooms_graph(["A", "B"], [("g1", 1, "A"), ("g2", 2, "A"), ("g3", 3, "A"), ("g4", 6, "B"), ("g5", 7, "B")])
    same = rooms_graph(["r0", "r1"], [("p1", 1, "r1"), ("p2", 2, "r1"), ("p3", 3, "r1"), ("p4", 6, "r0"),
                                      ("p5", 7, "r0")])
    assert evaluate_rooms(same, gt) == {"predicted": 2, "gt": 2, "matched": 5, "wrong_room": 0, "membership": 1.0}
    # one object in the neighbour's room
    stray = rooms_graph(["r0", "r1"], [("p1", 1, "r0"), ("p2", 2, "r0"), ("p3", 3, "r1"), ("p4", 6, "r1"),
                                       ("p5", 7, "r1")])
    m = evaluate_rooms(stray, gt)
    assert m["wrong_room"] == 1 and m["membership"] == pytest.approx(0.8)
    # an over-split room: its smaller half has no GT partner left, so its objects are in a wrong room
    split = rooms_graph(["r0", "r1", "r2"], [("p1", 1, "r0"), ("p2", 2, "r0"), ("p3", 3, "r2"), ("p4", 6, "r1"),
                                             ("p5", 7, "r1")])
    m = evaluate_rooms(split, gt)
    assert m["predicted"] == 3 and m["wrong_room"] == 1
    # all in one room: the smaller GT room is wrong
    merged = rooms_graph(["r0"], [(f"p{k}", x, "r0") for k, x in enumerate((1, 2, 3, 6, 7))])
    assert evaluate_rooms(merged, gt)["wrong_room"] == 2
    # unmatched predictions do not count
    assert evaluate_rooms(rooms_graph(["r0"], [("far", 20, "r0")]), gt)["matched"] == 0


def test_adjacency_direction_does_not_matter_support_direction_does():
    flipped = graph([(o.id, o.category, o.box.center, o.box.size) for o in GT.objects.values()],
                    [("cup2", "cup1", "adjacency"), ("desk", "cup1", "support")])
    m = evaluate_graph(flipped, GT)
    assert m["relation"]["by_type"]["adjacency"]["tp"] == 1
    assert m["relation"]["by_type"]["support"]["tp"] == 0


def test_graph_in_another_frame_scores_after_trajectory_alignment():
    import math

    import numpy as np

    from holoscene.pipelines.eval_scenegraph import align_graph, ate_rmse, rigid_alignment

    yaw = 0.7
    R = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1.0]])
    t = np.array([1.5, -2.0, 0.0])
    traj_gt = np.array([[0, 0, 1.3], [1, 0, 1.3], [1, 1, 1.35], [2, 1.5, 1.3]], float)
    traj_est = (traj_gt - t) @ R  # the same path in a frame turned by yaw and shifted
    moved = align_graph(GT, R.T, -R.T @ t)  # GT expressed in the estimate's frame
    assert evaluate_graph(moved, GT)["object"]["tp"] < 3
    Ra, ta = rigid_alignment(traj_est, traj_gt)
    assert ate_rmse(traj_est, traj_gt) == pytest.approx(0.0, abs=1e-9)
    back = align_graph(moved, Ra, ta)
    m = evaluate_graph(back, GT)
    assert m["object"]["f1"] == 1.0 and m["relation"]["f1"] == 1.0
    assert back.objects["desk"].box.yaw == pytest.approx(0.0, abs=1e-9)


def test_visible_objects_from_instance_images(tmp_path):
    import cv2
    import numpy as np

    from holoscene.pipelines.eval_scenegraph import restrict_graph, visible_objects

    gt = SceneGraph(rooms=[RoomNode("room_0", "office")])
    for k, (oid, cat) in enumerate([("desk", "desk"), ("cup1", "cup"), ("cup2", "cup")]):
        gt.add_object(ObjectNode(oid, cat, Box3D((k, 0, 0.5), (0.2, 0.2, 0.2)), room="room_0",
                                 attributes={"instance": k + 1}))
    gt.add_relation(Relation("cup1", "desk", "support"))
    gt.add_relation(Relation("cup2", "desk", "support"))
    d = tmp_path / "gt" / "instances"
    d.mkdir(parents=True)
    a = np.zeros((4, 6), np.uint16)
    a[0, :3] = 1  # desk: 3 pixels
    b = np.zeros((4, 6), np.uint16)
    b[1, 1] = 2  # cup1: 1 pixel, in another frame; cup2 never in view
    cv2.imwrite(str(d / "t0.png"), a)
    cv2.imwrite(str(d / "t1.png"), b)
    assert visible_objects(tmp_path, ["t0", "t1"], gt) == {"desk", "cup1"}
    assert visible_objects(tmp_path, ["t0"], gt) == {"desk"}  # only the processed frames count
    assert visible_objects(tmp_path, ["t0", "t1"], gt, min_pixels=2) == {"desk"}
    assert visible_objects(tmp_path / "nothing", ["t0"], gt) is None
    with pytest.raises(ValueError, match="min_pixels"):
        visible_objects(tmp_path, ["t0"], gt, min_pixels=0)
    kept = restrict_graph(gt, visible_objects(tmp_path, ["t0", "t1"], gt))
    assert set(kept.objects) == {"desk", "cup1"}
    assert [(r.source, r.target) for r in kept.relations] == [("cup1", "desk")]
