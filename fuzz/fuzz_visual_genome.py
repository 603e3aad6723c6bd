"""Fuzz harness: the Visual Genome importer (scenegraph.visual_genome.import_visual_genome). The input is
objects, relationships and (optional) attributes JSON joined by NUL NUL."""
from _common import main, rejected, scratch

from holoscene.scenegraph.visual_genome import import_visual_genome


def test_one_input(data: bytes) -> None:
    parts = data.split(b"\0\0")
    paths = []
    for i, name in enumerate(("objects.json", "relationships.json", "attributes.json")):
        if i < len(parts):
            scratch(name).write_bytes(parts[i])
            paths.append(scratch(name))
    while len(paths) < 2:
        paths.append(scratch("missing.json"))
    rejected(lambda: import_visual_genome(paths[0], paths[1], paths[2] if len(paths) > 2 else None))


if __name__ == "__main__":
    main(test_one_input)
