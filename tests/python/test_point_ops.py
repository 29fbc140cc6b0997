"""mmism.point_ops equals tools/mmism_ref/point_ops.py (the PyTorch reference of docs/model.md
§8.5) index for index; bad arrays raise mmism.Error."""
import numpy as np
import pytest
import torch

import mmism
from mmism import point_ops as ops
from mmism_ref import point_ops as ref
from gil_probe import most_ticks_during

torch.set_num_threads(1)


def clouds():
    """Named (N, 3) float32 clouds covering the §8.5 corner cases."""
    rng = np.random.default_rng(7)
    out = {"random": rng.uniform(-3, 3, (700, 3)).astype(np.float32)}
    # Ties: integer lattice points, many equal distances.
    g = np.stack(np.meshgrid(*[np.arange(-3, 4)] * 3, indexing="ij"), -1).reshape(-1, 3)
    out["lattice"] = g.astype(np.float32)
    # Duplicates: every point three times.
    out["duplicates"] = np.repeat(rng.normal(size=(60, 3)).astype(np.float32), 3, axis=0)
    # Points at and near the origin (never sampled by FPS: |p|^2 <= 0.001).
    near = rng.normal(size=(200, 3)).astype(np.float32)
    near[::7] = 0
    near[3::11] *= np.float32(0.01)
    out["origin"] = near
    out["all_origin"] = np.zeros((20, 3), np.float32)
    # Large enough for the C++ grid FPS (>= 512 points), clustered like a room.
    out["large"] = np.concatenate([rng.normal(c, 0.2, (800, 3)) for c in ([0, 0, 1], [2, 1, 0], [-1, 3, 2])]).astype(np.float32)
    return out


CLOUDS = clouds()


def t(a):
    return torch.from_numpy(np.ascontiguousarray(a))


@pytest.mark.parametrize("name", sorted(CLOUDS))
@pytest.mark.parametrize("threads", [1, 2])
def test_fps_equals_reference(name, threads):
    xyz = CLOUDS[name]
    for npoint in (1, 17, min(len(xyz), 256)):
        got = ops.furthest_point_sample(xyz, npoint, threads=threads)
        want = ref.furthest_point_sample(t(xyz), npoint).numpy()
        assert got.dtype == np.int64 and got.shape == (npoint,)
        np.testing.assert_array_equal(got, want, err_msg=f"{name} npoint={npoint}")


def test_fps_more_samples_than_points():
    xyz = CLOUDS["duplicates"][:10]
    np.testing.assert_array_equal(ops.furthest_point_sample(xyz, 25),
                                  ref.furthest_point_sample(t(xyz), 25).numpy())


