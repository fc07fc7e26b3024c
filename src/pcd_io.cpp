#include "laser_node/pcd_io.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/exceptions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace laser_node {

namespace {

// PCL sizes its buffer from the header before it looks at the file, so a
// header announcing billions of points is an out-of-memory kill, not an
// error. Check what the header announces against what the file holds first.
void checkDeclaredSize(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw PcdError("cannot be opened");
  const std::uint64_t file_size = static_cast<std::uint64_t>(in.tellg());
  in.seekg(0);
  std::uint64_t width = 0, height = 1, point_size = 0, fields = 0;
  std::vector<std::uint64_t> sizes, counts;
  std::string line, data;
  while (data.empty() && std::getline(in, line) && in.tellg() < (1 << 20)) {
    std::istringstream words(line);
    std::string key;
    words >> key;
    std::uint64_t v;
    if (key == "WIDTH") words >> width;
    else if (key == "HEIGHT") words >> height;
    else if (key == "SIZE") while (words >> v) sizes.push_back(v);
    else if (key == "COUNT") while (words >> v) counts.push_back(v);
    else if (key == "DATA") words >> data;
  }
  if (data.empty()) throw PcdError("not a PCD file (no DATA line in the header)");
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    point_size += sizes[i] * (i < counts.size() ? counts[i] : 1);
    fields += i < counts.size() ? counts[i] : 1;
  }
  const std::uint64_t limit = std::uint64_t(1) << 40;
  if (width > limit || height > limit || point_size > 4096)
    throw PcdError("the header's WIDTH/HEIGHT/SIZE are absurd");
  const std::uint64_t points = width * height, announced = points * point_size;
  const std::uint64_t left = file_size - std::min<std::uint64_t>(file_size, std::uint64_t(in.tellg()));
  // ascii: at least one digit and a separator per value; LZF expands at most ~100x
  const bool fits = data == "binary"              ? announced <= left
                    : data == "binary_compressed" ? announced <= 100 * left
                                                  : points * fields * 2 <= left + 1;
  if (!fits)
    throw PcdError("the header announces " + std::to_string(points) + " points but the file (" +
                   std::to_string(file_size) + " bytes) cannot hold them: truncated or corrupt");
}

}  // namespace

Points3 readPcd(const std::string& path) {
  checkDeclaredSize(path);
  pcl::PCDReader reader;
  pcl::PCLPointCloud2 header;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0, data_type = 0;
  unsigned int data_offset = 0;
  pcl::PointCloud<pcl::PointXYZ> cloud;
  try {
    if (reader.readHeader(path, header, origin, orientation, version, data_type, data_offset) < 0)
      throw PcdError("not a PCD file, or its header is malformed");
    for (const char* name : {"x", "y", "z"}) {
      if (pcl::getFieldIndex(header, name) < 0) {
        std::ostringstream fields;
        for (const auto& f : header.fields) fields << ' ' << f.name;
        throw PcdError(std::string("has no field '") + name + "' (fields:" + fields.str() + ")");
      }
    }
    if (reader.read(path, cloud) < 0)
      throw PcdError("the point data is corrupt or shorter than the header says");
  } catch (const pcl::PCLException& e) {
    throw PcdError(std::string("PCL could not read it: ") + e.what());
  } catch (const std::bad_alloc&) {
    throw PcdError("the header announces more points than fit in memory");
  }
  Points3 out(cloud.size(), 3);
  for (std::size_t i = 0; i < cloud.size(); ++i) out.row(i) << cloud[i].x, cloud[i].y, cloud[i].z;
  return out;
}

void writePcd(const std::string& path, const PointsRef& points, bool binary) {
  // The binding checked the points (shape, count, NaN); this guard is for a
  // C++ caller, as the loop below reads columns 0 and 1.
  if (points.cols() != 2 && points.cols() != 3)
    throw std::invalid_argument("points must have 2 or 3 columns, got " +
                                std::to_string(points.cols()));
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.resize(points.rows());
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    cloud[i] = pcl::PointXYZ(float(points(i, 0)), float(points(i, 1)),
                             points.cols() == 3 ? float(points(i, 2)) : 0.f);
  cloud.width = static_cast<std::uint32_t>(cloud.size());
  cloud.height = 1;
  cloud.is_dense = true;
  pcl::PCDWriter writer;
  int rc;
  try {
    // 9 significant digits round-trip a float exactly.
    rc = binary ? writer.writeBinary(path, cloud) : writer.writeASCII(path, cloud, 9);
  } catch (const pcl::PCLException& e) {
    throw PcdError(e.what());
  }
  if (rc < 0) throw PcdError("PCL could not write the file");
}

}  // namespace laser_node
