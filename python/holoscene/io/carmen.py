"""CARMEN laser logs: reader and writer.

The reader parses these lines (others, e.g. ODOM, RAWLASER, ROBOTLASER1, are skipped and counted in
``CarmenLog.skipped``); :func:`write_carmen` writes them, and :class:`CarmenWriter` also ODOM and
ROBOTLASER1 messages, in any order::

    # comment
    PARAM name value [host timestamp]
    FLASER n r1 .. rn x y theta odom_x odom_y odom_theta ipc_timestamp host logger_timestamp

``x y theta`` is the pose of the laser in the world (CARMEN logs store the laser pose, i.e. the odometry
pose moved forward by ``robot_frontlaser_offset``), ``odom_*`` the robot odometry pose.

Beam angles: the ``n`` beams are spread evenly over the field of view, from ``-fov/2`` (right) to ``+fov/2``
(left), both ends included. The field of view is 180 deg unless a PARAM gives it
(``robot_front_laser_fov`` / ``laser_front_laser_fov`` in degrees; or ``laser_front_laser_resolution``
in degrees per beam, fov = resolution * (n - 1)).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .atomic import atomic_write_bytes

__all__ = ["LaserScan", "CarmenLog", "CarmenWriter", "read_carmen", "write_carmen", "beam_angles", "fov_from_params"]

_FOV_PARAMS = ("robot_front_laser_fov", "laser_front_laser_fov", "robot_frontlaser_fov", "laser_frontlaser_fov")
_RES_PARAMS = ("laser_front_laser_resolution", "robot_front_laser_resolution", "laser_frontlaser_resolution")
_MAXRANGE_PARAMS = ("robot_front_laser_max", "laser_front_laser_max", "robot_frontlaser_max", "laser_frontlaser_max")


@dataclass
class LaserScan:
    """One FLASER reading."""

    ranges: np.ndarray  #: float64 (N,), metres
    angles: np.ndarray  #: float64 (N,), radians in the laser frame (x forward, y left)
    laser_pose: tuple[float, float, float]  #: (x, y, theta) of the laser in the world
    odom_pose: tuple[float, float, float]  #: (x, y, theta) of the robot odometry
    timestamp: float  #: ipc timestamp, seconds
    line_number: int  #: 1-based line in the log
    host: str = "nohost"
    logger_timestamp: float | None = None


@dataclass
class CarmenLog:
    """Content of a CARMEN log."""

    params: dict[str, str] = field(default_factory=dict)
    scans: list[LaserScan] = field(default_factory=list)
    comments: list[str] = field(default_factory=list)
    skipped: int = 0  #: lines of other message types that were not parsed
    #: (x, y, theta) of the laser on the robot base when known from elsewhere (a bag's tf); None: the
    #: ``robot_frontlaser_offset`` PARAM (straight ahead)
    mounting: tuple[float, float, float] | None = None

    @property
    def max_range(self) -> float | None:
        """Maximum laser range from the PARAM lines, if given."""
        for key in _MAXRANGE_PARAMS:
            if key in self.params:
                try:
                    v = float(self.params[key])
                except ValueError:
                    v = math.nan
                if not (math.isfinite(v) and v > 0):  # 0 silently became the 80 m default
                    raise ValueError(f"PARAM {key} must be a finite range > 0 (m), got {self.params[key]!r}")
                return v
        return None

    @property
    def laser_offset(self) -> float:
        """Forward offset of the front laser from the robot centre (``robot_frontlaser_offset``), 0 if absent."""
        for key in ("robot_frontlaser_offset", "robot_front_laser_offset"):
            if key in self.params:
                try:
                    return float(self.params[key])
                except ValueError:
                    return 0.0
        return 0.0


    def T_base_laser(self) -> np.ndarray:
        """3x3 SE(2) pose of the laser on the robot base (``mounting``, else ``robot_frontlaser_offset``)."""
        x, y, th = self.mounting if self.mounting is not None else (self.laser_offset, 0.0, 0.0)
        c, s = math.cos(th), math.sin(th)
        return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def fov_from_params(params: dict[str, str], n: int) -> float:
    """Field of view in radians for a scan of ``n`` beams given the log's PARAMs (default 180 deg)."""
    for key in _FOV_PARAMS:
        if key in params:
            try:
                fov = float(params[key])
            except ValueError:
                fov = math.nan
            if not (math.isfinite(fov) and 0 < fov <= 360):  # NaN gave NaN angles, an error far away
                raise ValueError(f"PARAM {key} must be a number of degrees in (0, 360], got {params[key]!r}")
            return math.radians(fov)
    for key in _RES_PARAMS:
        if key in params:
            try:
                res = float(params[key])
            except ValueError:
                res = math.nan
            if not (math.isfinite(res) and res > 0 and res * (n - 1) <= 360):
                raise ValueError(f"PARAM {key} must be a number of degrees > 0 (at most 360 over the scan), "
                                 f"got {params[key]!r}")
            return math.radians(res * (n - 1))
    return math.pi


