"""
Particle-NBP kernels of the context model (private; use holoscene.context)
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['CONT_BINS', 'GeometryModel', 'MIN_FOOT', 'PairPotential', 'R_BINS', 'R_HI', 'R_LO', 'containment', 'context_factor', 'geometry_factors', 'pair_product', 'relation_of_boxes', 'rescore', 'sample_votes']
class PairPotential:
    """
    What two linked classes a, b learned about each other.
    """
    def __init__(self, lo_ab: numpy.ndarray, hi_ab: numpy.ndarray, lo_ba: numpy.ndarray, hi_ba: numpy.ndarray, relation_ab: numpy.ndarray, cooccurrence: typing.SupportsFloat | typing.SupportsIndex, volume_a: typing.SupportsFloat | typing.SupportsIndex, volume_b: typing.SupportsFloat | typing.SupportsIndex, outlier: typing.SupportsFloat | typing.SupportsIndex = 0.0, box_lo: typing.Any = None, box_hi: typing.Any = None) -> None:
        ...
class GeometryModel:
    """
    A learned geometry model over class indices 0 .. C-1.
    """
    def __init__(self, horizon_mean: typing.SupportsFloat | typing.SupportsIndex, horizon_std: typing.SupportsFloat | typing.SupportsIndex, r_prob: collections.abc.Sequence[typing.Any], r_any: numpy.ndarray, ground: collections.abc.Sequence[bool], cont_prob: collections.abc.Sequence[typing.Any]) -> None:
        """
        r_prob / cont_prob: per class an array of probabilities or None (no factor); ground: per class.
        """
def containment(boxes: numpy.ndarray, rank: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex] = []) -> numpy.typing.NDArray[numpy.float64]:
    """
    (N,) largest fraction of each box's area inside another (with rank: inside a better-ranked one).
    """
def context_factor(targets: numpy.ndarray, sources: numpy.ndarray, ws: numpy.ndarray, potential: PairPotential, votes: typing.SupportsInt | typing.SupportsIndex, sigma: numpy.ndarray, seed: typing.SupportsInt | typing.SupportsIndex) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    Top-down context factor of each target state given a linked class's weighted particles.
    """
def geometry_factors(model: GeometryModel, boxes: numpy.ndarray, classes: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], scores: numpy.ndarray, height: typing.SupportsFloat | typing.SupportsIndex, outlier: typing.SupportsFloat | typing.SupportsIndex, grid: typing.SupportsInt | typing.SupportsIndex = 81) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64], float]:
    """
    (geometry factors, containment factors, posterior mean horizon row) of a frame's detections.
    """
def pair_product(xa: numpy.ndarray, wa: numpy.ndarray, xb: numpy.ndarray, wb: numpy.ndarray, potential: PairPotential, particles: typing.SupportsInt | typing.SupportsIndex, votes: typing.SupportsInt | typing.SupportsIndex, sigma: numpy.ndarray, exact: bool, proposals: typing.SupportsInt | typing.SupportsIndex, seed: typing.SupportsInt | typing.SupportsIndex) -> dict:
    """
    Product of two children's messages into at most `particles` pair particles: dict index_a, index_b, weight, best, best_weight, mass.
    """
def relation_of_boxes(a: numpy.ndarray, b: numpy.ndarray, contain: typing.SupportsFloat | typing.SupportsIndex = 0.8) -> int:
    """
    Relation of box a to box b ([x0, y0, x1, y1]): 0 inside, 1 around, 2 above, 3 below, 4 beside.
    """
def rescore(scores: numpy.ndarray, lr: numpy.ndarray, f_geo: numpy.ndarray, f_cont: numpy.ndarray, calibrated: collections.abc.Sequence[bool], params: numpy.ndarray, beta: typing.SupportsFloat | typing.SupportsIndex) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]]:
    """
    (new scores, context factors) of detections: params (N, 5) = a, b, c, d, e of each calibrated one.
    """
def sample_votes(particles: numpy.ndarray, lo: numpy.ndarray, hi: numpy.ndarray, votes: typing.SupportsInt | typing.SupportsIndex, seed: typing.SupportsInt | typing.SupportsIndex) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 4]"]:
    """
    (N k, 4) stratified votes particle + offset, offset in [lo, hi].
    """
CONT_BINS: int = 10
MIN_FOOT: float = 0.001
R_BINS: int = 320
R_HI: float = 4.0
R_LO: float = -4.0
