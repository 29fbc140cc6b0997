"""CPU point operations of PointNet++ with the exact semantics of docs/model.md §8.5.

VoteNet's versions are CUDA kernels (pointnet2/_ext_src). These are vectorised torch versions
whose results a C++ port can reproduce bit for bit:

* squared distance d2 = ((dx*dx + dy*dy) + dz*dz) in float32, each product and sum a separate
  torch elementwise op (no fused multiply-add anywhere); the sign of dx is irrelevant.
* furthest_point_sample: first index 0, running minimum initialised to 1e10; a point whose
  float32 (x*x + y*y) + z*z is <= 0.001 compared in double is never updated nor selected
  (its value stays -1 for the argmax, so it can only win when every point is skipped, which
  then gives index 0, as the CUDA kernel's besti = 0); next = argmax, ties -> lowest index.
* ball_query: indices scanned 0..N-1, accept d2 < r2 with r2 = float32(r) * float32(r) in
  float32, stop after nsample hits; the first hit fills every slot, later hits overwrite slots
  1, 2, ...; no hit -> all slots 0.
* three_nn: the three smallest d2 in index order with strict '<' (= stable sort, earlier index
  wins ties); fewer than three known points -> missing slots get index 0 and d2 = inf (the
  CUDA kernel's double 1e40 stored as float). Returns sqrt(d2) like VoteNet's wrapper.
* three_interpolate: out = (f[i0]*w0 + f[i1]*w1) + f[i2]*w2 in float32.

Shapes are batch-free: xyz (N, 3), features (C, N). Index tensors are int64.
"""
import torch

_F32 = torch.float32
_SKIP_MAG = 1e-3  # compared in double against the float32 squared magnitude


def _sq_dist(ax, ay, az, bx, by, bz):
    """((dx*dx + dy*dy) + dz*dz) in float32 with separate ops (broadcasting allowed)."""
    dx = ax - bx
    dy = ay - by
    dz = az - bz
    s = dx * dx
    s = s + dy * dy
    s = s + dz * dz
    return s


def _check_xyz(xyz, name):
    if not isinstance(xyz, torch.Tensor) or xyz.dim() != 2 or xyz.shape[1] != 3:
        raise ValueError(f"{name}: expected a (N, 3) tensor, got "
                         f"{tuple(xyz.shape) if isinstance(xyz, torch.Tensor) else type(xyz)}")
    if xyz.dtype != _F32:
        raise ValueError(f"{name}: expected float32, got {xyz.dtype}")
    return xyz.contiguous()


def furthest_point_sample(xyz, npoint):
    """xyz (N, 3) float32 -> (npoint,) int64 indices."""
    xyz = _check_xyz(xyz, "furthest_point_sample xyz")
    n = xyz.shape[0]
    out = torch.zeros(npoint, dtype=torch.int64)
    if npoint <= 0 or n == 0:
        return out
    x, y, z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    mag = x * x
    mag = mag + y * y
    mag = mag + z * z
    active = mag.double() > _SKIP_MAG
    temp = torch.full((n,), 1e10, dtype=_F32)
    neg = torch.full((n,), -1.0, dtype=_F32)
    old = 0
    for j in range(1, npoint):
        d = _sq_dist(x, y, z, x[old], y[old], z[old])
        temp = torch.where(active, torch.minimum(d, temp), temp)
        cand = torch.where(active, temp, neg)
        # torch.argmax returns the first maximal index (documented); no NaN can reach here
        # because det3d rejects non-finite points.
        old = int(torch.argmax(cand))
        out[j] = old
    return out


def gather_points(xyz, inds):
    """xyz (N, 3) -> (len(inds), 3)."""
    return xyz.index_select(0, inds.long())


def ball_query(radius, nsample, xyz, new_xyz, chunk=None):
    """xyz (N, 3) points, new_xyz (M, 3) centres -> (M, nsample) int64 indices."""
    xyz = _check_xyz(xyz, "ball_query xyz")
    new_xyz = _check_xyz(new_xyz, "ball_query new_xyz")
    n, m = xyz.shape[0], new_xyz.shape[0]
    idx = torch.zeros((m, nsample), dtype=torch.int64)
    if m == 0 or n == 0 or nsample <= 0:
        return idx
    r = torch.tensor(radius, dtype=_F32)
    r2 = r * r
    if chunk is None:
        chunk = max(1, min(m, 4_000_000 // max(n, 1)))
    px, py, pz = xyz[:, 0][None, :], xyz[:, 1][None, :], xyz[:, 2][None, :]
    slots = torch.arange(nsample, dtype=torch.int64)[None, :]
    for s in range(0, m, chunk):
        c = new_xyz[s:s + chunk]
        d2 = _sq_dist(c[:, 0:1], c[:, 1:2], c[:, 2:3], px, py, pz)
        mask = d2 < r2
        cs = torch.cumsum(mask, dim=1, dtype=torch.int32)
        sel = mask & (cs <= nsample)
        rows, cols = torch.nonzero(sel, as_tuple=True)
        part = torch.zeros((c.shape[0], nsample), dtype=torch.int64)
        part[rows, cs[rows, cols].long() - 1] = cols
        cnt = cs[:, -1].long().clamp(max=nsample)[:, None]
        part = torch.where(slots < cnt, part, part[:, 0:1])  # part[:,0] is 0 when cnt == 0
        idx[s:s + chunk] = part
    return idx


def group(features, idx):
    """features (C, N), idx (M, S) -> (C, M, S)."""
    c = features.shape[0]
    m, s = idx.shape
    return features.index_select(1, idx.reshape(-1)).reshape(c, m, s)


def three_nn(unknown, known):
    """unknown (n, 3), known (m, 3) -> dist (n, 3) = sqrt(d2), idx (n, 3) int64."""
    unknown = _check_xyz(unknown, "three_nn unknown")
    known = _check_xyz(known, "three_nn known")
    n, m = unknown.shape[0], known.shape[0]
    d2 = _sq_dist(unknown[:, 0:1], unknown[:, 1:2], unknown[:, 2:3],
                  known[:, 0][None, :], known[:, 1][None, :], known[:, 2][None, :])
    k = min(3, m)
    dist2 = torch.full((n, 3), float("inf"), dtype=_F32)
    idx = torch.zeros((n, 3), dtype=torch.int64)
    if k > 0:
        vals, order = torch.sort(d2, dim=1, stable=True)
        dist2[:, :k] = vals[:, :k]
        idx[:, :k] = order[:, :k]
    return torch.sqrt(dist2), idx


def interpolation_weights(dist):
    """VoteNet FP weights: r = 1 / (dist + 1e-8f); w = r / ((r0 + r1) + r2), float32."""
    r = torch.tensor(1.0, dtype=_F32) / (dist + torch.tensor(1e-8, dtype=_F32))
    norm = r[:, 0:1] + r[:, 1:2]
    norm = norm + r[:, 2:3]
    return r / norm


def three_interpolate(features, idx, weight):
    """features (C, m), idx (n, 3), weight (n, 3) -> (C, n)."""
    f0 = features[:, idx[:, 0]] * weight[:, 0][None, :]
    f1 = features[:, idx[:, 1]] * weight[:, 1][None, :]
    f2 = features[:, idx[:, 2]] * weight[:, 2][None, :]
    return (f0 + f1) + f2
