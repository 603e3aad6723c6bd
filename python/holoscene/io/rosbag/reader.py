"""Opening ROS bags (rosbags, no ROS install), choosing topics and streaming messages with clear errors.

A bag is told by its path: a ROS 1 ``.bag`` file, a ROS 2 bag folder (with ``metadata.yaml``), or a single
ROS 2 storage file (``.db3`` SQLite or ``.mcap``; a file inside a bag folder opens the folder).
"""
from __future__ import annotations

import os
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

__all__ = ["is_bag", "Bag", "BagError", "require_rosbags", "header_stamp", "stamp_seconds"]

_SUFFIXES = (".bag", ".db3", ".mcap")


class BagError(ValueError):
    """A bag that cannot be read as asked (no matching topic, truncated, bad message)."""


def require_rosbags():
    """The rosbags package, or ImportError saying how to install it."""
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:
        raise ImportError("reading ROS bags needs the rosbags package: pip install 'holoscene[ros]' "
                          "(or pip install rosbags)") from None
    return AnyReader


def is_bag(path: str | os.PathLike) -> bool:
    """True for a ``.bag``/``.db3``/``.mcap`` file or a directory holding ``metadata.yaml`` (ROS 2 bag)."""
    p = Path(path)
    if p.is_dir():
        return (p / "metadata.yaml").is_file()
    return p.suffix.lower() in _SUFFIXES


def _reader_path(p: Path) -> Path:
    if p.is_file() and p.suffix in (".db3", ".mcap") and (p.parent / "metadata.yaml").is_file():
        return p.parent  # a storage file of a bag folder: the folder has the metadata (types, QoS)
    return p


class Bag:
    """An open bag: ``topics`` (name -> message type), ``select`` a topic, ``messages`` on topics.

    Use as a context manager. Message types are ROS 2 style names (``sensor_msgs/msg/LaserScan``) for ROS 1
    bags too (rosbags normalises them).
    """

    def __init__(self, path: str | os.PathLike) -> None:
        AnyReader = require_rosbags()
        from rosbags.typesys import Stores, get_typestore

        self.path = Path(path)
        if not self.path.exists():
            raise OSError(f"bag {str(self.path)!r} does not exist")
        if not is_bag(self.path):
            raise ValueError(f"{str(self.path)!r} is not a ROS bag (a .bag, .db3 or .mcap file, or a ROS 2 bag "
                             "folder with metadata.yaml)")
        rp = _reader_path(self.path)
        store = Stores.ROS1_NOETIC if rp.suffix == ".bag" else Stores.ROS2_HUMBLE
        try:
            self._reader = AnyReader([rp], default_typestore=get_typestore(store))
            self._reader.open()
        except Exception as exc:  # rosbags raises its own error types (and struct/zstd errors on torn files)
            raise BagError(f"{self.path}: cannot open the bag (truncated or not a bag?): "
                           f"{type(exc).__name__}: {exc}") from None
        self.topics: dict[str, str] = {}
        self.counts: dict[str, int] = {}
        for c in self._reader.connections:
            self.topics.setdefault(c.topic, c.msgtype)
            self.counts[c.topic] = self.counts.get(c.topic, 0) + int(c.msgcount)

    def close(self) -> None:
        """Close the bag file."""
        self._reader.close()

    def __enter__(self) -> "Bag":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def of_types(self, msgtypes: Iterable[str]) -> list[str]:
        """Topics whose message type is one of ``msgtypes`` (sorted)."""
        want = set(msgtypes)
        return sorted(t for t, m in self.topics.items() if m in want)

    def select(self, msgtypes: Iterable[str], flag: str, given: str | None, what: str,
               candidates: list[str] | None = None, required: bool = True) -> str | None:
        """The topic to read: ``given`` (checked), else the only topic of the types (or of ``candidates``).
        No or several candidates: BagError naming them and ``flag`` (None instead when not ``required`` and
        there is none)."""
        msgtypes = tuple(msgtypes)
        if given is not None:
            if given not in self.topics:
                raise BagError(f"{flag} {given}: no such topic in {self.path} (topics: {self._listing()})")
            if self.topics[given] not in msgtypes:
                raise BagError(f"{flag} {given}: has type {self.topics[given]}, {what} needs "
                               f"{' or '.join(msgtypes)}")
            return given
        cands = self.of_types(msgtypes) if candidates is None else candidates
        if len(cands) == 1:
            return cands[0]
        if not cands:
            if not required:
                return None
            raise BagError(f"{self.path}: no {' or '.join(msgtypes)} topic for {what} (topics: {self._listing()})")
        raise BagError(f"{self.path}: {len(cands)} topics could be {what}: {', '.join(cands)}; choose one "
                       f"with {flag} TOPIC")

    def _listing(self) -> str:
        return ", ".join(f"{t} [{m}]" for t, m in sorted(self.topics.items())) or "none"

    def messages(self, topics: Iterable[str], progress: bool = False, desc: str = "reading bag"
                 ) -> Iterator[tuple[str, int, Any]]:
        """``(topic, bag time ns, deserialised message)`` on ``topics`` in bag order. A torn or undecodable
        message ends in BagError naming the topic and the message number."""
        topics = set(topics)
        conns = [c for c in self._reader.connections if c.topic in topics]
        total = sum(int(c.msgcount) for c in conns)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=total, desc=desc, unit="msg", file=sys.stderr, leave=False)
        n, topic = 0, "?"
        try:
            it = self._reader.messages(connections=conns)
            while True:
                try:
                    conn, t, raw = next(it)
                except StopIteration:
                    break
                topic = conn.topic
                try:
                    msg = self._reader.deserialize(raw, conn.msgtype)
                except Exception as exc:
                    raise BagError(f"{self.path}: topic {topic}: message #{n + 1} ({conn.msgtype}) cannot be "
                                   f"decoded: {exc}") from None
                n += 1
                if bar is not None:
                    bar.update(1)
                yield topic, t, msg
        except BagError:
            raise
        except Exception as exc:
            raise BagError(f"{self.path}: reading stopped after {n} messages (last topic {topic}; truncated "
                           f"bag?): {type(exc).__name__}: {exc}") from None
        finally:
            if bar is not None:
                bar.close()

    def raw_messages(self, topics: Iterable[str]):
        """``(connection, bag time ns, raw bytes)``: what rosbags' own loop sees (for benchmarks)."""
        conns = [c for c in self._reader.connections if c.topic in set(topics)]
        return self._reader.messages(connections=conns)

    def deserialize(self, raw, msgtype: str):
        """A raw message of type ``msgtype`` as a message object."""
        return self._reader.deserialize(raw, msgtype)


def header_stamp(msg) -> float:
    """The message's header stamp in seconds."""
    return stamp_seconds(msg.header.stamp)


def stamp_seconds(s) -> float:
    """A ROS time in seconds: integer nanoseconds / 1e9 (correctly rounded, so a stamp written from the text
    ``1.033333`` reads back as ``float("1.033333")``)."""
    return (int(s.sec) * 1_000_000_000 + int(s.nanosec)) / 1e9
