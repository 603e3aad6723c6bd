"""Learned size prior: per-category box extents learned from labelled scenes (priors ``size_counts``) and the
completion of boxes fitted to the face the camera saw (scenegraph.size_prior)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from holoscene.scenegraph.extraction import ExtractedObject
from holoscene.scenegraph.model import Box3D
from holoscene.scenegraph.priors import ScenePriors, default_priors, learn_priors
from holoscene.scenegraph.scenes import LabelledObject as O, LabelledScene, read_scenes, write_scenes
from holoscene.scenegraph.size_prior import SizePriorConfig, complete_sizes, mean_camera

ON = SizePriorConfig(enabled=True)


def monitor_scenes() -> list[LabelledScene]:
    """Ten offices, each a desk and a monitor of depth 0.16 + 0.01 i m (i = 0..9; widths 0.5-0.59 m, the width
    given first in half of them: sizes are sorted per object), and a chair without a size."""
    scenes = []
    for i in range(10):
        w, d = round(0.5 + 0.01 * i, 2), round(0.16 + 0.01 * i, 2)
        scenes.append(LabelledScene(f"o{i}", "office", [O("desk", size=(1.4, 0.7, 0.74)),
                                                        O("monitor", size=(w, d, 0.45) if i % 2 else (d, w, 0.45)),
                                                        O("chair")]))
    return scenes


def test_learned_size_distribution_on_hand_made_scenes():
    p = learn_priors(monitor_scenes())
    assert p.has_sizes("monitor") and p.has_sizes("desk") and not p.has_sizes("chair")
    # depths 0.16 .. 0.25 m: the short side's quantiles are those of the ten labelled depths
    assert p.size_quantile("monitor", "short", 0.0) == pytest.approx(0.16)
    assert p.size_quantile("monitor", "short", 0.5) == pytest.approx(0.20)
    assert p.size_quantile("monitor", "short", 1.0) == pytest.approx(0.25)
    assert p.size_quantile("monitor", "long", 0.5) == pytest.approx(0.54)  # the width, whichever axis it was on
    assert p.size_quantile("monitor", "height", 0.9) == pytest.approx(0.45)
    assert p.size_quantile("chair", "short", 0.5) is None and p.size_quantile("sofa", "long", 0.5) is None
    with pytest.raises(ValueError, match="extent"):
        p.size_quantile("monitor", "depth", 0.5)
    with pytest.raises(ValueError, match="q"):
        p.size_quantile("monitor", "short", 1.5)
    with pytest.raises(ValueError, match="size"):
        LabelledScene("x", "office", [O("monitor", size=(0.5, -0.2, 0.4))])


def test_size_counts_round_trip_and_files_without_sizes(tmp_path):
    write_scenes(tmp_path / "s.json", monitor_scenes())
    scenes = read_scenes(tmp_path / "s.json")
    assert scenes == monitor_scenes()
    p = learn_priors(scenes)
    p.save(tmp_path / "p.json")
    q = ScenePriors.load(tmp_path / "p.json")
    assert q.to_dict() == p.to_dict() and q.size_counts == p.size_counts
    doc = json.loads((tmp_path / "p.json").read_text())
    del doc["size_counts"]  # a priors file written before sizes were learned
    (tmp_path / "old.json").write_text(json.dumps(doc))
    old = ScenePriors.load(tmp_path / "old.json")
    assert not old.has_sizes("monitor") and old.instance_counts == p.instance_counts
    doc["size_counts"] = {"monitor": {"short": {"0": 3}}}
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"size_counts.monitor.short"):
        ScenePriors.load(tmp_path / "bad.json")
    doc["size_counts"] = {"monitor": {"width": {"20": 3}}}
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"size_counts.monitor"):
        ScenePriors.load(tmp_path / "bad.json")
    for h in ([], None, 3):  # a histogram that is not an object: an error naming it, not an AttributeError
        doc["size_counts"] = {"monitor": {"long": h}}
        (tmp_path / "bad.json").write_text(json.dumps(doc))
        with pytest.raises(ValueError, match=r"size_counts.monitor.long"):
            ScenePriors.load(tmp_path / "bad.json")


def _ob(category, center, size, yaw=0.0, frames=(0,)):
    return ExtractedObject(category, Box3D(center, size, yaw), 0.9, None, list(frames))


def test_monitor_fitted_to_its_screen_grows_to_the_learned_depth_away_from_the_camera():
    p = learn_priors(monitor_scenes())
    cam = np.array([0.0, 0.0, 1.4])
    # the monitor stands 2 m in front of the camera along +x, its screen 0.56 m wide along y, seen 0.06 m deep
    screen = _ob("monitor", (2.0, 0.0, 0.97), (0.06, 0.56, 0.45))
    (out,) = complete_sizes([screen], p, lambda ob: cam, ON)
    want = p.size_quantile("monitor", "short", 0.5)
    assert out.box.size == pytest.approx((want, 0.56, 0.45))
    near = out.box.center[0] - 0.5 * out.box.size[0]
    assert near == pytest.approx(2.0 - 0.03)  # the face the camera saw stays
    assert out.box.center[0] > screen.box.center[0] and out.box.center[1:] == pytest.approx((0.0, 0.97))
    # seen from the other side (camera at x = 4), it grows towards -x; a yawed box grows along its own axis
    (back,) = complete_sizes([screen], p, lambda ob: np.array([4.0, 0.0, 1.4]), ON)
    assert back.box.center[0] + 0.5 * back.box.size[0] == pytest.approx(2.03)
    yawed = _ob("monitor", (2.0, 0.0, 0.97), (0.56, 0.06, 0.45), yaw=math.pi / 2)
    (y,) = complete_sizes([yawed], p, lambda ob: cam, ON)
    assert y.box.size == pytest.approx((0.56, want, 0.45)) and y.box.center[0] > 2.0
    # a full box is plausible: unchanged; so is everything when the option is off
    full = _ob("monitor", (2.0, 0.0, 0.97), (0.2, 0.56, 0.45))
    assert complete_sizes([full], p, lambda ob: cam, ON)[0].box == full.box
    assert complete_sizes([screen], p, lambda ob: cam, SizePriorConfig())[0].box == screen.box


def test_growth_stops_at_an_object_behind_and_ignores_the_supporter():
    p = learn_priors(monitor_scenes())
    cam = np.array([0.0, 0.0, 1.4])
    screen = _ob("monitor", (2.0, 0.0, 0.97), (0.06, 0.56, 0.45))
    desk = _ob("desk", (2.2, 0.0, 0.37), (0.7, 1.4, 0.74))  # under the monitor: its top is the monitor's bottom
    book = _ob("book", (2.15, 0.1, 0.95), (0.04, 0.2, 0.25))  # right behind the screen, in the same height
    out = complete_sizes([screen, desk, book], p, lambda ob: cam, ON)
    assert out[1].box == desk.box and out[2].box == book.box
    far = out[0].box.center[0] + 0.5 * out[0].box.size[0]
    assert far == pytest.approx(2.13)  # the book's near face, not the learned 0.20 m depth
    (alone,) = complete_sizes([screen, desk], p, lambda ob: cam, ON)[:1]
    assert alone.box.size[0] == pytest.approx(p.size_quantile("monitor", "short", 0.5))


def test_category_without_a_learned_size_is_unchanged():
    p = learn_priors(monitor_scenes())
    cam = np.array([0.0, 0.0, 1.4])
    chair_back = _ob("chair", (2.0, 0.0, 0.45), (0.05, 0.45, 0.9))  # the priors know chairs, not their size
    person = _ob("person", (2.0, 1.0, 0.9), (0.1, 0.5, 1.8))  # a real detector's word the priors never saw
    out = complete_sizes([chair_back, person], p, lambda ob: cam, ON)
    assert [o.box for o in out] == [chair_back.box, person.box]
    assert complete_sizes([chair_back], None, lambda ob: cam, ON)[0].box == chair_back.box
    assert complete_sizes([chair_back], p, lambda ob: None, ON)[0].box == chair_back.box


def test_mean_camera_and_shipped_priors_know_monitor_depths():
    cams = np.array([[0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [4.0, 4.0, 1.0]])
    assert mean_camera([0, 1], cams) == pytest.approx([1.0, 0.0, 1.0])
    assert mean_camera([7], cams) is None
    d = default_priors()
    # the simulator's monitors are 0.18-0.22 m deep with their base (GT boxes of 300 worlds)
    assert 0.15 < d.size_quantile("monitor", "short", 0.5) < 0.25 < d.size_quantile("monitor", "long", 0.5)
    assert d.size_quantile("chair", "short", 0.05) > 0.3


def test_thin_side_seen_edge_on_grows_about_its_centre_and_the_view_axis_option_leaves_it():
    p = learn_priors(monitor_scenes())
    want = p.size_quantile("monitor", "short", 0.5)
    # the camera looked along the monitor's width (+y): its thin side was seen edge-on
    edge = _ob("monitor", (2.0, 3.0, 0.97), (0.06, 0.56, 0.45))
    cam = lambda ob: np.array([2.0, 0.0, 1.4])  # noqa: E731
    (out,) = complete_sizes([edge], p, cam, ON)
    assert out.box.size == pytest.approx((want, 0.56, 0.45)) and out.box.center == pytest.approx(edge.box.center)
    view_only = SizePriorConfig(enabled=True, thin_axis=False)  # the side along the view is 0.56 m: plausible
    assert complete_sizes([edge], p, cam, view_only)[0].box == edge.box
    # seen obliquely from the front-left, the thin side grows away from the camera
    (obl,) = complete_sizes([edge], p, lambda ob: np.array([0.5, 2.0, 1.4]), ON)
    assert obl.box.center[0] - 0.5 * obl.box.size[0] == pytest.approx(1.97) and obl.box.size[0] == pytest.approx(want)


def test_a_box_small_both_ways_is_left_alone_with_whole_other_side():
    p = learn_priors(monitor_scenes())
    cam = lambda ob: np.array([0.0, 0.0, 1.4])  # noqa: E731
    bit = _ob("monitor", (2.0, 0.0, 0.97), (0.06, 0.1, 0.3))  # a fragment: neither side is a monitor's
    strict = SizePriorConfig(enabled=True)  # whole_other_side is the default
    loose = SizePriorConfig(enabled=True, whole_other_side=False)
    assert complete_sizes([bit], p, cam, strict)[0].box == bit.box
    assert complete_sizes([bit], p, cam, loose)[0].box.size[0] == pytest.approx(p.size_quantile("monitor", "short", 0.5))
    screen = _ob("monitor", (2.0, 0.0, 0.97), (0.06, 0.56, 0.45))
    assert complete_sizes([screen], p, cam, strict)[0].box.size[0] == pytest.approx(0.2)
