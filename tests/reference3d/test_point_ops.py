"""tools/mmism_ref/point_ops.py against naive one-point-at-a-time loops of the rules in
docs/model.md §8.5 (float32 scalar arithmetic through numpy float32 scalars)."""
import sys
import unittest

import numpy as np
import torch

from mmism_ref import point_ops as P

f32 = np.float32


def naive_d2(a, b):
    dx, dy, dz = f32(a[0]) - f32(b[0]), f32(a[1]) - f32(b[1]), f32(a[2]) - f32(b[2])
    return f32(f32(f32(dx * dx) + f32(dy * dy)) + f32(dz * dz))


def naive_fps(pts, npoint):
    n = len(pts)
    temp = [f32(1e10)] * n
    mags = [f32(f32(f32(p[0]) * f32(p[0]) + f32(p[1]) * f32(p[1])) + f32(p[2]) * f32(p[2])) for p in pts]
    out = [0]
    old = 0
    for _ in range(1, npoint):
        best, besti = -1.0, 0
        for k in range(n):
            if float(mags[k]) <= 0.001:
                continue
            d = naive_d2(pts[k], pts[old])
            temp[k] = min(d, temp[k])
            if temp[k] > best:
                best, besti = temp[k], k
        old = besti
        out.append(old)
    return out


def naive_ball(radius, nsample, pts, centres):
    r2 = f32(f32(radius) * f32(radius))
    res = []
    for c in centres:
        idx = [0] * nsample
        cnt = 0
        for k in range(len(pts)):
            if cnt >= nsample:
                break
            if naive_d2(c, pts[k]) < r2:
                if cnt == 0:
                    idx = [k] * nsample
                idx[cnt] = k
                cnt += 1
        res.append(idx)
    return res


def naive_three_nn(unknown, known):
    out_d, out_i = [], []
    for u in unknown:
        b = [1e40, 1e40, 1e40]
        bi = [0, 0, 0]
        for k, p in enumerate(known):
            d = float(naive_d2(u, p))
            if d < b[0]:
                b, bi = [d, b[0], b[1]], [k, bi[0], bi[1]]
            elif d < b[1]:
                b, bi = [b[0], d, b[1]], [bi[0], k, bi[1]]
            elif d < b[2]:
                b[2], bi[2] = d, k
        out_d.append([np.sqrt(f32(v)) if v < 1e39 else f32(np.inf) for v in b])
        out_i.append(bi)
    return np.array(out_d, dtype=np.float32), np.array(out_i)


def t32(a):
    return torch.tensor(np.asarray(a, dtype=np.float32))


def _mag(p):
    x, y, z = (f32(v) for v in p)
    return f32(f32(f32(x * x) + f32(y * y)) + f32(z * z))


def mag1e3_points():
    """Points whose float32 x*x + y*y + z*z is exactly float32(1e-3) (not skipped, because
    float(1e-3) > 0.001 in double) and exactly the float32 just below it (skipped)."""
    target = f32(1e-3)
    x = f32(0.0316)
    while f32(x * x) < target:
        x = np.nextafter(x, f32(1))
    while f32(x * x) >= target:  # largest x with x*x < target
        x = np.nextafter(x, f32(0))
    found = {}
    y = f32(1e-6)
    while y < f32(1e-4) and len(found) < 2:
        m = _mag((x, y, 0))
        if m == target and "hit" not in found:
            found["hit"] = (x, y, f32(0))
        if m == np.nextafter(target, f32(0)):
            found.setdefault("below", (x, y, f32(0)))
        y = f32(y * f32(1.0001))
    if "below" not in found:
        found["below"] = (x, f32(0), f32(0)) if float(f32(x * x)) <= 0.001 else None
    hit, below = found.get("hit"), found.get("below")
    assert hit is not None and below is not None, found
    assert _mag(hit) == target and float(_mag(hit)) > 0.001 and float(_mag(below)) <= 0.001
    return hit, below


class FPS(unittest.TestCase):
    def check(self, pts, npoint):
        got = P.furthest_point_sample(t32(pts), npoint).tolist()
        self.assertEqual(got, naive_fps(np.asarray(pts, dtype=np.float32), npoint))
        return got

    def test_random(self):
        rng = np.random.default_rng(1)
        pts = rng.uniform(-2, 2, (300, 3)).astype(np.float32)
        self.check(pts, 64)

    def test_duplicates_and_ties(self):
        # A symmetric square with duplicated corners: exact ties everywhere.
        base = [[1, 1, 1], [-1, 1, 1], [1, -1, 1], [-1, -1, 1]]
        pts = base + base + [[0, 0, 1]] + base
        got = self.check(pts, len(pts))
        self.assertEqual(got[:4], [0, 3, 1, 2])  # lowest index among equal furthest

    def test_origin_and_1e3_magnitude(self):
        hit, below = mag1e3_points()
        pts = [[5, 5, 5], [0, 0, 0], [5.1, 5, 5], [0, 0, 0], list(below), list(hit), [4.9, 5, 5]]
        got = self.check(pts, 7)
        self.assertEqual(got[1], 5)  # |p|^2 == float(1e-3) is not skipped and is furthest
        for skipped in (1, 3, 4):    # origin and |p|^2 < 1e-3 are never selected
            self.assertNotIn(skipped, got[1:])

    def test_first_point_skipped(self):
        pts = [[0, 0, 0], [1, 0, 0], [3, 0, 0], [2, 0, 0]]
        self.assertEqual(self.check(pts, 3), [0, 2, 1])

    def test_all_skipped(self):
        self.assertEqual(self.check([[0, 0, 0]] * 5, 3), [0, 0, 0])

    def test_more_samples_than_points(self):
        rng = np.random.default_rng(2)
        self.check(rng.uniform(-1, 1, (9, 3)), 20)


