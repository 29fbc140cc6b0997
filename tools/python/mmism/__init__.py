"""mmism from Python: the C++ indoor scene-understanding library (one ARKit frame in -> dense
depth, ADE20K-150 labels, 17-keypoint poses, 3D boxes), numpy in and out.

    import mmism
    m = mmism.Model("mmism.safetensors", threads=2)
    s = m.new_state()
    f = mmism.read_frame("scenes/41069025", "305.244")
    r = m.run(f, tasks="depth,seg,pose,det", state=s)
    r.depth, r.labels, r.people, r.boxes

Everything here is the compiled extension mmism._mmism (built by the CMake build when pybind11
is found); see help(mmism.Model), help(mmism.Result), help(mmism.point_ops), help(mmism.train_ops) and docs/python.md.
"""
from ._mmism import Error, Frame, Model, Result, State, list_frames, read_frame
from . import point_ops, train_ops

__all__ = ["Error", "Frame", "Model", "Result", "State", "list_frames", "read_frame", "point_ops",
           "train_ops"]

for _cls in (Error, Frame, Model, Result, State):
    _cls.__module__ = __name__  # shown as mmism.Model (not mmism._mmism.Model) in help and tracebacks
del _cls
