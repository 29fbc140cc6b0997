// The optional `<id>_3dod_mesh.ply` of a synthetic room (ARKitScenes ships the ARKit mesh
// there): the room shell, every furniture part and, per limb of each person, the oriented box
// around its capsule, as a coloured triangle mesh in world coordinates (ASCII PLY: x y z
// float, red green blue uchar; faces of 3 vertex indices, counter-clockwise seen from outside).
#include <cmath>
#include <cstdio>
#include <string>

#include "src/io/synth_scene.h"

namespace mmism::io::synth {
namespace {

struct Mesh {
  std::string vertices, faces;
  int nv = 0, nf = 0;

  // A box of centre c, half lengths h along the rows of A; inward-facing for the room shell.
  void box(const V3& c, const V3& h, const M3& A, const V3& colour, bool inward = false) {
    const int base = nv;
    char line[160];
    for (int k = 0; k < 8; ++k) {
      const V3 local((k & 1) ? h.x() : -h.x(), (k & 2) ? h.y() : -h.y(), (k & 4) ? h.z() : -h.z());
      const V3 p = c + A.transpose() * local;
      std::snprintf(line, sizeof line, "%.5f %.5f %.5f %d %d %d\n", p.x(), p.y(), p.z(),
                    static_cast<int>(std::lround(std::min(255.0, colour.x()))),
                    static_cast<int>(std::lround(std::min(255.0, colour.y()))),
                    static_cast<int>(std::lround(std::min(255.0, colour.z()))));
      vertices += line;
      ++nv;
    }
    // Quads (corner bits), counter-clockwise seen from outside, split into two triangles.
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
      const int t[2][3] = {{q[0], q[1], q[2]}, {q[0], q[2], q[3]}};
      for (const auto& tri : t) {
        if (inward) std::snprintf(line, sizeof line, "3 %d %d %d\n", base + tri[0], base + tri[2], base + tri[1]);
        else std::snprintf(line, sizeof line, "3 %d %d %d\n", base + tri[0], base + tri[1], base + tri[2]);
        faces += line;
        ++nf;
      }
    }
  }
};

}  // namespace

std::string room_mesh_ply(const Room& room) {
  Mesh m;
  const V3 half(room.lx / 2, room.ly / 2, room.h / 2);
  m.box(half, half, M3::Identity(), room.wall_colour[0], /*inward=*/true);
  for (const Part& p : room.parts) m.box(p.centre, p.half, p.A, p.colour);
  for (const Capsule& c : room.limbs) {
    const V3 axis = c.b - c.a;
    const double len = axis.norm();
    M3 A = M3::Identity();
    if (len > 1e-9) {  // rows: the limb's direction and two perpendiculars
      const V3 x = axis / len;
      const V3 y = (std::fabs(x.z()) < 0.9 ? x.cross(V3(0, 0, 1)) : x.cross(V3(1, 0, 0))).normalized();
      A.row(0) = x;
      A.row(1) = y;
      A.row(2) = x.cross(y);
    }
    m.box(0.5 * (c.a + c.b), V3(len / 2 + c.r, c.r, c.r), A, c.colour);
  }
  return "ply\nformat ascii 1.0\ncomment mmism synth room mesh\nelement vertex " + std::to_string(m.nv) +
         "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
         "property uchar blue\nelement face " + std::to_string(m.nf) +
         "\nproperty list uchar int vertex_indices\nend_header\n" + m.vertices + m.faces;
}

}  // namespace mmism::io::synth