class BallQuery(unittest.TestCase):
    def check(self, radius, nsample, pts, centres, **kw):
        got = P.ball_query(radius, nsample, t32(pts), t32(centres), **kw).tolist()
        self.assertEqual(got, naive_ball(radius, nsample, np.asarray(pts, np.float32),
                                         np.asarray(centres, np.float32)))
        return got

    def test_random(self):
        rng = np.random.default_rng(3)
        pts = rng.uniform(-1, 1, (400, 3)).astype(np.float32)
        c = pts[rng.choice(400, 30, replace=False)]
        self.check(0.3, 16, pts, c)
        self.check(0.3, 16, pts, c, chunk=7)  # chunking does not change anything

    def test_all_in_one_ball(self):
        pts = [[0.01 * i, 0, 0] for i in range(10)]
        self.assertEqual(self.check(1.0, 4, pts, [[0, 0, 0]]), [[0, 1, 2, 3]])

    def test_fewer_hits_than_nsample(self):
        pts = [[5, 5, 5], [0.1, 0, 0], [9, 9, 9], [0, 0.1, 0], [0, 0, 0.1]]
        self.assertEqual(self.check(0.5, 6, pts, [[0, 0, 0]]), [[1, 3, 4, 1, 1, 1]])

    def test_no_hit_and_strict_radius(self):
        pts = [[0.5, 0, 0], [0, -0.5, 0], [3, 0, 0]]  # d2 == r2 exactly: not inside
        self.assertEqual(self.check(0.5, 3, pts, [[0, 0, 0]]), [[0, 0, 0]])
        self.assertEqual(self.check(0.5, 3, pts, [[2.9, 0, 0]]), [[2, 2, 2]])

    def test_duplicates(self):
        pts = [[1, 1, 1]] * 5 + [[0, 0, 0]] * 3
        self.check(0.2, 4, pts, [[0, 0, 0], [1, 1, 1], [0.5, 0.5, 0.5]])


class ThreeNN(unittest.TestCase):
    def check(self, unknown, known):
        d, i = P.three_nn(t32(unknown), t32(known))
        nd, ni = naive_three_nn(np.asarray(unknown, np.float32), np.asarray(known, np.float32))
        self.assertEqual(i.tolist(), ni.tolist())
        np.testing.assert_array_equal(d.numpy(), nd)
        return i.tolist()

    def test_random(self):
        rng = np.random.default_rng(4)
        self.check(rng.uniform(-1, 1, (50, 3)), rng.uniform(-1, 1, (40, 3)))

    def test_ties(self):
        known = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [1, 0, 0]]
        self.assertEqual(self.check([[0, 0, 0]], known), [[0, 1, 2]])
        self.assertEqual(self.check([[1, 0, 0]], known), [[0, 4, 2]])

    def test_fewer_than_three(self):
        self.check([[0, 0, 0], [1, 2, 3]], [[1, 1, 1], [2, 2, 2]])


class Interpolate(unittest.TestCase):
    def test_weights_and_sum(self):
        rng = np.random.default_rng(5)
        feats = rng.standard_normal((6, 20)).astype(np.float32)
        idx = rng.integers(0, 20, (30, 3))
        dist = rng.uniform(0, 1, (30, 3)).astype(np.float32)
        dist[0] = 0  # coincident points: 1/(0 + 1e-8)
        w = P.interpolation_weights(t32(dist)).numpy()
        out = P.three_interpolate(t32(feats), torch.tensor(idx), torch.tensor(w)).numpy()
        for j in range(30):
            r = [f32(f32(1) / f32(dist[j, k] + f32(1e-8))) for k in range(3)]
            norm = f32(f32(r[0] + r[1]) + r[2])
            for k in range(3):
                self.assertEqual(w[j, k], f32(r[k] / norm))
            for c in range(6):
                a = [f32(feats[c, idx[j, k]] * w[j, k]) for k in range(3)]
                self.assertEqual(out[c, j], f32(f32(a[0] + a[1]) + a[2]))

    def test_group(self):
        feats = torch.arange(12, dtype=torch.float32).reshape(3, 4)
        idx = torch.tensor([[0, 3], [2, 2]])
        g = P.group(feats, idx)
        self.assertEqual(g.shape, (3, 2, 2))
        self.assertEqual(g[1].tolist(), [[4, 7], [6, 6]])

    def test_radius_division_is_true_division(self):
        # SA normalize_xyz divides by float32(radius); must equal numpy float32 division.
        rng = np.random.default_rng(6)
        x = rng.uniform(-1, 1, 10000).astype(np.float32)
        for r in (0.2, 0.4, 0.8, 1.2, 0.3):
            got = (torch.from_numpy(x) / torch.tensor(r, dtype=torch.float32)).numpy()
            np.testing.assert_array_equal(got, x / f32(r))


if __name__ == "__main__":
    r = unittest.main(exit=False, verbosity=2).result
    sys.exit(0 if r.wasSuccessful() else 1)
