"""Natural-language object queries on a scene graph: "the mouse on the desk in the conference room".

A query is ``[attribute]* object (relation [attribute]* object)* [in|at [the] room]``: the head object, a chain
of relations to further objects, and optionally a room (a scene type, "conference room", or a room id); or a
room alone ("go to the kitchen": the room's box centre is the goal). Articles and "find", "where is", "go to"
... are ignored. Relation words are Table I's (``model.RELATION_WORDS``);
"A on B" needs the edge support(A -> B), "A under B" / "A has B" / "A with B" the reversed edge, adjacency
words need an adjacency edge either way. Attributes are colour words (matched against the object's ``color``
attribute or its RGB named by :func:`.attributes.color_name`) and size words (the ``size`` attribute, else the
object's volume against the median of its category in the graph).

:func:`parse_query` raises ValueError naming an unknown word; :func:`resolve_query` returns the matching
objects with their 3D positions (navigation goals) or, when none matches, the nearest misses (objects of the
head category ranked by how many constraints they meet, with the constraints they fail).
"""
from __future__ import annotations

import re
import statistics
from dataclasses import dataclass, field
from typing import Iterable

from .attributes import (CATEGORY_SYNONYMS, COLOR_NAMES, COLOR_SYNONYMS, REVERSED_WORDS, SIZE_WORDS,
                         attribute_of_word, canonical_category, color_name)
from .model import RELATION_WORDS, SCENE_TYPES, ObjectNode, RoomNode, SceneGraph

__all__ = ["QueryTerm", "QueryLink", "Query", "QueryMatch", "QueryResult", "parse_query", "resolve_query",
           "query_graph"]

_FILLER = ("please", "find", "show", "me", "where", "is", "are", "the", "a", "an", "go", "to", "navigate",
           "take", "locate", "get", "there", "any", "some", "all", "every", "each", "this", "that", "my")
_FILLER_PHRASES = ("where is", "where are", "go to", "navigate to", "take me to", "show me", "find me",
                   "is there", "are there")
_ROOM_ALIASES = {"meeting room": "conference_room", "conference": "conference_room", "lounge": "living_room",
                 "living": "living_room", "study": "office", "dining": "dining_room", "bath room": "bathroom",
                 "bed room": "bedroom"}
_ROOM_WORDS = ("in", "inside", "at", "inside of")


@dataclass
class QueryTerm:
    """One object of a query: category and attribute words."""
    category: str
    attributes: dict[str, str] = field(default_factory=dict)

    def describe(self) -> str:
        """The term as words (attributes, then the category)."""
        return " ".join([*self.attributes.values(), self.category])


@dataclass
class QueryLink:
    """A relation word between two query terms, its relation type and direction."""
    word: str  # the specific word as written ("on", "next to")
    type: str  # its abstract relation type
    reversed: bool  # the edge runs from the right object to the left one


@dataclass
class Query:
    """A parsed query: the head object first, the links between terms, an optional room."""
    text: str
    terms: list[QueryTerm]  # head object first
    links: list[QueryLink]  # links[i] joins terms[i] and terms[i + 1]
    room: str | None = None  # a scene type or a room id

    def describe(self) -> str:
        """The parsed query as a phrase."""
        if not self.terms:
            return str(self.room)
        parts = [self.terms[0].describe()]
        for link, term in zip(self.links, self.terms[1:]):
            parts += [link.word, term.describe()]
        if self.room:
            parts += ["in", self.room]
        return " ".join(parts)

    def to_dict(self) -> dict:
        """The parsed query as JSON-ready data."""
        return {"objects": [{"category": t.category, "attributes": t.attributes} for t in self.terms],
                "relations": [{"word": l.word, "type": l.type, "reversed": l.reversed} for l in self.links],
                "room": self.room}


@dataclass
class QueryMatch:
    """One answer: the matched node, the witnesses of the other terms, its room's type."""
    object: ObjectNode | RoomNode  # a room for a query that names only a room ("go to the kitchen")
    chain: list[str]  # ids of the objects matched to terms[1:] (one witness each)
    room_scene_type: str | None
    failed: list[str] = field(default_factory=list)  # for a miss: the constraints it does not meet

    def to_dict(self) -> dict:
        """The match as JSON-ready data (box rounded to 1e-4)."""
        o = self.object
        box = o.box
        pos = [round(v, 4) for v in box.center] if box is not None else None
        size = [round(v, 4) for v in box.size] if box is not None else None
        if isinstance(o, RoomNode):
            return {"id": o.id, "kind": "room", "position": pos, "size": size, "scene_type": o.scene_type}
        return {"id": o.id, "kind": "object", "category": o.category, "position": pos, "size": size,
                "room": o.room, "scene_type": self.room_scene_type, "chain": self.chain,
                **({"failed": self.failed} if self.failed else {})}


