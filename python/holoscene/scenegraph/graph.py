"""Compatibility module (``holoscene.sim.indoor_world`` still imports it): the scene graph is now split into
``model`` (types and graph operations), ``serialization`` (versioned JSON) and ``networkx``. Import from
:mod:`holoscene.scenegraph` instead."""
from . import model
from .model import *  # noqa: F401,F403  (re-exported)
from .serialization import FORMAT, VERSION  # noqa: F401

__all__ = ["FORMAT", "VERSION", *model.__all__]  # the names graph.py exported before the split
