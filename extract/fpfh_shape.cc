// The only unit that includes PCL (its headers compile slowly).
#include "extract/fpfh_shape.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>

#include <pcl/console/print.h>
#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

namespace onral::extract {

void FpfhShapeOptions::Validate() const {
  auto fail = [](const char* what) { throw std::invalid_argument(std::string("FpfhShapeOptions::") + what); };
  if (normal_neighbors < 3) fail("normal_neighbors must be >= 3");
  if (feature_neighbors < 3) fail("feature_neighbors must be >= 3");
  if (max_points < 0) fail("max_points must be >= 0");
}

std::vector<double> FpfhShape(const std::vector<std::array<float, 3>>& points, const FpfhShapeOptions& options) {
  options.Validate();
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (std::isfinite(points[i][0]) && std::isfinite(points[i][1]) && std::isfinite(points[i][2])) keep.push_back(i);
  }
  if (keep.size() < static_cast<std::size_t>(options.feature_neighbors) + 1) {
    throw std::runtime_error("shape: cloud has " + std::to_string(keep.size()) + " finite points, need at least " +
                             std::to_string(options.feature_neighbors + 1));
  }
  if (options.max_points > 0 && keep.size() > static_cast<std::size_t>(options.max_points)) {
    std::mt19937_64 rng(options.seed);
    std::shuffle(keep.begin(), keep.end(), rng);
    keep.resize(options.max_points);
    std::sort(keep.begin(), keep.end());
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(keep.size());
  for (std::size_t i : keep) cloud->push_back(pcl::PointXYZ(points[i][0], points[i][1], points[i][2]));

  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> normal_estimation;
  normal_estimation.setInputCloud(cloud);
  normal_estimation.setSearchMethod(tree);
  normal_estimation.setKSearch(options.normal_neighbors);
  normal_estimation.compute(*normals);

  pcl::PointCloud<pcl::FPFHSignature33> features;
  pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fpfh;
  fpfh.setInputCloud(cloud);
  fpfh.setInputNormals(normals);
  fpfh.setSearchMethod(tree);
  fpfh.setKSearch(options.feature_neighbors);
  fpfh.compute(features);

  std::vector<double> pooled(33, 0.0);
  long used = 0;
  for (const auto& signature : features) {
    bool finite = true;
    for (float v : signature.histogram) finite = finite && std::isfinite(v);
    if (!finite) continue;  // a point whose normal could not be estimated
    for (int k = 0; k < 33; ++k) pooled[k] += signature.histogram[k];
    ++used;
  }
  if (used == 0) throw std::runtime_error("shape: no point has a finite FPFH (degenerate cloud)");
  for (int part = 0; part < 3; ++part) {
    const double total = std::accumulate(pooled.begin() + part * 11, pooled.begin() + part * 11 + 11, 0.0);
    for (int k = 0; k < 11; ++k) pooled[part * 11 + k] = total > 0 ? pooled[part * 11 + k] / total : 0.0;
  }
  return pooled;
}

std::vector<std::array<float, 3>> ReadPointCloud(const std::filesystem::path& path) {
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // errors are thrown, not printed
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::PCDReader reader;
  if (reader.read(path.string(), cloud) < 0) throw std::runtime_error(path.string() + ": cannot read PCD file");
  std::vector<std::array<float, 3>> points;
  for (const auto& p : cloud) {
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) points.push_back({p.x, p.y, p.z});
  }
  if (points.empty()) throw std::runtime_error(path.string() + ": PCD file has no finite x y z points (fields missing or file broken)");
  return points;
}

void WritePointCloud(const std::filesystem::path& path, const std::vector<std::array<float, 3>>& points) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (const auto& p : points) cloud.push_back(pcl::PointXYZ(p[0], p[1], p[2]));
  if (pcl::io::savePCDFileASCII(path.string(), cloud) < 0) throw std::runtime_error(path.string() + ": cannot write PCD");
}

}  // namespace onral::extract