@dataclass
class QueryResult:
    """The answers to one query, the nearest misses when there is none, a message."""
    query: Query
    matches: list[QueryMatch]
    nearest_misses: list[QueryMatch]
    message: str = ""

    @property
    def found(self) -> bool:
        """Whether the query matched anything."""
        return bool(self.matches)

    def to_dict(self) -> dict:
        """The result as JSON-ready data."""
        return {"query": self.query.text, "parsed": self.query.to_dict(), "found": self.found,
                "matches": [m.to_dict() for m in self.matches],
                "nearest_misses": [m.to_dict() for m in self.nearest_misses], "message": self.message}


# ---- parsing --------------------------------------------------------------------------------------
def _vocabulary(categories: Iterable[str], room_ids: Iterable[str]) -> list[tuple[tuple[str, ...], str, object]]:
    """(phrase tokens, kind, value) for every known phrase, longest first."""
    entries: dict[tuple[str, ...], tuple[str, object]] = {}

    def add(phrase: str, kind: str, value: object) -> None:
        toks = tuple(phrase.lower().replace("_", " ").split())
        if toks and toks not in entries:
            entries[toks] = (kind, value)

    for phrase in _FILLER_PHRASES:
        add(phrase, "filler", None)
    for w, t in RELATION_WORDS.items():
        add(w, "relation", (w, t))
    for s in SCENE_TYPES:
        add(s, "room", s)
    for w, s in _ROOM_ALIASES.items():
        add(w, "room", s)
    for r in room_ids:
        entries.setdefault((r.lower(),), ("room", r))
    cats = {canonical_category(c) for c in categories} | set(CATEGORY_SYNONYMS.values())
    for c in sorted(cats):
        add(c, "object", c)
        words = c.replace("_", " ").split()
        for plural in (words[-1] + "s", words[-1] + "es", words[-1][:-1] + "ies" if words[-1].endswith("y") else ""):
            if plural:
                add(" ".join(words[:-1] + [plural]), "object", c)
    for w, c in CATEGORY_SYNONYMS.items():
        add(w, "object", canonical_category(c))
        add(w + "s", "object", canonical_category(c))
    for w in (*COLOR_NAMES, *COLOR_SYNONYMS, *SIZE_WORDS):
        add(w, "attribute", attribute_of_word(w))
    for w in _FILLER:
        add(w, "filler", None)
    return sorted(((k, *v) for k, v in entries.items()), key=lambda e: -len(e[0]))


