"""io.read_json, the one JSON file reader behind the context model, labelled scenes, priors, Visual Genome and
tracks files: every bad file is an OSError or ValueError naming the file and its kind."""
import pytest

from holoscene.context import ContextModel
from holoscene.io.jsonfile import read_json
from holoscene.scenegraph.priors import ScenePriors
from holoscene.track.io import read_tracks


def test_reads_json(tmp_path):
    (tmp_path / "a.json").write_text('{"x": [1, 2.5, null]}')
    assert read_json(tmp_path / "a.json", "thing") == {"x": [1, 2.5, None]}


@pytest.mark.parametrize("content,message", [
    (b'{"x": [1, 2', "not valid JSON"),           # truncated
    (b"", "not valid JSON"),                     # empty
    (b'{"x": "\xff\xfe"}', "not UTF-8 text"),    # a byte that is not UTF-8
    (b"[" * 200000, "not valid JSON .nested too deeply"),      # deeper than the parser's recursion limit
], ids=["truncated", "empty", "not-utf8", "deep"])
def test_bad_content_is_a_value_error_naming_the_file(tmp_path, content, message):
    p = tmp_path / "bad.json"
    p.write_bytes(content)
    with pytest.raises(ValueError, match=f"thing .*bad.json: {message}"):
        read_json(p, "thing")


def test_missing_file_and_directory_are_os_errors(tmp_path):
    with pytest.raises(OSError, match="cannot read thing .*missing.json"):
        read_json(tmp_path / "missing.json", "thing")
    with pytest.raises(OSError, match="cannot read thing"):
        read_json(tmp_path, "thing")


@pytest.mark.parametrize("load,kind", [(ContextModel.load, "context model"), (ScenePriors.load, "priors"),
                                       (read_tracks, "tracks")])
def test_the_readers_use_it(tmp_path, load, kind):
    p = tmp_path / "m.json"
    p.write_bytes(b"\xff{")
    with pytest.raises(ValueError, match=f"{kind} .*m.json: not UTF-8"):
        load(p)
