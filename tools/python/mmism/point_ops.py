"""PointNet++ point ops of the C++ library (docs/model.md §8.5), with the arguments and results
of tools/mmism_ref/point_ops.py: furthest_point_sample, ball_query, three_nn on float32 numpy
arrays, (N, 3) or batched (B, N, 3). See help() of each function."""
from ._mmism import point_ops as _ext

furthest_point_sample = _ext.furthest_point_sample
ball_query = _ext.ball_query
three_nn = _ext.three_nn

__all__ = ["furthest_point_sample", "ball_query", "three_nn"]
