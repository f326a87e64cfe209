"""Basis functions phi(s) and phi(s, a), vectorised over a batch of states (ch. 2-3)."""

from statrl_drake.features.base import (
    ConstantFeature,
    FeatureConcat,
    GaussianKernel,
    LinearStateFeatures,
    StateActionCopy,
    StateFeatures,
    gaussian_grid_centers,
)
from statrl_drake.features.graph import (
    DiffusionWavelets,
    GeodesicGaussianKernel,
    GraphFeatures,
    GraphLaplacianEigenbasis,
    GraphNotConnectedError,
    ShiftedStateActionFeatures,
    StateGraph,
    TerminalMask,
    graph_centers,
)

__all__ = [
    "ConstantFeature",
    "DiffusionWavelets",
    "GeodesicGaussianKernel",
    "GraphFeatures",
    "GraphLaplacianEigenbasis",
    "GraphNotConnectedError",
    "ShiftedStateActionFeatures",
    "StateGraph",
    "TerminalMask",
    "graph_centers",
    "FeatureConcat",
    "GaussianKernel",
    "LinearStateFeatures",
    "StateActionCopy",
    "StateFeatures",
    "gaussian_grid_centers",
]
