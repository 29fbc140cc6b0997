"""mmism.Model / State / Result / read_frame: the API of issue 9 and its errors (always
mmism.Error with a message naming the problem, never a crash)."""
import json
import os
import shutil
import subprocess

import numpy as np
import pytest

import mmism

H, W = 192, 256


def arrays(seed=0):
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    depth = rng.uniform(0.5, 5, (H, W)).astype(np.float32)
    depth[rng.random((H, W)) < 0.9] = 0  # sparse, like LiDAR
    return dict(rgb=rgb, depth=depth, K=(210.0, 210.0, 127.5, 95.5))


def test_properties(model, weights, cli):
    assert model.tasks == ("depth", "seg", "pose", "det", "ego")
    assert len(model.seg_class_names) == 150 and all(isinstance(n, str) for n in model.seg_class_names)
    assert len(model.det_class_names) > 0
    assert model.input_size == (W, H)
    info = subprocess.run([cli, "info", weights], stdout=subprocess.PIPE, text=True, check=True).stdout
    assert len(model.checksum) == 16 and f"checksum:   {model.checksum}" in info


def test_config_is_the_files(model, weights):
    with open(weights, "rb") as f:  # safetensors: u64 header length, then the JSON header
        n = int.from_bytes(f.read(8), "little")
        raw = json.loads(json.loads(f.read(n))["__metadata__"]["config"])
    assert isinstance(model.config, dict)
    for key, value in raw.items():
        assert model.config[key] == value, key


def test_run_outputs(model):
    s = model.new_state()
    r = model.run(**arrays(), pose=np.eye(4), tasks="depth,seg,pose,det,ego", state=s)
    assert r.depth.dtype == np.float32 and r.depth.shape == (H, W)
    assert r.labels.dtype == np.uint8 and r.labels.shape == (H, W) and r.labels.max() < 150
    assert isinstance(r.people, list)
    for p in r.people:
        assert p["box"].shape == (4,) and p["keypoints"].shape == (17, 3)
    b = r.boxes
    n = len(b["score"])
    assert b["center"].shape == (n, 3) and b["axes"].shape == (n, 3, 3) and b["centroid"].dtype == np.float64
    assert all(name in model.det_class_names for name in b["name"])
    assert r.ego is None  # first frame of the State
    assert r.timings and all({"name", "ms", "gflop", "lane"} <= set(t) for t in r.timings)
    assert all(t["lane"] in (0, 1, 2) for t in r.timings)
    r2 = model.run(**arrays(1), pose=np.eye(4), tasks="ego", state=s)
    assert r2.ego.shape == (6,) and r2.depth is None and r2.labels is None and r2.boxes is None
    assert "ego" in repr(r2)


def test_the_sequence_moves_between_states(model):
    a, b = model.new_state(), model.new_state()
    assert a.copy_sequence().shape == (0,)  # no frame yet
    model.run(**arrays(), pose=np.eye(4), tasks="ego", state=a)
    seq = a.copy_sequence()
    assert seq.dtype == np.float32 and seq.ndim == 1 and seq.size > 0
    own = model.run(**arrays(1), pose=np.eye(4), tasks="ego", state=a)
    b.set_sequence(seq)  # frame 2 on another State: the same ego-motion, bit for bit
    moved = model.run(**arrays(1), pose=np.eye(4), tasks="ego", state=b)
    np.testing.assert_array_equal(own.ego, moved.ego)
    b.set_sequence(np.zeros(0, np.float32))  # empty: a new sequence
    assert model.run(**arrays(1), pose=np.eye(4), tasks="ego", state=b).ego is None
    with pytest.raises(mmism.Error, match="do not fit"):
        b.set_sequence(seq[:-1])
    with pytest.raises(mmism.Error, match="float32"):
        b.set_sequence(seq.astype(np.float64))


def test_tasks_argument_forms(model):
    a = arrays()
    r1 = model.run(**a, tasks="depth")
    r2 = model.run(**a, tasks=["depth"])
    np.testing.assert_array_equal(r1.depth, r2.depth)
    assert r1.labels is None and r1.people is None and r1.boxes is None