def parse_query(text: str, categories: Iterable[str] = (), room_ids: Iterable[str] = ()) -> Query:
    """Parse ``text`` with the object words ``categories`` (plus the package's synonyms and the default priors'
    vocabulary) and room ids ``room_ids``; ValueError naming the unknown word or the misplaced one."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"query: expected a non-empty text, got {text!r}")
    from .priors import default_priors

    vocab = _vocabulary([*categories, *default_priors().categories], room_ids)
    tokens = re.findall(r"[a-z0-9_]+", text.lower().replace("'s", ""))
    items: list[tuple[str, object, str]] = []  # (kind, value, surface words)
    i = 0
    while i < len(tokens):
        for phrase, kind, value in vocab:
            if tuple(tokens[i:i + len(phrase)]) == phrase:
                if kind != "filler":
                    items.append((kind, value, " ".join(phrase)))
                i += len(phrase)
                break
        else:
            known = sorted({v for _, k, v in vocab if k == "object"})
            raise ValueError(f"query {text!r}: unknown word {tokens[i]!r} (objects: {', '.join(known)}; relation "
                             f"words: {', '.join(sorted(RELATION_WORDS))}; rooms: {', '.join(SCENE_TYPES)})")
    terms: list[QueryTerm] = []
    links: list[QueryLink] = []
    room = None
    attrs: dict[str, str] = {}
    pending: QueryLink | None = None
    for kind, value, surface in items:
        if kind == "attribute":
            attrs.setdefault(*value)
        elif kind == "object":
            if terms and pending is None:
                raise ValueError(f"query {text!r}: expected a relation word between {terms[-1].category!r} and "
                                 f"{surface!r}")
            if pending is not None:
                links.append(pending)
                pending = None
            terms.append(QueryTerm(value, attrs))
            attrs = {}
        elif kind == "relation":
            if not terms or pending is not None or attrs:
                raise ValueError(f"query {text!r}: relation word {surface!r} must follow an object")
            word, type_ = value
            pending = QueryLink(word, type_, word in REVERSED_WORDS)
        elif kind == "room":
            if pending is None and terms:
                raise ValueError(f"query {text!r}: say 'in the {surface}' (a room after 'in' or 'at')")
            if pending is not None and pending.word not in _ROOM_WORDS:
                raise ValueError(f"query {text!r}: a room follows 'in' or 'at', not {pending.word!r}")
            if attrs or room is not None:
                raise ValueError(f"query {text!r}: one room per query, without attributes")
            room, pending = value, None
    if not terms and room is None:
        raise ValueError(f"query {text!r}: names no object and no room")
    if pending is not None or attrs:
        raise ValueError(f"query {text!r}: ends without the object its last words refer to")
    return Query(text, terms, links, room)


# ---- resolution -----------------------------------------------------------------------------------
def _colour_of(o: ObjectNode) -> str | None:
    c = o.attributes.get("color")
    if isinstance(c, str):
        return COLOR_SYNONYMS.get(c.lower(), c.lower())
    return color_name(o.color) if o.color is not None else None


def _size_of(o: ObjectNode, graph: SceneGraph) -> str | None:
    s = o.attributes.get("size")
    if isinstance(s, str):
        return SIZE_WORDS.get(s.lower(), s.lower())
    vols = [p.box.size[0] * p.box.size[1] * p.box.size[2] for p in graph.objects.values() if p.category == o.category]
    if len(vols) < 2:
        return None
    v, med = o.box.size[0] * o.box.size[1] * o.box.size[2], statistics.median(vols)
    return "small" if v < med else ("large" if v > med else "medium")


def _attr_failures(o: ObjectNode, term: QueryTerm, graph: SceneGraph) -> list[str]:
    out = []
    for key, want in term.attributes.items():
        got = _colour_of(o) if key == "color" else _size_of(o, graph)
        if got is not None and got != want:
            out.append(f"{key} is {got}, not {want}")
    return out


def _related(graph: SceneGraph, x: str, link: QueryLink) -> set[str]:
    """Ids y with ``x link y`` in the graph."""
    out = set()
    for r in graph.relations:
        if r.type != link.type:
            continue
        if link.type == "adjacency":
            if r.source == x:
                out.add(r.target)
            elif r.target == x:
                out.add(r.source)
        elif (r.target if link.reversed else r.source) == x:
            out.add(r.source if link.reversed else r.target)
    return out


def _room_of(graph: SceneGraph, o: ObjectNode) -> str | None:
    return graph.rooms[o.room].scene_type if o.room in graph.rooms else None


def _evaluate(graph: SceneGraph, query: Query, o: ObjectNode) -> tuple[list[str], list[str]]:
    """(witness chain, failed constraints) of candidate head ``o``."""
    failed = _attr_failures(o, query.terms[0], graph)
    if query.room is not None and query.room not in (o.room, _room_of(graph, o)):
        where = f"{o.room} ({_room_of(graph, o)})" if o.room else "no room"
        failed.append(f"not in a {query.room} (in {where})")
    chain: list[str] = []
    frontier = {o.id}
    for i, link in enumerate(query.links):
        term = query.terms[i + 1]
        nxt = {y for x in frontier for y in _related(graph, x, link)
               if y in graph.objects and graph.objects[y].category == term.category
               and not _attr_failures(graph.objects[y], term, graph)}
        if not nxt:
            have = sorted({f"{graph.objects[y].category} {y}" for x in frontier for y in _related(graph, x, link)
                           if y in graph.objects})
            seen = f" ({link.word}: {', '.join(have)})" if have else ""
            failed.append(f"not {link.word} a {term.describe()}{seen}")
            break
        chain.append(sorted(nxt)[0])
        frontier = nxt
    return chain, failed


def resolve_query(graph: SceneGraph, query: Query, max_misses: int = 3) -> QueryResult:
    """Objects of ``graph`` that satisfy ``query``, or its nearest misses; the rooms for a room-only query."""
    if not query.terms:
        rooms = [r for r in graph.rooms.values() if query.room in (r.id, r.scene_type)]
        found = [QueryMatch(r, [], r.scene_type) for r in rooms]
        present = ", ".join(f"{r.id} ({r.scene_type})" for r in graph.rooms.values()) or "none"
        msg = (f"{len(found)} match(es) for {query.room!r}" if found else
               f"not found: no room {query.room!r} in the graph (its rooms: {present})")
        return QueryResult(query, found, [], msg)
    heads = [o for o in graph.objects.values() if canonical_category(o.category) == query.terms[0].category]
    matches, misses = [], []
    for o in heads:
        chain, failed = _evaluate(graph, query, o)
        (misses if failed else matches).append(QueryMatch(o, chain, _room_of(graph, o), failed))
    if matches:
        return QueryResult(query, matches, [], f"{len(matches)} match(es) for {query.describe()!r}")
    misses.sort(key=lambda m: (len(m.failed), m.object.id))
    if not heads:
        present = sorted({o.category for o in graph.objects.values()})
        msg = f"not found: no {query.terms[0].category} in the graph (its objects: {', '.join(present)})"
    else:
        msg = f"not found: no {query.describe()}; nearest misses below"
    return QueryResult(query, [], misses[:max_misses], msg)


def query_graph(graph: SceneGraph, text: str, max_misses: int = 3) -> QueryResult:
    """Parse ``text`` against ``graph``'s vocabulary and resolve it."""
    q = parse_query(text, [o.category for o in graph.objects.values()], list(graph.rooms))
    return resolve_query(graph, q, max_misses)
