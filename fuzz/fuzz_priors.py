"""Fuzz harness: S-AOG priors JSON (scenegraph.priors.ScenePriors.load); loaded priors answer queries."""
from _common import feed_file, main, scratch

from holoscene.scenegraph.priors import ScenePriors


def test_one_input(data: bytes) -> None:
    p = feed_file(data, "priors.json", ScenePriors.load)
    if p is not None:  # probabilities of loaded priors are probabilities; saving round-trips
        for scene in sorted(p.scene_prior())[:3]:
            for cat in sorted(p.categories)[:3]:
                v = p.instance_probability(scene, cat)
                assert 0.0 <= v <= 1.0, v
                p.count_distribution(scene, cat)
                for v in (p.relation_probability(scene, cat, "support", cat),
                          p.attribute_probability(scene, cat, "colour", "red")):
                    assert 0.0 <= v <= 1.0, v
        p.save(scratch("again.json"))
        assert ScenePriors.load(scratch("again.json")).to_dict() == p.to_dict()


if __name__ == "__main__":
    main(test_one_input)
