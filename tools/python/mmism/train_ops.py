"""The trainer's fused losses in C++ (tools/mmism_train uses them when the binding is built):
photometric_error and photometric_error_backward on float32 arrays, writing into given outputs.
See help() of each function."""
from ._mmism import train_ops as _ext

photometric_error = _ext.photometric_error
photometric_error_backward = _ext.photometric_error_backward

__all__ = ["photometric_error", "photometric_error_backward"]
