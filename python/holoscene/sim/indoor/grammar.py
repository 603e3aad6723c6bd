"""Scene grammar of the simulated indoor world (the generator's co-occurrence statistics, exposed as data).

``SCENE_GRAMMAR[scene_type]`` (the seven S-AOG scene types) holds

* ``room_size``: ((min, max) width, (min, max) depth) of the room in metres;
* ``furniture``: ``{category: {"p": P(at least one in a room of this type), "count": (min, max)}}``;
  counts are uniform in [min, max] when present;
* ``objects``: ``{supporter category: {small category: {"p": P(present on / in one supporter),
  "count": (min, max)}}}``: the small objects each supporter of that category carries (independent draws).

``CATEGORIES[category]`` holds the physical model: size ranges (width x, depth y, height z; metres), colour
palette (RGB 0..255), how it is built, whether it stands against a wall, carries an AprilTag, is a container
(objects placed inside get a ``parent`` relation). Learned priors (co-occurrence, Or-node branching) estimated
from generated scenes can be checked against these numbers.
"""
from __future__ import annotations

from typing import Any

from ...scenegraph import SCENE_TYPES  # the scene-graph model owns the scene types

__all__ = ["SCENE_TYPES", "SCENE_ALIASES", "SCENE_GRAMMAR", "CATEGORIES", "FURNITURE", "SMALL_OBJECTS", "normalise_scene_type",
           "supporter_categories"]

WOOD = [(150, 111, 74), (181, 140, 96), (112, 78, 51), (196, 164, 122), (92, 64, 45)]
WHITE = [(235, 235, 230), (220, 222, 225), (245, 243, 236)]
GREY = [(120, 124, 130), (90, 92, 96), (160, 162, 166)]
FABRIC = [(70, 90, 140), (140, 60, 60), (90, 120, 80), (150, 140, 120), (60, 60, 66)]
BRIGHT = [(200, 40, 40), (40, 110, 200), (230, 200, 40), (40, 160, 90), (240, 240, 240), (30, 30, 30)]
BLACK = [(25, 25, 28), (40, 40, 45)]
GLASS = [(60, 140, 90), (140, 90, 40), (70, 110, 170)]

