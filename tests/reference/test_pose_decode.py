"""multi_pose_decode against a straightforward loop implementation of CenterNet's
multi_pose_decode (sigmoid, 3x3 peak NMS, top-K ties -> lower index, joint snapping rule)."""
import math
import unittest

import common  # noqa: F401
import numpy as np
import torch

from mmism_ref.pose_decode import multi_pose_decode

f32 = np.float32


def sigmoid_np(a):
    return torch.sigmoid(torch.from_numpy(np.ascontiguousarray(a, dtype=f32))).numpy()


def nms_loop(a):
    """a (H, W): keep cells that are >= every in-bounds 3x3 neighbour, others 0."""
    H, W = a.shape
    out = np.zeros_like(a)
    for y in range(H):
        for x in range(W):
            v = a[y, x]
            peak = True
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    yy, xx = y + dy, x + dx
                    if 0 <= yy < H and 0 <= xx < W and a[yy, xx] > v:
                        peak = False
            out[y, x] = v if peak else f32(0)
    return out


def topk_loop(a, K):
    flat = a.reshape(-1)
    order = sorted(range(flat.size), key=lambda i: (-float(flat[i]), i))[:K]
    return [(f32(flat[i]), i) for i in order]


def decode_loop(hm, wh, hps, reg, hm_hp, hp_off, K=100, thr=0.1, ratio=0.3, stride=4,
                sigmoid=True):
    """All arrays (C, H, W) float32 raw logits / regressions. Returns (K x 40, K x J)."""
    _, H, W = hm.shape
    J = hps.shape[0] // 2
    K = min(K, H * W)
    act = sigmoid_np if sigmoid else (lambda a: np.asarray(a, f32))
    top = topk_loop(nms_loop(act(hm[0])), K)
    hp = act(hm_hp)
    peaks = []  # per joint: list of (score, x, y) after threshold masking
    for j in range(J):
        pj = []
        for s, i in topk_loop(nms_loop(hp[j]), K):
            y, x = divmod(i, W)
            if s > f32(thr):
                pj.append((s, f32(x) + hp_off[0, y, x], f32(y) + hp_off[1, y, x]))
            else:
                pj.append((f32(-1), f32(-10000), f32(-10000)))
        peaks.append(pj)
    dets = np.zeros((K, 40), f32)
    jscores = np.zeros((K, J), f32)
    for k, (score, i) in enumerate(top):
        yi, xi = divmod(i, W)
        cx = f32(xi) + reg[0, yi, xi]
        cy = f32(yi) + reg[1, yi, xi]
        w2, h2 = wh[0, yi, xi] / f32(2), wh[1, yi, xi] / f32(2)
        l, t, r, b = cx - w2, cy - h2, cx + w2, cy + h2
        dets[k, 0:5] = [l, t, r, b, score]
        for j in range(J):
            rx = hps[2 * j, yi, xi] + f32(xi)
            ry = hps[2 * j + 1, yi, xi] + f32(yi)
            best, bd = 0, None
            for m, (s, px, py) in enumerate(peaks[j]):
                dx, dy = rx - px, ry - py
                d = np.sqrt(f32(dx * dx) + f32(dy * dy))
                if bd is None or d < bd:
                    best, bd = m, d
            s, px, py = peaks[j][best]
            keep = (px < l or px > r or py < t or py > b or s < f32(thr)
                    or bd > max(b - t, r - l) * f32(ratio))
            x, y = (rx, ry) if keep else (px, py)
            jscores[k, j] = 0 if keep else s
            dets[k, 5 + 2 * j] = x
            dets[k, 6 + 2 * j] = y
    dets[:, 0:4] *= f32(stride)
    dets[:, 5:39] *= f32(stride)
    return dets, jscores


def run_ours(maps, **kw):
    t = {k: torch.from_numpy(np.ascontiguousarray(v, dtype=f32))[None] for k, v in maps.items()}
    det, js = multi_pose_decode(t["hm"], t["wh"], t["hps"], t["reg"], t["hm_hp"], t["hp_offset"],
                                **kw)
    return det.numpy(), js.numpy()


