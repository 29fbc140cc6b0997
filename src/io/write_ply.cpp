// Coloured point clouds as binary PLY. PCL's writer when available (the only PCL user in the
// project); a plain writer of the same layout otherwise, so builds without PCL still work.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "src/io/write.h"

#ifdef MMISM_HAVE_PCL
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#endif

namespace mmism::io {

void write_points_ply(const std::string& path, const std::vector<float>& xyz,
                      const std::vector<uint8_t>& rgb) {
  const size_t n = xyz.size() / 3;
  if (rgb.size() != n * 3) throw std::runtime_error(path + ": point and colour counts differ");
#ifdef MMISM_HAVE_PCL
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  cloud.resize(n);
  cloud.width = static_cast<uint32_t>(n);
  cloud.height = 1;
  cloud.is_dense = true;
  for (size_t i = 0; i < n; ++i) {
    auto& p = cloud[i];
    p.x = xyz[3 * i];
    p.y = xyz[3 * i + 1];
    p.z = xyz[3 * i + 2];
    p.r = rgb[3 * i];
    p.g = rgb[3 * i + 1];
    p.b = rgb[3 * i + 2];
  }
  size_t slash = path.rfind('/');
  std::string dir = slash == std::string::npos ? std::string(".") : path.substr(0, slash);
  std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  std::string tmp = dir + "/." + name + ".tmp" + std::to_string(::getpid());
  pcl::PLYWriter writer;
  if (n == 0 || writer.write(tmp, cloud, /*binary=*/true, /*use_camera=*/false) != 0) {
    if (n != 0) {
      std::remove(tmp.c_str());
      throw std::runtime_error(path + ": PCL could not write the PLY file");
    }
  } else {
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
      std::remove(tmp.c_str());
      throw std::runtime_error(path + ": rename failed: " + std::strerror(errno));
    }
    return;
  }
#endif
  // No PCL, or an empty cloud (PCL refuses those): the same layout by hand.
  std::string out = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(n) +
                    "\nproperty float x\nproperty float y\nproperty float z\n"
                    "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (size_t i = 0; i < n; ++i) {
    out.append(reinterpret_cast<const char*>(&xyz[3 * i]), 3 * sizeof(float));
    out.append(reinterpret_cast<const char*>(&rgb[3 * i]), 3);
  }
  write_file_atomic(path, out);
}

void cloud_from_depth(const float* depth, const uint8_t* rgb, int width, int height, float fx,
                      float fy, float cx, float cy, const std::array<double, 16>* T,
                      float min_depth, float max_depth, int step, std::vector<float>& xyz,
                      std::vector<uint8_t>& colours) {
  xyz.clear();
  colours.clear();
  step = step < 1 ? 1 : step;
  const size_t most = size_t(std::max(0, (width + step - 1) / step)) * size_t(std::max(0, (height + step - 1) / step));
  xyz.reserve(3 * most);  // one allocation each, not a dozen regrowths per frame
  colours.reserve(3 * most);
  for (int v = 0; v < height; v += step)
    for (int u = 0; u < width; u += step) {
      const int64_t i = int64_t(v) * width + u;
      const float d = depth[i];
      if (!(d > min_depth && d < max_depth)) continue;
      double x = (u - cx) * d / fx, y = (v - cy) * d / fy, z = d;
      if (T) {
        const auto& M = *T;
        double wx = M[0] * x + M[1] * y + M[2] * z + M[3];
        double wy = M[4] * x + M[5] * y + M[6] * z + M[7];
        double wz = M[8] * x + M[9] * y + M[10] * z + M[11];
        x = wx, y = wy, z = wz;
      }
      xyz.push_back(static_cast<float>(x));
      xyz.push_back(static_cast<float>(y));
      xyz.push_back(static_cast<float>(z));
      for (int c = 0; c < 3; ++c) colours.push_back(rgb ? rgb[i * 3 + c] : 255);
    }
}

}  // namespace mmism::io