# size: ((wmin, wmax), (dmin, dmax), (hmin, hmax)); model: builder in models.build_model; wall: back to a wall;
# tag: carries an AprilTag; container: objects inside get parent relations; surface: can carry objects.
CATEGORIES: dict[str, dict[str, Any]] = {
    # ---- furniture -------------------------------------------------------------------------------
    "desk": dict(kind="furniture", size=((1.2, 1.6), (0.6, 0.8), (0.72, 0.76)), colors=WOOD + WHITE,
                 model="desk", wall=True, tag=True),
    "table": dict(kind="furniture", size=((1.2, 2.2), (0.8, 1.1), (0.72, 0.76)), colors=WOOD + WHITE,
                  model="table", wall=False, tag=True),
    "coffee_table": dict(kind="furniture", size=((0.8, 1.2), (0.5, 0.7), (0.4, 0.46)), colors=WOOD,
                         model="table", wall=False, tag=True),
    "chair": dict(kind="furniture", size=((0.44, 0.52), (0.46, 0.54), (0.82, 0.95)), colors=FABRIC + BLACK + WOOD,
                  model="chair", wall=False, tag=False),
    "cabinet": dict(kind="furniture", size=((0.8, 1.2), (0.42, 0.5), (0.8, 1.0)), colors=WOOD + WHITE + GREY,
                    model="cabinet", wall=True, tag=True, container=True),
    "shelf": dict(kind="furniture", size=((0.8, 1.1), (0.3, 0.38), (1.6, 2.0)), colors=WOOD + WHITE,
                  model="shelf", wall=True, tag=True, container=True),
    "bed": dict(kind="furniture", size=((1.4, 1.8), (2.0, 2.1), (0.5, 0.6)), colors=FABRIC + WHITE,
                model="bed", wall=True, tag=True),
    "nightstand": dict(kind="furniture", size=((0.4, 0.5), (0.35, 0.42), (0.5, 0.6)), colors=WOOD + WHITE,
                       model="block", wall=True, tag=True),
    "sofa": dict(kind="furniture", size=((1.6, 2.2), (0.85, 0.95), (0.8, 0.9)), colors=FABRIC,
                 model="sofa", wall=True, tag=True),
    "refrigerator": dict(kind="furniture", size=((0.6, 0.75), (0.62, 0.7), (1.75, 1.9)), colors=WHITE + GREY,
                         model="block", wall=True, tag=True),
    "counter": dict(kind="furniture", size=((1.4, 2.4), (0.6, 0.65), (0.88, 0.92)), colors=WHITE + WOOD + GREY,
                    model="block", wall=True, tag=True),
    "sink": dict(kind="furniture", size=((0.6, 0.8), (0.45, 0.5), (0.82, 0.86)), colors=WHITE,
                 model="block", wall=True, tag=True),
    "toilet": dict(kind="furniture", size=((0.38, 0.42), (0.65, 0.72), (0.75, 0.8)), colors=WHITE,
                   model="toilet", wall=True, tag=False),
    "bathtub": dict(kind="furniture", size=((1.5, 1.7), (0.7, 0.8), (0.55, 0.6)), colors=WHITE,
                    model="block", wall=True, tag=True),
    # ---- small objects ---------------------------------------------------------------------------
    "cup": dict(kind="small", size=((0.07, 0.09), (0.07, 0.09), (0.09, 0.11)), colors=BRIGHT, model="cylinder"),
    "bottle": dict(kind="small", size=((0.06, 0.08), (0.06, 0.08), (0.22, 0.3)), colors=GLASS, model="bottle"),
    "bowl": dict(kind="small", size=((0.14, 0.18), (0.14, 0.18), (0.06, 0.08)), colors=BRIGHT, model="cylinder"),
    "plate": dict(kind="small", size=((0.22, 0.26), (0.22, 0.26), (0.015, 0.025)), colors=WHITE, model="cylinder"),
    "vase": dict(kind="small", size=((0.1, 0.14), (0.1, 0.14), (0.2, 0.3)), colors=BRIGHT + GLASS, model="cylinder"),
    "mouse": dict(kind="small", size=((0.06, 0.07), (0.1, 0.12), (0.03, 0.04)), colors=BLACK + WHITE, model="box"),
    "keyboard": dict(kind="small", size=((0.42, 0.46), (0.13, 0.16), (0.025, 0.035)), colors=BLACK + WHITE,
                     model="box"),
    "phone": dict(kind="small", size=((0.07, 0.08), (0.14, 0.16), (0.008, 0.012)), colors=BLACK, model="box"),
    "book": dict(kind="small", size=((0.15, 0.24), (0.2, 0.3), (0.02, 0.05)), colors=BRIGHT + FABRIC, model="book"),
    "laptop": dict(kind="small", size=((0.32, 0.36), (0.22, 0.25), (0.2, 0.24)), colors=GREY + BLACK, model="laptop"),
    "monitor": dict(kind="small", size=((0.5, 0.62), (0.18, 0.22), (0.4, 0.5)), colors=BLACK, model="monitor"),
    "tv": dict(kind="small", size=((0.9, 1.2), (0.22, 0.26), (0.6, 0.75)), colors=BLACK, model="monitor"),
    "lamp": dict(kind="small", size=((0.2, 0.26), (0.2, 0.26), (0.35, 0.5)), colors=WHITE + BRIGHT, model="lamp"),
    "plant": dict(kind="small", size=((0.16, 0.26), (0.16, 0.26), (0.25, 0.45)), colors=[(40, 120, 50),
                  (60, 140, 40), (30, 100, 60)], model="plant"),
}

FURNITURE = tuple(k for k, v in CATEGORIES.items() if v["kind"] == "furniture")
SMALL_OBJECTS = tuple(k for k, v in CATEGORIES.items() if v["kind"] == "small")


def _f(p: float, lo: int = 1, hi: int = 1) -> dict:
    return {"p": p, "count": (lo, hi)}