def test_sparse_grid_input(model):
    a = arrays()
    s = model.new_state()
    model.run(**a, tasks="depth", state=s)
    grid = s.tensor("input.sparse")[0, 0]  # the grid the C++ made from the depth map
    del a["depth"]
    s2 = model.new_state()
    r = model.run(**a, sparse_grid=np.ascontiguousarray(grid), tasks="depth", state=s2)
    np.testing.assert_array_equal(s2.tensor("input.sparse"), s.tensor("input.sparse"))
    assert r.depth.shape == (H, W)


def test_non_contiguous_rgb_is_copied(model):
    a = arrays()
    big = np.zeros((H, W, 6), np.uint8)
    big[:, :, ::2] = a["rgb"]
    view = big[:, :, ::2]
    assert not view.flags.c_contiguous
    np.testing.assert_array_equal(model.run(**dict(a, rgb=view), tasks="depth").depth,
                                  model.run(**a, tasks="depth").depth)


def test_K_as_matrix(model):
    a = arrays()
    fx, fy, cx, cy = a["K"]
    r1 = model.run(**a, tasks="depth")
    r2 = model.run(**dict(a, K=np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]])), tasks="depth")
    np.testing.assert_array_equal(r1.depth, r2.depth)


BAD = [
    (dict(rgb=np.zeros((H, W, 3), np.float32)), "run: rgb: expected a uint8 (192, 256, 3) array, got float32"),
    (dict(rgb=np.zeros((H + 1, W, 3), np.uint8)), "got uint8 (193, 256, 3)"),
    (dict(rgb=np.zeros((H, W), np.uint8)), "run: rgb"),
    (dict(rgb=None), "run: rgb: expected a uint8 (192, 256, 3) array, got None"),
    (dict(depth=np.zeros((H, W), np.float64)), "run: depth: expected a float32 (192, 256) array, got float64"),
    (dict(depth=np.zeros((48, 64), np.float32)), "run: depth"),
    (dict(sparse_grid=np.zeros((48, 64), np.float32)), "exactly one of depth"),
    (dict(depth=None), "got neither"),
    (dict(K=(1.0, 2.0)), "K must be (fx, fy, cx, cy)"),
    (dict(K=None), "K=(fx, fy, cx, cy) is required"),
    (dict(K=(0.0, 0.0, 1.0, 1.0)), "bad intrinsics"),
    (dict(pose=np.eye(3)), "run: pose: expected a float64 (4, 4)"),
    (dict(pose="identity"), "pose must be a float64 (4, 4)"),
    (dict(pose=np.full((4, 4), np.nan)), "non-finite"),
    (dict(tasks="depth,nope"), "unknown task 'nope'"),
    (dict(tasks=""), "empty task list"),
    (dict(tasks=[1, 2]), "tasks must be a str"),
    (dict(state="s"), "state must be a mmism.State"),
    (dict(points=np.zeros((10, 2), np.float32)), "run: points"),
]


@pytest.mark.parametrize("change, message", BAD, ids=[m for _, m in BAD])
def test_bad_inputs_raise(model, change, message):
    kw = dict(arrays(), tasks="depth")
    kw.update(change)
    with pytest.raises(mmism.Error) as e:
        model.run(**kw)
    assert message in str(e.value)


def test_frame_and_arrays_together_raise(model, scene):
    f = mmism.read_frame(scene, mmism.list_frames(scene)[0])
    with pytest.raises(mmism.Error, match="not both"):
        model.run(f, rgb=f.rgb)


def test_missing_task(depth_only):
    m = mmism.Model(depth_only)
    assert m.tasks == ("depth",)
    with pytest.raises(mmism.Error, match=r"task\(s\) seg not in weights file .*depth_only"):
        m.run(**arrays(), tasks="depth,seg")


def test_state_of_another_model(model, depth_only):
    other = mmism.Model(depth_only).new_state()
    with pytest.raises(mmism.Error, match="another Model"):
        model.run(**arrays(), tasks="depth", state=other)


def test_tensor_not_computed(model):
    s = model.new_state()
    with pytest.raises(mmism.Error, match="not computed"):
        s.tensor("head_depth.depth")
    model.run(**arrays(), tasks="depth", state=s)
    assert s.tensor("head_depth.depth").shape == (1, 1, H, W)
    with pytest.raises(mmism.Error, match="'no.such' was not computed"):
        s.tensor("no.such")