@pytest.mark.parametrize("name", sorted(CLOUDS))
@pytest.mark.parametrize("threads", [1, 2])
def test_ball_query_equals_reference(name, threads):
    xyz = CLOUDS[name]
    rng = np.random.default_rng(1)
    m = max(1, len(xyz) // 3)  # M < N centres: a subset of the points plus random ones
    centres = np.concatenate([xyz[rng.choice(len(xyz), m // 2 + 1, replace=False)],
                              rng.uniform(-3, 3, (m // 2, 3)).astype(np.float32)])
    for radius, nsample in ((0.3, 8), (1.0, 16), (1.0, 64), (2.5, 5)):  # radius 1.0: lattice ties
        got = ops.ball_query(radius, nsample, xyz, centres, threads=threads)
        want = ref.ball_query(radius, nsample, t(xyz), t(centres)).numpy()
        assert got.dtype == np.int64 and got.shape == (len(centres), nsample)
        np.testing.assert_array_equal(got, want, err_msg=f"{name} r={radius} k={nsample}")


@pytest.mark.parametrize("name", sorted(CLOUDS))
@pytest.mark.parametrize("threads", [1, 2])
def test_three_nn_equals_reference(name, threads):
    known = CLOUDS[name]
    rng = np.random.default_rng(2)
    unknown = np.concatenate([known[::2], rng.uniform(-3, 3, (300, 3)).astype(np.float32)])
    dist, idx = ops.three_nn(unknown, known, threads=threads)
    rdist, ridx = ref.three_nn(t(unknown), t(known))
    assert dist.dtype == np.float32 and idx.dtype == np.int64 and idx.shape == (len(unknown), 3)
    np.testing.assert_array_equal(idx, ridx.numpy(), err_msg=name)
    np.testing.assert_array_equal(dist, rdist.numpy(), err_msg=name)


@pytest.mark.parametrize("m", [0, 1, 2])
def test_three_nn_fewer_than_three_known(m):
    unknown = CLOUDS["random"][:5]
    known = CLOUDS["random"][100:100 + m]
    dist, idx = ops.three_nn(unknown, known)
    rdist, ridx = ref.three_nn(t(unknown), t(known))
    np.testing.assert_array_equal(idx, ridx.numpy())
    np.testing.assert_array_equal(dist, rdist.numpy())


def test_empty_inputs_match_reference():
    empty = np.zeros((0, 3), np.float32)
    xyz = CLOUDS["random"][:10]
    np.testing.assert_array_equal(ops.furthest_point_sample(empty, 4), ref.furthest_point_sample(t(empty), 4).numpy())
    assert ops.furthest_point_sample(xyz, 0).shape == (0,)
    np.testing.assert_array_equal(ops.ball_query(0.5, 4, empty, xyz), ref.ball_query(0.5, 4, t(empty), t(xyz)).numpy())
    assert ops.ball_query(0.5, 4, xyz, empty).shape == (0, 4)
    np.testing.assert_array_equal(ops.ball_query(0.0, 4, xyz, xyz), ref.ball_query(0.0, 4, t(xyz), t(xyz)).numpy())
    d, i = ops.three_nn(empty, xyz)
    assert d.shape == (0, 3) and i.shape == (0, 3)


def test_batched_equals_per_item():
    rng = np.random.default_rng(3)
    xyz = rng.uniform(-2, 2, (3, 600, 3)).astype(np.float32)
    centres = xyz[:, :50]
    fps = ops.furthest_point_sample(xyz, 64)
    bq = ops.ball_query(0.7, 9, xyz, centres)
    dist, idx = ops.three_nn(centres, xyz)
    assert fps.shape == (3, 64) and bq.shape == (3, 50, 9) and idx.shape == (3, 50, 3)
    for b in range(3):
        np.testing.assert_array_equal(fps[b], ref.furthest_point_sample(t(xyz[b]), 64).numpy())
        np.testing.assert_array_equal(bq[b], ref.ball_query(0.7, 9, t(xyz[b]), t(centres[b])).numpy())
        rd, ri = ref.three_nn(t(centres[b]), t(xyz[b]))
        np.testing.assert_array_equal(idx[b], ri.numpy())
        np.testing.assert_array_equal(dist[b], rd.numpy())


def test_non_contiguous_is_copied():
    big = np.asfortranarray(CLOUDS["random"])  # column-major: a copy is made, same result
    strided = np.zeros((700, 6), np.float32)
    strided[:, ::2] = CLOUDS["random"]
    for a in (big, strided[:, ::2]):
        assert not a.flags.c_contiguous
        np.testing.assert_array_equal(ops.furthest_point_sample(a, 32),
                                      ops.furthest_point_sample(CLOUDS["random"], 32))


@pytest.mark.parametrize("call, message", [
    (lambda: ops.furthest_point_sample(np.zeros((5, 3)), 2), "expected a float32"),
    (lambda: ops.furthest_point_sample(np.zeros((5, 2), np.float32), 2), "got float32 (5, 2)"),
    (lambda: ops.furthest_point_sample(np.zeros((2, 2, 5, 3), np.float32), 2), "([B,] N, 3)"),
    (lambda: ops.furthest_point_sample([[0, 0, 0]], 1), "got int64"),
    (lambda: ops.furthest_point_sample(None, 1), "got None"),
    (lambda: ops.furthest_point_sample(np.zeros((5, 3), np.float32), -1), "npoint must be >= 0"),
    (lambda: ops.furthest_point_sample(np.full((5, 3), np.nan, np.float32), 2), "point 0 is not finite"),
    (lambda: ops.furthest_point_sample(np.zeros((5, 3), np.float32), 2, threads=0), "threads must be >= 1"),
    (lambda: ops.ball_query(-1.0, 4, np.zeros((5, 3), np.float32), np.zeros((2, 3), np.float32)), "radius"),
    (lambda: ops.ball_query(1.0, 4, np.zeros((2, 5, 3), np.float32), np.zeros((2, 3), np.float32)),
     "same leading batch"),
    (lambda: ops.ball_query(1.0, 4, np.zeros((5, 3), np.float32), np.zeros((2, 3), np.float16)), "new_xyz"),
    (lambda: ops.three_nn(np.zeros((5, 3), np.float32), np.zeros((3, 5, 3), np.float32)), "same leading batch"),
])
def test_bad_arrays_raise(call, message):
    with pytest.raises(mmism.Error) as e:
        call()
    assert message in str(e.value)
    assert isinstance(e.value, ValueError)


def test_gil_released_during_point_ops():
    xyz = np.random.default_rng(4).uniform(-2, 2, (200_000, 3)).astype(np.float32)
    _, ticks = most_ticks_during(lambda: ops.furthest_point_sample(xyz, 512, threads=2))
    assert ticks > 10, f"the other thread advanced {ticks} times in the middle of the call"


def test_torch_tensors_are_accepted():
    # The trainer passes CPU tensors: viewed through numpy (no copy for contiguous float32).
    xyz = CLOUDS["random"]
    np.testing.assert_array_equal(ops.furthest_point_sample(t(xyz), 16), ops.furthest_point_sample(xyz, 16))
    with pytest.raises(mmism.Error, match="got float64"):
        ops.furthest_point_sample(t(xyz).double(), 16)