SCENE_GRAMMAR: dict[str, dict[str, Any]] = {
    "office": {
        "room_size": ((4.5, 6.0), (4.0, 5.0)),
        "furniture": {"desk": _f(1.0, 1, 2), "chair": _f(0.95, 1, 2), "shelf": _f(0.7, 1, 2),
                      "cabinet": _f(0.6, 1, 1)},
        "objects": {
            "desk": {"monitor": _f(0.8), "keyboard": _f(0.7), "mouse": _f(0.65), "cup": _f(0.5),
                     "laptop": _f(0.35), "book": _f(0.4, 1, 2), "lamp": _f(0.25), "phone": _f(0.3),
                     "bottle": _f(0.3), "plant": _f(0.2)},
            "shelf": {"book": _f(0.95, 3, 8), "plant": _f(0.3), "bottle": _f(0.15), "vase": _f(0.2)},
            "cabinet": {"plant": _f(0.4), "book": _f(0.5, 1, 4), "bottle": _f(0.3), "lamp": _f(0.2),
                        "cup": _f(0.2)},
        },
    },
    "conference_room": {
        "room_size": ((5.0, 7.0), (4.5, 5.5)),
        "furniture": {"table": _f(1.0, 1, 1), "chair": _f(1.0, 4, 6), "cabinet": _f(0.5, 1, 1),
                      "shelf": _f(0.3, 1, 1)},
        "objects": {
            "table": {"laptop": _f(0.7, 1, 2), "cup": _f(0.7, 1, 3), "bottle": _f(0.6, 1, 3), "book": _f(0.3),
                      "phone": _f(0.4, 1, 2), "keyboard": _f(0.1), "mouse": _f(0.15)},
            "cabinet": {"tv": _f(0.5), "plant": _f(0.4), "cup": _f(0.3, 1, 2), "bottle": _f(0.3, 1, 2)},
            "shelf": {"book": _f(0.9, 3, 8), "vase": _f(0.3)},
        },
    },
    "bedroom": {
        "room_size": ((3.8, 5.0), (3.6, 4.5)),
        "furniture": {"bed": _f(1.0), "nightstand": _f(0.9, 1, 2), "cabinet": _f(0.6), "desk": _f(0.3),
                      "chair": _f(0.3), "shelf": _f(0.4)},
        "objects": {
            "nightstand": {"lamp": _f(0.75), "book": _f(0.5, 1, 2), "phone": _f(0.4), "cup": _f(0.3)},
            "desk": {"laptop": _f(0.5), "lamp": _f(0.4), "book": _f(0.5, 1, 2), "cup": _f(0.3)},
            "cabinet": {"tv": _f(0.3), "plant": _f(0.3), "vase": _f(0.3), "book": _f(0.4, 1, 3)},
            "shelf": {"book": _f(0.9, 3, 7), "plant": _f(0.3)},
        },
    },
    "living_room": {
        "room_size": ((4.5, 6.5), (4.0, 5.5)),
        "furniture": {"sofa": _f(1.0, 1, 2), "coffee_table": _f(0.9), "cabinet": _f(0.85), "shelf": _f(0.6),
                      "chair": _f(0.4, 1, 2)},
        "objects": {
            "coffee_table": {"cup": _f(0.5, 1, 2), "book": _f(0.4, 1, 2), "bowl": _f(0.3), "plant": _f(0.3),
                             "phone": _f(0.3), "vase": _f(0.2)},
            "cabinet": {"tv": _f(0.85), "plant": _f(0.4), "vase": _f(0.3), "book": _f(0.4, 1, 3)},
            "shelf": {"book": _f(0.9, 3, 8), "plant": _f(0.4), "vase": _f(0.3)},
        },
    },
    "kitchen": {
        "room_size": ((3.5, 5.0), (3.5, 4.5)),
        "furniture": {"counter": _f(1.0, 1, 2), "refrigerator": _f(0.95), "table": _f(0.6), "chair": _f(0.6, 1, 3),
                      "cabinet": _f(0.4)},
        "objects": {
            "counter": {"bottle": _f(0.7, 1, 3), "cup": _f(0.5, 1, 2), "bowl": _f(0.5), "plate": _f(0.5, 1, 2),
                        "plant": _f(0.2)},
            "table": {"plate": _f(0.6, 1, 3), "cup": _f(0.5, 1, 2), "bowl": _f(0.4), "bottle": _f(0.4)},
            "cabinet": {"bowl": _f(0.5, 1, 2), "plate": _f(0.4, 1, 3), "bottle": _f(0.4, 1, 2)},
        },
    },
    "bathroom": {
        "room_size": ((2.6, 3.6), (2.6, 3.4)),
        "furniture": {"toilet": _f(1.0), "sink": _f(0.95), "bathtub": _f(0.6), "cabinet": _f(0.3)},
        "objects": {
            "sink": {"bottle": _f(0.7, 1, 2), "cup": _f(0.4)},
            "cabinet": {"bottle": _f(0.5, 1, 3), "cup": _f(0.3)},
        },
    },
    "dining_room": {
        "room_size": ((4.0, 5.5), (3.8, 5.0)),
        "furniture": {"table": _f(1.0), "chair": _f(1.0, 4, 6), "cabinet": _f(0.6), "shelf": _f(0.3)},
        "objects": {
            "table": {"plate": _f(0.8, 2, 4), "bowl": _f(0.6, 1, 2), "cup": _f(0.6, 1, 3), "bottle": _f(0.5),
                      "vase": _f(0.4), "plant": _f(0.2)},
            "cabinet": {"vase": _f(0.4), "plate": _f(0.4, 1, 3), "bowl": _f(0.3), "bottle": _f(0.3, 1, 2)},
            "shelf": {"book": _f(0.6, 2, 6), "vase": _f(0.4), "plant": _f(0.3)},
        },
    },
}


SCENE_ALIASES = {"conference": "conference_room", "meeting_room": "conference_room", "living": "living_room",
                 "lounge": "living_room", "dining": "dining_room", "bath": "bathroom", "study": "office"}


def normalise_scene_type(name: str) -> str:
    """'Conference room' / 'conference-room' / 'conference' -> 'conference_room'; ValueError if unknown."""
    key = str(name).strip().lower().replace(" ", "_").replace("-", "_")
    key = SCENE_ALIASES.get(key, key)
    if key not in SCENE_GRAMMAR:
        raise ValueError(f"scene type must be one of {list(SCENE_TYPES)}, got {name!r}")
    return key


def supporter_categories() -> set[str]:
    """Every category that carries small objects in some scene type."""
    return {s for g in SCENE_GRAMMAR.values() for s in g["objects"]}
