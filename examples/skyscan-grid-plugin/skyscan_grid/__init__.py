"""skyscan-grid: an example skyscan method plugin (voxel-grid segmenter + Gaussian rule)."""

from .method import GridGauss

__all__ = ["GridGauss"]
