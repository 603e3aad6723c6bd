"""The one config mechanism (holoscene.config) and its CLI: dump, --config, flag overrides, clean errors."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Literal

import pytest
import yaml

from holoscene import _core
from holoscene.cli import build_parser, main
from holoscene.commands._options import REGISTRY
from holoscene.config import Config, ConfigError, option
from holoscene.grid import SensorModel
from holoscene.pipelines.laser_map import LaserMapConfig
from holoscene.registration import ICPConfig
from holoscene.stereo import SGMConfig

from pathlib import Path

MALAGA = Path(__file__).resolve().parents[1] / "data" / "malaga_localization_demo.carmen.log"


@dataclass
class Inner(Config):
    gain: float = option(1.0, gt=0)
    mode: Literal["a", "b"] = "a"


@dataclass
class Outer(Config):
    inner: Inner = field(default_factory=Inner)
    count: int = option(3, ge=0)
    limit: float | None = None
    pair: tuple[float, float] = (0.0, 1.0)
    names: list[str] = field(default_factory=lambda: ["x"])

    def check(self) -> None:
        if self.pair[0] > self.pair[1]:
            raise ConfigError("pair", f"must be increasing, got {list(self.pair)}")


@pytest.mark.parametrize("data, message", [
    ({"inner": {"gian": 2.0}}, r"^inner.gian: unknown key \(value 2.0; did you mean gain\?\)$"),
    ({"inner": {"gain": -1}}, r"^inner.gain: must be > 0, got -1$"),
    ({"inner": {"gain": "big"}}, r"^inner.gain: expected a number, got 'big'$"),
    ({"inner": {"gain": math.nan}}, r"^inner.gain: must be finite, got nan$"),
    ({"inner": {"mode": "c"}}, r"^inner.mode: must be one of 'a', 'b', got 'c'$"),
    ({"inner": 5}, r"^inner: expected a mapping of Inner fields, got 5$"),
    ({"count": 2.5}, r"^count: expected an integer, got 2.5$"),
    ({"count": True}, r"^count: expected an integer, got True$"),
    ({"pair": [1.0]}, r"^pair: expected 2 items, got 1"),
    ({"pair": [2.0, 1.0]}, r"^pair: must be increasing, got \[2.0, 1.0\]$"),
    ({"names": ["a", 3]}, r"^names\[1\]: expected a string, got 3$"),
    ({"limit": "none"}, r"^limit: expected a number, got 'none'$"),
])
def test_bad_values_name_the_dotted_key_and_the_value(data, message):
    with pytest.raises(ConfigError, match=message):
        Outer.from_dict(data)


def test_values_are_coerced_without_loss_and_round_trip():
    cfg = Outer.from_dict({"inner": {"gain": 2}, "pair": [0, 5], "limit": None})
    assert cfg.inner.gain == 2.0 and isinstance(cfg.inner.gain, float)
    assert cfg.pair == (0.0, 5.0)
    assert Outer.from_dict(cfg.to_dict()) == cfg
    assert Outer.from_dict(yaml.safe_load(cfg.to_yaml())) == cfg
    assert cfg.updated({"inner.mode": "b", "count": 7}) == dataclasses.replace(
        cfg, inner=Inner(gain=2.0, mode="b"), count=7)
    with pytest.raises(ConfigError, match="^inner.nope: unknown key$"):
        cfg.updated({"inner.nope": 1})
    with pytest.raises(ConfigError, match="^count: not a section$"):
        cfg.updated({"count.x": 1})


def test_constructor_and_validate_apply_the_same_rules():
    with pytest.raises(ConfigError, match="count: must be >= 0, got -1"):
        Outer(count=-1)
    cfg = Outer()
    cfg.inner.gain = 0.0  # mutated after construction: validate() catches it
    with pytest.raises(ConfigError, match="gain: must be > 0"):
        cfg.validate()


def test_files_yaml_and_json(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("inner:\n  gain: 1e-4\ncount: 4\n")  # YAML 1.1 alone reads 1e-4 as a string
    assert Outer.load(p) == Outer(inner=Inner(gain=1e-4), count=4)
    j = Outer(count=9).dump(tmp_path / "c.json")
    assert Outer.load(j).count == 9
    bad = tmp_path / "bad.yaml"
    bad.write_text("inner: {gain: [1\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: not valid YAML at line 2"):
        Outer.load(bad)
    bad.write_text("inner:\n  gain: 0\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: inner.gain: must be > 0, got 0$"):
        Outer.load(bad)
    with pytest.raises(OSError, match="cannot read config"):
        Outer.load(tmp_path / "missing.yaml")


def test_rules_owned_by_the_core_arrive_with_their_key(tmp_path):
    with pytest.raises(ConfigError, match=r"^odometry.icp.trim_fraction: must be in \(0, 1\], got 1.5$"):
        LaserMapConfig.from_dict({"odometry": {"icp": {"trim_fraction": 1.5}}})
    with pytest.raises(ConfigError, match=r"^sensor_model.prob_hit: must be > 0.5"):
        LaserMapConfig.from_dict({"sensor_model": {"prob_hit": 0.4}})
    with pytest.raises(ValueError, match=r"^max_iterations: must be >= 1, got 0$"):
        ICPConfig(max_iterations=0)


def test_python_configs_mirror_the_core_structs():
    """SGMConfig and SensorModel list the C++ fields with the C++ defaults (the struct owns them)."""
    sgm_fields = _core.stereo.SGMParams.fields()  # the X-macro list (Python orders max before min disparity)
    assert sorted(f.name for f in dataclasses.fields(SGMConfig)) == sorted(name for name, _ in sgm_fields)
    assert all(getattr(SGMConfig(), name) == default for name, default in sgm_fields)
    for py_cls, core in ((SGMConfig, _core.stereo.SGMParams()), (SensorModel, _core.grid.SensorModel())):
        core_fields = {n for n in dir(core) if not n.startswith("_") and not callable(getattr(core, n))}
        assert {f.name for f in dataclasses.fields(py_cls)} == core_fields
        for f in dataclasses.fields(py_cls):
            assert getattr(py_cls(), f.name) == getattr(core, f.name), f.name


def test_every_command_dumps_a_config_that_loads_back(capsys, tmp_path):
    build_parser()
    assert {"demo", "laser-map", "stereo"} <= set(REGISTRY)
    for path, opts in REGISTRY.items():
        assert main(["config", "dump", *path.split()]) == 0
        text = capsys.readouterr().out
        f = tmp_path / (path.replace(" ", "_") + ".yaml")
        f.write_text(text)
        assert opts.config_cls.load(f) == opts.config_cls(), path
    assert main(["config", "dump", "nope"]) == 2
    assert "COMMAND must be one of" in capsys.readouterr().err


def test_flags_override_the_file_and_the_config_used_is_written(tmp_path, capsys):
    f = tmp_path / "run.yaml"
    f.write_text("resolution: 0.1\nodometry:\n  icp:\n    max_iterations: 20\n  mode: scan_to_scan\n")
    out = tmp_path / "o"
    rc = main(["laser-map", str(MALAGA), "--out", str(out), "--config", str(f), "--resolution", "0.2",
               "--method", "point_to_point", "--no-progress"])
    assert rc == 0
    used = LaserMapConfig.load(out / "laser_map_config.yaml")
    assert used.resolution == 0.2  # flag beats file
    assert used.odometry.icp.max_iterations == 20 and used.odometry.mode == "scan_to_scan"  # file beats default
    assert used.odometry.icp.method == "point_to_point"
    assert used.max_range == 80.0 and used.odometry.max_range == 80.0  # resolved from the log's PARAM
    # the written config reproduces the run
    rc = main(["laser-map", str(MALAGA), "--out", str(tmp_path / "again"), "--config",
               str(out / "laser_map_config.yaml"), "--no-progress"])
    assert rc == 0
    assert (tmp_path / "again" / "trajectory.tum").read_bytes() == (out / "trajectory.tum").read_bytes()


@pytest.mark.parametrize("text, expected", [
    ("odometry:\n  icp:\n    max_iter: 20\n", "odometry.icp.max_iter: unknown key (value 20"),
    ("resolution: abc\n", "resolution: expected a number, got 'abc'"),
    ("resolution: -1\n", "resolution: must be > 0, got -1"),
    ("sensor_model:\n  clamp_min: 0.6\n", "sensor_model.clamp_min: must be < 0.5 < clamp_max"),
])
def test_a_bad_file_exits_2_with_one_line(tmp_path, capsys, text, expected):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    rc = main(["laser-map", str(MALAGA), "--out", str(tmp_path / "o"), "--config", str(f), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert str(f) in err and expected in err
    assert not (tmp_path / "o").exists()  # failed before any work
    with pytest.raises(ConfigError):
        main(["--debug", "laser-map", str(MALAGA), "--out", str(tmp_path / "o"), "--config", str(f)])
    with pytest.raises(ConfigError):
        main(["laser-map", str(MALAGA), "--out", str(tmp_path / "o"), "--config", str(f), "--debug"])


def test_a_bad_flag_names_the_flag(tmp_path, capsys):
    rc = main(["laser-map", str(MALAGA), "--out", str(tmp_path / "o"), "--trim-fraction", "2", "--no-progress"])
    assert rc == 2 and "--trim-fraction: must be in (0, 1], got 2" in capsys.readouterr().err
