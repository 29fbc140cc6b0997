"""CenterNet's multi_pose training augmentation for COCO person samples, re-implemented
(src/lib/datasets/sample/multi_pose.py, not_rand_crop): a random scale of the input from
0.6-1.3 (step 0.1) about a centre shifted by up to ±10 % of the image, and a horizontal flip
with probability 0.5 that also swaps left and right joints. The same affine maps the image,
the person boxes and the keypoints; joints that leave the image are not trained (the targets
skip them). Frames (depth, seg, det) are not augmented."""
import numpy as np

# COCO's 17 keypoints: nose, then (left, right) pairs of eye, ear, shoulder, elbow, wrist, hip,
# knee, ankle (CenterNet's flip_idx).
COCO_FLIP_PAIRS = ((1, 2), (3, 4), (5, 6), (7, 8), (9, 10), (11, 12), (13, 14), (15, 16))
SCALES = np.arange(0.6, 1.4, 0.1)
SHIFT = 0.1


def random_affine(rng, w, h):
    """-> (2x3 affine on output pixels, flipped?) drawn from rng (numpy Generator)."""
    s = float(rng.choice(SCALES))
    cx = (w - 1) / 2 + w * SHIFT * float(rng.uniform(-1, 1))
    cy = (h - 1) / 2 + h * SHIFT * float(rng.uniform(-1, 1))
    flip = bool(rng.random() < 0.5)
    # x' = s (x - c) + image centre: a zoom about the shifted centre, which lands mid-image
    A = np.array([[s, 0, (w - 1) / 2 - s * cx], [0, s, (h - 1) / 2 - s * cy]], np.float64)
    if flip:
        A[0] = -A[0]
        A[0, 2] += w - 1
    return A, flip


def compose(A, B):
    """The 2x3 affine of x -> A(B(x))."""
    return A[:, :2] @ B + np.array([[0, 0, A[0, 2]], [0, 0, A[1, 2]]])


def flip_people(people, num_joints):
    """After a mirrored affine: box corners back in x1 <= x2 order and joints swapped left/right."""
    out = []
    for corners, kp in people:
        x1, y1, x2, y2 = corners
        k = kp.copy()
        if num_joints == 17:
            for a, b in COCO_FLIP_PAIRS:
                k[[a, b]] = k[[b, a]]
        out.append((np.array([min(x1, x2), y1, max(x1, x2), y2]), k))
    return out
