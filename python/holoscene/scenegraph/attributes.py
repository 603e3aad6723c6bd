"""Attribute words of system B: colour names from RGB, and the category synonyms shared by the importers and
the query parser. The same colour naming is used for the priors (labelled scenes) and for observed objects, so
their attribute values agree."""
from __future__ import annotations

import colorsys
from typing import Sequence

__all__ = ["COLOR_NAMES", "COLOR_SYNONYMS", "SIZE_WORDS", "CATEGORY_SYNONYMS", "REVERSED_WORDS", "color_name",
           "canonical_category", "attribute_of_word"]

#: Every value :func:`color_name` returns.
COLOR_NAMES = ("black", "grey", "white", "brown", "red", "orange", "yellow", "green", "blue", "purple", "pink")

#: Other colour words -> a :data:`COLOR_NAMES` value.
COLOR_SYNONYMS = {"gray": "grey", "silver": "grey", "beige": "brown", "tan": "brown", "wooden": "brown",
                  "gold": "yellow", "golden": "yellow", "navy": "blue", "violet": "purple", "maroon": "red"}

#: Size words -> the ``size`` attribute value.
SIZE_WORDS = {"small": "small", "little": "small", "tiny": "small", "large": "large", "big": "large",
              "huge": "large", "medium": "medium"}

#: Relation words whose sentence reads against the edge direction of their relation type: "A under B" is
#: support(B -> A), "A has B" / "A with B" is parent(B -> A) (model.py: edges run from the supported object
#: and from the part).
REVERSED_WORDS = frozenset({"under", "has", "with"})

#: Other words for a category -> the holoscene category word (the simulator's vocabulary where it has one).
CATEGORY_SYNONYMS: dict[str, str] = {
    "couch": "sofa", "fridge": "refrigerator", "television": "tv", "tv monitor": "tv", "cellphone": "phone",
    "cell phone": "phone", "mobile phone": "phone", "telephone": "phone", "computer mouse": "mouse",
    "screen": "monitor", "computer monitor": "monitor", "notebook computer": "laptop", "mug": "cup",
    "potted plant": "plant", "houseplant": "plant", "bookshelf": "shelf", "bookcase": "shelf",
    "shelves": "shelf", "cupboard": "cabinet", "dresser": "cabinet", "night stand": "nightstand",
    "bedside table": "nightstand", "dining table": "table", "coffee table": "coffee_table",
    "countertop": "counter", "kitchen counter": "counter", "tub": "bathtub", "bath tub": "bathtub",
    "armchair": "chair", "stool": "chair", "office chair": "chair", "dish": "plate", "keypad": "keyboard",
    "desk lamp": "lamp", "table lamp": "lamp", "doorway": "door", "mice": "mouse",
}


def canonical_category(word: str) -> str:
    """``"Coffee Table"`` -> ``"coffee_table"``, ``"couch"`` -> ``"sofa"``: lower case, synonyms resolved,
    spaces as underscores."""
    key = " ".join(str(word).strip().lower().replace("_", " ").split())
    return CATEGORY_SYNONYMS.get(key, key).replace(" ", "_")


def attribute_of_word(word: str) -> tuple[str, str] | None:
    """("color", "red") for a colour word, ("size", "small") for a size word, else None."""
    w = str(word).strip().lower()
    if w in COLOR_NAMES or w in COLOR_SYNONYMS:
        return "color", COLOR_SYNONYMS.get(w, w)
    if w in SIZE_WORDS:
        return "size", SIZE_WORDS[w]
    return None


def color_name(rgb: Sequence[float]) -> str:
    """Name of an RGB colour (0..255): black / grey / white by lightness when unsaturated, brown for dark or
    muted orange-red, else the hue's name (one of :data:`COLOR_NAMES`)."""
    if len(rgb) != 3:
        raise ValueError(f"rgb: expected 3 numbers, got {len(rgb)}")
    r, g, b = (min(max(float(c), 0.0), 255.0) / 255.0 for c in rgb)
    h, s, v = colorsys.rgb_to_hsv(r, g, b)
    if v < 0.2:
        return "black"
    if s < 0.18 or (s < 0.3 and v > 0.85):
        return "white" if v > 0.8 else ("grey" if v > 0.3 else "black")
    deg = h * 360.0
    if 10 <= deg < 50 and (v < 0.75 or s < 0.55):
        return "brown"
    for upper, name in ((15, "red"), (40, "orange"), (70, "yellow"), (165, "green"), (255, "blue"),
                        (290, "purple"), (335, "pink"), (360, "red")):
        if deg < upper:
            return name
    return "red"