def test_closed_model(weights):
    m = mmism.Model(weights)
    s = m.new_state()
    m.close()
    assert m.closed and "closed" in repr(m)
    for call in (lambda: m.run(**arrays()), lambda: m.tasks, lambda: m.new_state(), lambda: m.config):
        with pytest.raises(mmism.Error, match="the Model is closed"):
            call()
    with mmism.Model(weights) as m2:
        assert m2.tasks
    assert m2.closed
    del s  # the State kept the weights alive until here


def test_frame_not_a_frame(model):
    with pytest.raises(mmism.Error, match="frame must be a mmism.Frame"):
        model.run(arrays())  # a dict is not a Frame


def test_weights_file_removed_after_loading(work, weights):
    copy = os.path.join(work, "removed.safetensors")
    shutil.copyfile(weights, copy)
    m = mmism.Model(copy)
    os.remove(copy)  # the Model holds what it read: it still runs
    a = arrays()
    np.testing.assert_array_equal(m.run(**a, tasks="depth").depth, mmism.Model(weights).run(**a, tasks="depth").depth)


def test_bad_weights_files(work, weights):
    missing = os.path.join(work, "no_such.safetensors")
    with pytest.raises(mmism.Error, match="no_such.safetensors"):
        mmism.Model(missing)
    cut = os.path.join(work, "truncated.safetensors")
    with open(weights, "rb") as f:
        data = f.read()
    with open(cut, "wb") as f:
        f.write(data[: len(data) // 2])
    with pytest.raises(mmism.Error, match="truncated.safetensors"):
        mmism.Model(cut)
    with pytest.raises(mmism.Error, match="threads must be >= 0"):
        mmism.Model(weights, threads=-1)


def test_read_frame(scene):
    stamps = mmism.list_frames(scene)
    assert len(stamps) == 3
    f = mmism.read_frame(scene, stamps[0])
    assert f.rgb.dtype == np.uint8 and f.rgb.shape == (H, W, 3)
    assert f.depth.dtype == np.float32 and f.depth.shape == (H, W)
    assert f.pose.shape == (4, 4) and f.pose.dtype == np.float64
    assert len(f.K) == 4 and f.image_id == os.path.basename(scene) + "_" + stamps[0]
    g = mmism.read_frame(scene, float(stamps[0]), width=128, height=96)
    assert g.rgb.shape == (96, 128, 3) and g.K[0] == pytest.approx(f.K[0] / 2)


def test_read_frame_errors(scene, work):
    with pytest.raises(mmism.Error, match="no frame with timestamp 1.5"):
        mmism.read_frame(scene, "1.5")
    with pytest.raises(mmism.Error, match="bad timestamp"):
        mmism.read_frame(scene, "abc")
    with pytest.raises(mmism.Error):
        mmism.read_frame(os.path.join(work, "nowhere"), "1.0")
    # A corrupt RGB file: the message names it.
    broken = os.path.join(work, "broken_scene")
    shutil.rmtree(broken, ignore_errors=True)
    shutil.copytree(scene, os.path.join(broken, os.path.basename(scene)))
    sc = os.path.join(broken, os.path.basename(scene))
    ts = mmism.list_frames(sc)[0]
    png = [os.path.join(dp, n) for dp, _, ns in os.walk(sc) for n in ns
           if n.endswith(ts + ".png") and "lowres_wide" in dp and "intrinsics" not in dp][0]
    with open(png, "wb") as f:
        f.write(b"not a png")
    with pytest.raises(mmism.Error, match=os.path.basename(png)):
        mmism.read_frame(sc, ts)


def test_help_texts():
    for obj in (mmism.Model, mmism.Model.run, mmism.State.tensor, mmism.Result, mmism.read_frame,
                mmism.point_ops.furthest_point_sample, mmism.point_ops.ball_query, mmism.point_ops.three_nn,
                mmism.Error, mmism.Frame, mmism.list_frames):
        assert obj.__doc__ and len(obj.__doc__) > 40, obj
    assert issubclass(mmism.Error, ValueError)