def logit(p):
    return f32(math.log(p / (1 - p)))


def blank(H, W, J=17, bg=-8.0):
    return {"hm": np.full((1, H, W), bg, f32), "wh": np.full((2, H, W), 4.0, f32),
            "reg": np.zeros((2, H, W), f32), "hps": np.zeros((2 * J, H, W), f32),
            "hm_hp": np.full((J, H, W), bg, f32), "hp_offset": np.zeros((2, H, W), f32)}


class PoseDecode(unittest.TestCase):
    def check(self, maps, K=100, sigmoid=True, **kw):
        got_d, got_j = run_ours(maps, K=K, apply_sigmoid=sigmoid, **kw)
        ref_d, ref_j = decode_loop(*(maps[k] for k in ("hm", "wh", "hps", "reg", "hm_hp",
                                                       "hp_offset")), K=K, sigmoid=sigmoid, **kw)
        self.assertEqual(got_d.shape, ref_d.shape)
        np.testing.assert_allclose(got_d, ref_d, rtol=0, atol=1e-5)
        np.testing.assert_allclose(got_j, ref_j, rtol=0, atol=1e-7)
        return got_d, got_j

    def test_border_peaks_and_plateau_ties(self):
        H, W = 12, 16
        m = blank(H, W)  # constant background: every cell ties -> index order
        for (y, x), p in {(0, 0): 0.9, (H - 1, W - 1): 0.8, (0, W - 1): 0.8, (H - 1, 0): 0.7,
                          (5, 7): 0.8, (5, 8): 0.8}.items():  # (5,7)-(5,8): plateau, both kept
            m["hm"][0, y, x] = logit(p)
        d, _ = self.check(m, K=40)
        centres = [(int(round(r[1] / 4 + r[3] / 4) // 2), int(round(r[0] / 4 + r[2] / 4) // 2))
                   for r in d[:6]]
        self.assertEqual(centres, [(0, 0), (0, W - 1), (5, 7), (5, 8), (H - 1, W - 1), (H - 1, 0)])
        # the background ties that follow come in raster order, skipping non-peaks
        self.assertTrue(np.all(np.diff(d[:, 4]) <= 0))

    def test_joint_rules(self):
        H, W = 20, 24
        m = blank(H, W)
        cy, cx = 10, 12
        m["hm"][0, cy, cx] = logit(0.9)
        m["wh"][:, cy, cx] = [8.0, 8.0]  # box [8, 16] x [6, 14], snap radius 2.4
        J = 17
        # joint 0: peak inside the box, close, score 0.6 -> snapped
        m["hps"][0:2, cy, cx] = [-1.0, -1.0]
        m["hm_hp"][0, 9, 11] = logit(0.6)
        m["hp_offset"][:, 9, 11] = [0.25, -0.25]
        # joint 1: nearest peak outside the box -> regressed kept
        m["hps"][2:4, cy, cx] = [-3.5, 0.0]
        m["hm_hp"][1, 10, 7] = logit(0.7)
        # joint 2: close peak below threshold (0.05) -> regressed kept
        m["hps"][4:6, cy, cx] = [1.0, 1.0]
        m["hm_hp"][2, 11, 13] = logit(0.05)
        # joint 3: peak inside the box but farther than 0.3 * 8 = 2.4 -> regressed kept
        m["hps"][6:8, cy, cx] = [-3.0, -3.0]
        m["hm_hp"][3, 10, 12] = logit(0.9)
        # joint 4: two peaks, the nearer one wins
        m["hps"][8:10, cy, cx] = [2.0, 0.0]
        m["hm_hp"][4, 10, 15] = logit(0.5)
        m["hm_hp"][4, 10, 11] = logit(0.95)
        d, js = self.check(m, K=10)
        row, s = d[0], js[0]
        kp = row[5:39].reshape(J, 2) / 4
        np.testing.assert_allclose(kp[0], [11.25, 8.75], atol=1e-5)
        self.assertAlmostEqual(float(s[0]), 0.6, places=5)
        np.testing.assert_allclose(kp[1], [8.5, 10.0], atol=1e-5)
        np.testing.assert_allclose(kp[2], [13.0, 11.0], atol=1e-5)
        np.testing.assert_allclose(kp[3], [9.0, 7.0], atol=1e-5)
        np.testing.assert_allclose(kp[4], [15.0, 10.0], atol=1e-5)
        self.assertEqual(float(s[1]), 0.0)
        self.assertEqual(float(s[2]), 0.0)
        self.assertEqual(float(s[3]), 0.0)
        self.assertAlmostEqual(float(s[4]), 0.5, places=5)
        np.testing.assert_allclose(row[0:4], [32, 24, 64, 56], atol=1e-5)
        self.assertEqual(float(row[39]), 0.0)

    def test_exact_boundaries(self):
        """Strict comparisons: distance == 0.3*max(w,h) snaps; score == threshold does not."""
        H, W = 20, 24
        m = blank(H, W, bg=0.0)  # probabilities directly (apply_sigmoid=False)
        m["hm"][0, 10, 12] = 0.9
        m["wh"][:, 10, 12] = [5.0, 5.0]  # box [9.5, 14.5] x [7.5, 12.5]; 5 * f32(0.3) == 1.5
        m["hps"][0:2, 10, 12] = [1.5, 0.0]   # joint 0 at (13.5, 10); peak at (12, 10): d == 1.5
        m["hm_hp"][0, 10, 12] = 0.5
        m["hps"][2:4, 10, 12] = [0.5, 0.0]   # joint 1: peak score exactly f32(0.1)
        m["hm_hp"][1, 10, 12] = f32(0.1)
        m["hps"][4:6, 10, 12] = [2.5, 0.0]   # joint 2: peak exactly on the box's right edge
        m["hm_hp"][2, 10, 14] = 0.5
        m["hp_offset"][:, 10, 14] = [0.5, 0.0]
        d, js = self.check(m, K=5, sigmoid=False)
        kp = d[0, 5:39].reshape(17, 2) / 4
        np.testing.assert_allclose(kp[0], [12.0, 10.0])
        self.assertEqual(float(js[0, 0]), 0.5)
        np.testing.assert_allclose(kp[1], [12.5, 10.0])
        self.assertEqual(float(js[0, 1]), 0.0)
        np.testing.assert_allclose(kp[2], [14.5, 10.0])
        self.assertEqual(float(js[0, 2]), 0.5)

    def test_random_maps_with_ties(self):
        rng = np.random.default_rng(11)
        for trial in range(3):
            H, W = 24, 32
            m = {
                # quantised logits: many exact ties, plateaus and border peaks
                "hm": np.round(rng.normal(-1, 1.5, (1, H, W)) * 2).astype(f32) / 2,
                "wh": rng.uniform(-1, 10, (2, H, W)).astype(f32),  # some negative sizes
                "reg": rng.uniform(0, 1, (2, H, W)).astype(f32),
                "hps": rng.normal(0, 2, (34, H, W)).astype(f32),
                "hm_hp": np.round(rng.normal(-2, 1.5, (17, H, W)) * 2).astype(f32) / 2,
                "hp_offset": rng.uniform(0, 1, (2, H, W)).astype(f32),
            }
            d, js = self.check(m, K=100)
            self.assertGreater(int((js > 0).sum()), 0, "no joint snapped: weak test")
            self.assertGreater(int((js == 0).sum()), 0)

    def test_full_size_default_k(self):
        rng = np.random.default_rng(5)
        H, W = 48, 64
        m = {"hm": rng.normal(0, 1, (1, H, W)).astype(f32),
             "wh": rng.uniform(2, 12, (2, H, W)).astype(f32),
             "reg": rng.uniform(0, 1, (2, H, W)).astype(f32),
             "hps": rng.normal(0, 2, (34, H, W)).astype(f32),
             "hm_hp": rng.normal(-1.5, 1.5, (17, H, W)).astype(f32),
             "hp_offset": rng.uniform(0, 1, (2, H, W)).astype(f32)}
        self.check(m, K=100)


if __name__ == "__main__":
    unittest.main()
