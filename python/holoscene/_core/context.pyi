"""
Particle-NBP kernels of the context model (private; use holoscene.context)
"""
from __future__ import annotations
import numpy
import numpy.typing
import typing
__all__: list[str] = ['PairPotential', 'context_factor', 'pair_product', 'relation_of_boxes', 'sample_votes']
class PairPotential:
    """
    What two linked classes a, b learned about each other.
    """
    def __init__(self, lo_ab: numpy.ndarray, hi_ab: numpy.ndarray, lo_ba: numpy.ndarray, hi_ba: numpy.ndarray, relation_ab: numpy.ndarray, cooccurrence: typing.SupportsFloat | typing.SupportsIndex, volume_a: typing.SupportsFloat | typing.SupportsIndex, volume_b: typing.SupportsFloat | typing.SupportsIndex, outlier: typing.SupportsFloat | typing.SupportsIndex = 0.0, box_lo: typing.Any = None, box_hi: typing.Any = None) -> None:
        ...
def context_factor(targets: numpy.ndarray, sources: numpy.ndarray, ws: numpy.ndarray, potential: PairPotential, votes: typing.SupportsInt | typing.SupportsIndex, sigma: numpy.ndarray, seed: typing.SupportsInt | typing.SupportsIndex) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    Top-down context factor of each target state given a linked class's weighted particles.
    """
def pair_product(xa: numpy.ndarray, wa: numpy.ndarray, xb: numpy.ndarray, wb: numpy.ndarray, potential: PairPotential, particles: typing.SupportsInt | typing.SupportsIndex, votes: typing.SupportsInt | typing.SupportsIndex, sigma: numpy.ndarray, exact: bool, proposals: typing.SupportsInt | typing.SupportsIndex, seed: typing.SupportsInt | typing.SupportsIndex) -> dict:
    """
    Product of two children's messages into at most `particles` pair particles: dict index_a, index_b, weight, best, best_weight, mass.
    """
def relation_of_boxes(a: numpy.ndarray, b: numpy.ndarray, contain: typing.SupportsFloat | typing.SupportsIndex = 0.8) -> int:
    """
    Relation of box a to box b ([x0, y0, x1, y1]): 0 inside, 1 around, 2 above, 3 below, 4 beside.
    """
def sample_votes(particles: numpy.ndarray, lo: numpy.ndarray, hi: numpy.ndarray, votes: typing.SupportsInt | typing.SupportsIndex, seed: typing.SupportsInt | typing.SupportsIndex) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 4]"]:
    """
    (N k, 4) stratified votes particle + offset, offset in [lo, hi].
    """