def beam_angles(n: int, fov: float = math.pi) -> np.ndarray:
    """Angles of ``n`` beams evenly spread from ``-fov/2`` (right) to ``+fov/2`` (left), both included, float64 (n,).
    A 360 deg field of view gives ``n`` distinct beams ``-pi + k * 2 pi / n``."""
    if n <= 0:
        raise ValueError(f"n must be positive, got {n}")
    if n == 1:
        return np.zeros(1)
    if fov >= 2.0 * math.pi - 1e-9:  # a full turn: n distinct beams, the last one a step short of the first
        return -math.pi + fov / n * np.arange(n)
    return np.linspace(-fov / 2.0, fov / 2.0, n)


def _floats(tokens: list[str], what: str, lineno: int) -> list[float]:
    out = []
    for i, tok in enumerate(tokens):
        try:
            v = float(tok)
        except ValueError:
            raise ValueError(f"line {lineno}: {what} #{i + 1} is not a number: {tok!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"line {lineno}: {what} #{i + 1} is not finite: {tok!r}")
        out.append(v)
    return out


def read_carmen(path: str | os.PathLike) -> CarmenLog:
    """Read a CARMEN log (FLASER, PARAM and ``#`` lines).

    Raises OSError if the file cannot be read and ValueError (with the 1-based line number) for a malformed
    PARAM or FLASER line.
    """
    p = Path(path)
    if not p.is_file():
        raise OSError(f"path: CARMEN log {str(p)!r} does not exist or is not a file")
    log = CarmenLog()
    pending: list[tuple[int, list[float], list[str]]] = []  # (lineno, ranges, tail) until params are all read
    with open(p, "r", encoding="utf-8", errors="replace") as fh:
        for lineno, raw in enumerate(fh, start=1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith("#"):
                log.comments.append(line[1:].strip())
                continue
            tokens = line.split()
            kind = tokens[0]
            if kind == "PARAM":
                if len(tokens) < 3:
                    raise ValueError(f"line {lineno}: PARAM needs a name and a value, got {line!r}")
                log.params[tokens[1]] = tokens[2]
                continue
            if kind != "FLASER":
                log.skipped += 1
                continue
            if len(tokens) < 2:
                raise ValueError(f"line {lineno}: FLASER without a beam count")
            try:
                n = int(tokens[1])
            except ValueError:
                raise ValueError(f"line {lineno}: FLASER beam count is not an integer: {tokens[1]!r}") from None
            if n <= 0:
                raise ValueError(f"line {lineno}: FLASER beam count must be positive, got {n}")
            expected = 2 + n + 6 + 3
            if len(tokens) != expected:
                hint = " (beam count does not match the readings?)" if len(tokens) > expected else ""
                raise ValueError(
                    f"line {lineno}: FLASER with {n} beams needs {expected} fields "
                    f"(FLASER n r1..rn x y theta odom_x odom_y odom_theta t host t), got {len(tokens)}{hint}")
            ranges = _floats(tokens[2:2 + n], "range", lineno)
            if any(r < 0 for r in ranges):
                i = next(i for i, r in enumerate(ranges) if r < 0)
                raise ValueError(f"line {lineno}: range #{i + 1} is negative: {ranges[i]}")
            pose = _floats(tokens[2 + n:2 + n + 6], "pose field", lineno)
            ts = _floats(tokens[2 + n + 6:2 + n + 7], "timestamp", lineno)
            host = tokens[2 + n + 7]
            lts = _floats(tokens[2 + n + 8:2 + n + 9], "logger timestamp", lineno)[0]
            pending.append((lineno, ranges, pose + ts + [host, lts]))
    fov_cache: dict[int, np.ndarray] = {}
    try:
        log.max_range  # noqa: B018 -- a bad PARAM is an error of this file, not of a later stage
        for lineno, ranges, tail in pending:
            n = len(ranges)
            if n not in fov_cache:
                fov_cache[n] = beam_angles(n, fov_from_params(log.params, n))
    except ValueError as exc:
        raise ValueError(f"{str(p)!r}: {exc}") from None
    for lineno, ranges, tail in pending:
        n = len(ranges)
        log.scans.append(LaserScan(
            ranges=np.asarray(ranges, dtype=np.float64),
            angles=fov_cache[n].copy(),
            laser_pose=(tail[0], tail[1], tail[2]),
            odom_pose=(tail[3], tail[4], tail[5]),
            timestamp=tail[6],
            line_number=lineno,
            host=tail[7],
            logger_timestamp=tail[8],
        ))
    return log


def _fmt(v: float) -> str:
    return f"{v:.6f}"


def _pose3(pose, name: str) -> list[float]:
    p = [float(v) for v in pose]
    if len(p) != 3:
        raise ValueError(f"{name} must be (x, y, theta), got {len(p)} values")
    if not all(math.isfinite(v) for v in p):  # the reader rejects what this would write
        raise ValueError(f"{name} must be finite, got {p}")
    return p


def _stamp(t, name: str) -> float:
    t = float(t)
    if not math.isfinite(t):
        raise ValueError(f"{name} must be finite, got {t}")
    return t


def _host(host, name: str = "host") -> str:
    if not isinstance(host, str) or not host or any(ch.isspace() for ch in host):
        raise ValueError(f"{name} must be a non-empty string without spaces, got {host!r}")
    return host


class CarmenWriter:
    """Builds a CARMEN log message by message and writes it atomically on :meth:`save`.

    ``comments`` become ``#`` lines and ``params`` ``PARAM name value host 0`` lines, in that order; then
    :meth:`flaser`, :meth:`odom` and :meth:`robotlaser1` append messages in call order. ``host`` is the
    ipc hostname written on every line. ``range_decimals``: readings are written with that many decimals;
    None (default) writes a reading that is a whole number of millimetres with 3 decimals, others with 6.
    """

    def __init__(self, comments=(), params: dict | None = None, host: str = "nohost",
                 range_decimals: int | None = None) -> None:
        self.host = _host(host)
        self.range_decimals = range_decimals
        self._lines: list[str] = []
        for c in comments:
            self.comment(c)
        for k, v in (params or {}).items():
            self.param(k, v)

    def comment(self, text) -> None:
        """``# text`` (one line per line of the text)."""
        for part in str(text).splitlines() or [""]:
            self._lines.append(f"# {part}")

    def param(self, name, value) -> None:
        """``PARAM name value host 0``."""
        k, v = str(name), str(value)
        if not k or any(ch.isspace() for ch in k) or not v or any(ch.isspace() for ch in v):
            raise ValueError(f"params: name and value must be non-empty without spaces, got {k!r}: {v!r}")
        self._lines.append(f"PARAM {k} {v} {self.host} 0")

    def _ranges(self, ranges) -> tuple[int, str]:
        r = np.asarray(ranges, dtype=np.float64)
        if r.ndim != 1 or r.size == 0:
            raise ValueError(f"ranges must be a non-empty 1-D array, got shape {r.shape}")
        if not np.all(np.isfinite(r)) or np.any(r < 0):
            raise ValueError("ranges must be finite and non-negative")
        if self.range_decimals is None:
            text = " ".join(f"{v:.3f}" if v == round(v, 3) else f"{v:.6f}" for v in r.tolist())
        else:
            text = " ".join(f"{v:.{self.range_decimals}f}" for v in r.tolist())
        return r.size, text

    def flaser(self, ranges, laser_pose, odom_pose, timestamp: float, host: str | None = None,
               logger_timestamp: float | None = None) -> None:
        """``FLASER n r1..rn x y theta odom_x odom_y odom_theta ipc_timestamp ipc_hostname logger_timestamp``
        (``host`` defaults to the writer's, ``logger_timestamp`` to ``timestamp``)."""
        n, r = self._ranges(ranges)
        lp = _pose3(laser_pose, "laser_pose")
        op = _pose3(odom_pose, "odom_pose")
        ts = _stamp(timestamp, "timestamp")
        lts = ts if logger_timestamp is None else _stamp(logger_timestamp, "logger_timestamp")
        fields = ["FLASER", str(n), r] + [_fmt(v) for v in lp + op]
        fields += [_fmt(ts), self.host if host is None else _host(host), _fmt(lts)]
        self._lines.append(" ".join(fields))

    def odom(self, x: float, y: float, theta: float, tv: float, rv: float, accel: float, t: float) -> None:
        """``ODOM x y theta tv rv accel ipc_timestamp ipc_hostname logger_timestamp``."""
        self._lines.append(f"ODOM {x:.6f} {y:.6f} {theta:.6f} {tv:.6f} {rv:.6f} {accel:.6f} {t:.6f} {self.host} "
                           f"{t:.6f}")

    def robotlaser1(self, ranges, start_angle: float, fov: float, resolution: float, max_range: float,
                    accuracy: float, laser_pose, robot_pose, tv: float, rv: float, t: float,
                    laser_type: int = 0) -> None:
        """``ROBOTLASER1 laser_type start_angle field_of_view angular_resolution maximum_range accuracy
        remission_mode num_readings r1..rn num_remissions laser_x laser_y laser_theta robot_x robot_y
        robot_theta laser_tv laser_rv forward_safety_dist side_safety_dist turn_axis ipc_timestamp
        ipc_hostname logger_timestamp`` (angles in radians, no remissions)."""
        n, r = self._ranges(ranges)
        lx, ly, lth = _pose3(laser_pose, "laser_pose")
        rx, ry, rth = _pose3(robot_pose, "robot_pose")
        self._lines.append(
            f"ROBOTLASER1 {laser_type} {start_angle:.9f} {fov:.9f} {resolution:.9f} {max_range:g} {accuracy:g} 0 "
            f"{n} {r} 0 {lx:.6f} {ly:.6f} {lth:.6f} {rx:.6f} {ry:.6f} {rth:.6f} {tv:.6f} {rv:.6f} "
            f"0.0 0.0 1000000.0 {t:.6f} {self.host} {t:.6f}")

    def text(self) -> str:
        """The log so far."""
        return "".join(line + "\n" for line in self._lines)

    def save(self, path: str | os.PathLike) -> None:
        """Write the log atomically."""
        atomic_write_bytes(path, self.text().encode("utf-8"))


def write_carmen(path: str | os.PathLike, log: CarmenLog | None = None, *,
                 scans: list[LaserScan] | None = None, params: dict[str, str] | None = None,
                 comments: list[str] | None = None) -> None:
    """Write a CARMEN log (atomically): comments, then PARAM lines, then one FLASER line per scan.

    Either pass a ``CarmenLog`` or ``scans``/``params``/``comments``. The beam angles of each scan must be
    the evenly spread CARMEN angles for the field of view written in the params (a ``robot_front_laser_fov``
    PARAM is added when the scans do not span 180 deg), otherwise ValueError. For ODOM / ROBOTLASER1
    messages or message-by-message writing use :class:`CarmenWriter`.
    """
    if log is not None:
        scans = log.scans if scans is None else scans
        params = log.params if params is None else params
        comments = log.comments if comments is None else comments
    scans = list(scans or [])
    params = dict(params or {})
    comments = list(comments or [])
    # Field of view: check every scan has evenly spread angles symmetric around 0 and a common fov.
    fov = None
    for i, s in enumerate(scans):
        r = np.asarray(s.ranges, dtype=np.float64)
        a = np.asarray(s.angles, dtype=np.float64)
        if r.ndim != 1 or a.shape != r.shape or r.size == 0:
            raise ValueError(f"scans[{i}]: ranges and angles must be non-empty 1-D arrays of one length, "
                             f"got {r.shape} and {a.shape}")
        if not np.all(np.isfinite(r)) or np.any(r < 0):
            raise ValueError(f"scans[{i}].ranges must be finite and non-negative")
        f = float(a[-1] - a[0]) if a.size > 1 else math.pi
        if a.size > 1 and abs(f * a.size / (a.size - 1) - 2 * math.pi) < 1e-6:
            f = 2 * math.pi  # a full turn (n distinct beams)
        if a.size > 1 and not np.allclose(a, beam_angles(a.size, f), atol=1e-6):
            raise ValueError(f"scans[{i}].angles are not evenly spread around 0 as CARMEN FLASER requires")
        if fov is None:
            fov = f
        elif abs(f - fov) > 1e-6:
            raise ValueError(f"scans[{i}] spans {math.degrees(f):.4f} deg, scans[0] spans {math.degrees(fov):.4f}; "
                             "one FLASER log has one field of view")
    if fov is not None and scans:
        n0 = len(scans[0].ranges)
        if abs(fov_from_params(params, n0) - fov) > 1e-6:
            for key in _FOV_PARAMS + _RES_PARAMS:
                params.pop(key, None)
            if abs(fov - math.pi) > 1e-9:
                params["robot_front_laser_fov"] = repr(math.degrees(fov))
    w = CarmenWriter(comments, params)
    for s in scans:
        w.flaser(s.ranges, s.laser_pose, s.odom_pose, s.timestamp, host=s.host, logger_timestamp=s.logger_timestamp)
    w.save(path)
