// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/eandt/build.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cmath>

#include "ndtkit/core/error.hpp"
#include "ndtkit/eandt/cluster.hpp"
#include "ndtkit/map/label_vector.hpp"

namespace ndtkit::eandt {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// One instance to model: its class, group and voxels (indices into the class's voxels).
struct Instance {
  std::uint16_t semantic = 0;
  Group group = Group::planar;
  const ClassVoxels* voxels = nullptr;
  std::vector<std::uint32_t> members;
};

/// What one instance contributes; local primitive indices.
struct InstanceOutput {
  std::vector<PrimitiveInfo> primitives;
  std::vector<EaCell> cells;
  std::vector<std::int32_t> voxel_primitive, voxel_cell;  // per member, local (-1 = none)
  std::uint64_t unexplained = 0, dropped_cells = 0;
};

std::uint64_t mix(std::uint64_t a, std::uint64_t b) {
  std::uint64_t k = a ^ (b + 0x9e3779b97f4a7c15ull + (a << 6) + (a >> 2));
  k ^= k >> 31;
  k *= 0xbf58476d1ce4e5b9ull;
  return k ^ (k >> 29);
}

class InstanceModeller {
 public:
  InstanceModeller(const Instance& in, const EaNdtConfig& cfg, std::uint64_t seed)
      : in_(in), cfg_(cfg), rng_(seed) {
    const std::size_t n = in.members.size();
    tsl::robin_map<std::uint64_t, std::uint32_t, VoxelKeyHash> local;
    std::vector<std::uint64_t> keys(n);
    pts_.pos.resize(n);
    pts_.weight.resize(n);
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::uint32_t v = in.members[k];
      keys[k] = in.voxels->keys[v];
      local.emplace(keys[k], k);
      pts_.pos[k] = in.voxels->stats[v].mean;
      pts_.weight[k] = in.voxels->stats[v].count;
    }
    pts_.normal = voxel_normals(keys, pts_.pos, pts_.weight, local);
    out_.voxel_primitive.assign(n, -1);
    out_.voxel_cell.assign(n, -1);
  }

  InstanceOutput run() {
    std::vector<std::uint32_t> all(in_.members.size());
    for (std::uint32_t k = 0; k < all.size(); ++k) all[k] = k;
    if (in_.group == Group::cylindrical && try_cylinder(all)) return std::move(out_);
    if (in_.group == Group::ground) {
      for (const auto& part : ground_parts(all)) planar(part, cfg_.ground_plane_distance_m);
    } else {
      planar(all, cfg_.plane_distance_m);
    }
    return std::move(out_);
  }

 private:
  std::uint64_t weight(const std::vector<std::uint32_t>& s) const {
    std::uint64_t w = 0;
    for (const auto k : s) w += pts_.weight[k];
    return w;
  }

  bool try_cylinder(const std::vector<std::uint32_t>& all) {
    CylinderModel cyl;
    std::vector<map::CellStats> stats;
    stats.reserve(in_.members.size());
    for (const auto v : in_.members) stats.push_back(in_.voxels->stats[v]);
    if (!fit_cylinder(stats, cyl)) return false;
    if (cyl.radius > 1.0 || cyl.rms_m > cfg_.plane_distance_m) return false;
    PrimitiveInfo p;
    p.type = PrimitiveType::cylinder;
    p.cylinder = cyl;
    p.area_m2 = cylinder_area(pts_.pos, all, cyl, cfg_.raster_m);
    add_primitive(p, all);
    return true;
  }

  /// Ground instances split by k-means++ (on x, y) into roundish areas of ~ground_area_m2.
  std::vector<std::vector<std::uint32_t>> ground_parts(const std::vector<std::uint32_t>& all) {
    Plane horizontal;  // z = 0: the footprint area
    const double area = plane_area(pts_.pos, all, horizontal, cfg_.raster_m);
    const int k = std::max(1, static_cast<int>(std::lround(area / cfg_.ground_area_m2)));
    if (k == 1) return {all};
    std::vector<Eigen::Vector3d> xy(all.size());
    std::vector<double> w(all.size());
    for (std::size_t i = 0; i < all.size(); ++i) {
      xy[i] = {pts_.pos[all[i]].x(), pts_.pos[all[i]].y(), 0.0};
      w[i] = pts_.weight[all[i]];
    }
    const KMeans km =
        kmeans_pp(xy, w, k, cfg_.kmeans_iterations, std::sqrt(cfg_.ground_area_m2), rng_);
    std::vector<std::vector<std::uint32_t>> parts(km.centres.size());
    for (std::size_t i = 0; i < all.size(); ++i) parts[km.assignment[i]].push_back(all[i]);
    std::erase_if(parts, [](const auto& p) { return p.empty(); });
    return parts;
  }

  void planar(const std::vector<std::uint32_t>& subset, double distance_m) {
    PlaneParams pp;
    pp.distance_m = distance_m;
    pp.alpha = cfg_.normal_distance_weight;
    pp.reading = cfg_.alpha_reading;
    pp.iterations = cfg_.ransac_iterations;
    pp.min_points = cfg_.min_plane_points;
    pp.min_elements = cfg_.min_plane_voxels;
    pp.update_derived();
    std::vector<std::uint32_t> rest;
    for (auto& f : extract_planes(pts_, subset, pp, rng_, &rest)) {
      PrimitiveInfo p;
      p.type = PrimitiveType::plane;
      p.plane = f.plane;
      p.area_m2 = plane_area(pts_.pos, f.members, f.plane, cfg_.raster_m);
      add_primitive(p, f.members);
    }
    if (rest.empty()) return;
    const std::uint64_t w = weight(rest);
    if (w < cfg_.cluster_min_points || rest.size() < 3) {
      out_.unexplained += w;
      return;
    }
    PrimitiveInfo p;
    p.type = PrimitiveType::scattered;
    p.plane = fit_plane(pts_.pos, pts_.weight, rest);
    p.area_m2 = plane_area(pts_.pos, rest, p.plane, cfg_.raster_m);
    add_primitive(p, rest);
  }

  /// Cell clustering (§3.2.4): k-means++ with k = observed area / cell area, then the cells.
  void add_primitive(PrimitiveInfo p, const std::vector<std::uint32_t>& members) {
    p.semantic = in_.semantic;
    p.points = weight(members);
    const double cell_m = cfg_.cell_size_for(in_.group);
    const int k = std::max(1, static_cast<int>(std::lround(p.area_m2 / (cell_m * cell_m))));
    std::vector<Eigen::Vector3d> pos(members.size());
    std::vector<double> w(members.size());
    for (std::size_t i = 0; i < members.size(); ++i) {
      pos[i] = pts_.pos[members[i]];
      w[i] = pts_.weight[members[i]];
    }
    const KMeans km = kmeans_pp(pos, w, k, cfg_.kmeans_iterations, cell_m, rng_);
    std::vector<map::CellStats> cells(km.centres.size());
    for (std::size_t i = 0; i < members.size(); ++i) {
      cells[km.assignment[i]].merge(in_.voxels->stats[in_.members[members[i]]]);
    }
    const auto prim = static_cast<std::int32_t>(out_.primitives.size());
    std::vector<std::int32_t> cell_index(cells.size(), -1);
    map::LabelVector lv;
    lv.class_a = static_cast<std::uint8_t>(in_.semantic);
    lv.share_a = 1.0f;  // instances are single-class: the mean label vector is one-hot
    for (std::size_t c = 0; c < cells.size(); ++c) {
      if (cells[c].count < cfg_.min_points_per_cell) {
        out_.dropped_cells += cells[c].count;
        continue;
      }
      cell_index[c] = static_cast<std::int32_t>(out_.cells.size());
      out_.cells.push_back(
          {cells[c], map::pack_label_vector(lv), static_cast<std::uint32_t>(prim)});
      ++p.cells;
    }
    for (std::size_t i = 0; i < members.size(); ++i) {
      out_.voxel_primitive[members[i]] = prim;
      out_.voxel_cell[members[i]] = cell_index[km.assignment[i]];
    }
    out_.primitives.push_back(p);
  }

  const Instance& in_;
  const EaNdtConfig& cfg_;
  std::mt19937_64 rng_;
  InstancePoints pts_;
  InstanceOutput out_;
};

}  // namespace

const char* to_string(PrimitiveType t) {
  switch (t) {
    case PrimitiveType::plane:
      return "plane";
    case PrimitiveType::cylinder:
      return "cylinder";
    case PrimitiveType::scattered:
      break;
  }
  return "scattered";
}

namespace {

/// Instance clustering per semantic class (§3.2.2): the classes in parallel, then the instances
/// numbered in class order. `voxel_instance` gets each class's voxels' instance (-1: none).
std::vector<Instance> cluster_instances(const SemanticVoxels& voxels, const EaNdtConfig& cfg,
                                        tbb::task_arena& arena, EaNdtReport& rep,
                                        std::vector<std::vector<std::int32_t>>& voxel_instance) {
  std::vector<std::pair<std::uint16_t, const ClassVoxels*>> classes;
  for (const auto& [cls, cv] : voxels.classes()) classes.emplace_back(cls, &cv);
  std::vector<Clusters> clusters(classes.size());
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, classes.size(), [&](std::size_t c) {
      const Group g = cfg.groups.group_of(classes[c].first);
      if (g == Group::dropped) return;
      const ClassVoxels& cv = *classes[c].second;
      const bool ground = g == Group::ground;
      std::vector<Eigen::Vector3d> pos(cv.keys.size());
      std::vector<std::uint32_t> w(cv.keys.size());
      for (std::size_t i = 0; i < pos.size(); ++i) {
        pos[i] = cv.stats[i].mean;
        w[i] = cv.stats[i].count;
      }
      clusters[c] = euclidean_clusters(
          pos, w, ground ? cfg.ground_cluster_distance_m : cfg.cluster_distance_m,
          ground ? cfg.ground_cluster_min_points : cfg.cluster_min_points);
    });
  });
  std::vector<Instance> instances;
  voxel_instance.clear();
  for (std::size_t c = 0; c < classes.size(); ++c) {
    const auto [cls, cvp] = classes[c];
    const ClassVoxels& cv = *cvp;
    voxel_instance.emplace_back(cv.keys.size(), -1);
    const Group g = cfg.groups.group_of(cls);
    if (g == Group::dropped) {
      rep.points_dropped_class += cv.points();
      continue;
    }
    const Clusters& cl = clusters[c];
    const std::size_t first = instances.size();
    for (int k = 0; k < cl.count; ++k) instances.push_back({cls, g, &cv, {}});
    for (std::uint32_t i = 0; i < cl.id.size(); ++i) {
      if (cl.id[i] < 0) {
        rep.points_dropped_small += cv.stats[i].count;
        continue;
      }
      instances[first + static_cast<std::size_t>(cl.id[i])].members.push_back(i);
      voxel_instance.back()[i] = static_cast<std::int32_t>(first) + cl.id[i];
    }
  }
  return instances;
}

/// The instances' primitives and cells in instance order; prim_base and cell_base get where each
/// instance's primitives and cells start in the map.
void gather_outputs(std::vector<InstanceOutput>& outputs, EaNdtMap& m, EaNdtReport& rep,
                    std::vector<std::uint32_t>& prim_base, std::vector<std::uint32_t>& cell_base) {
  prim_base.resize(outputs.size());
  cell_base.resize(outputs.size());
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    InstanceOutput& o = outputs[i];
    prim_base[i] = static_cast<std::uint32_t>(m.primitives.size());
    cell_base[i] = static_cast<std::uint32_t>(m.cells.size());
    for (auto& p : o.primitives) {
      p.instance = static_cast<std::uint32_t>(i);
      rep.planes += p.type == PrimitiveType::plane;
      rep.cylinders += p.type == PrimitiveType::cylinder;
      rep.scattered += p.type == PrimitiveType::scattered;
      m.primitives.push_back(p);
    }
    for (auto c : o.cells) {
      c.primitive += prim_base[i];
      m.cells.push_back(c);
    }
    rep.points_unexplained += o.unexplained;
    rep.points_dropped_cells += o.dropped_cells;
  }
}

/// Every voxel with its class, instance, primitive and cell (the stage PLYs of `--dump`).
void fill_dump(const SemanticVoxels& voxels, const std::vector<Instance>& instances,
               const std::vector<InstanceOutput>& outputs,
               const std::vector<std::vector<std::int32_t>>& voxel_instance,
               const std::vector<std::uint32_t>& prim_base,
               const std::vector<std::uint32_t>& cell_base, StageDump& dump) {
  dump = {};
  std::size_t class_index = 0;
  for (const auto& [cls, cv] : voxels.classes()) {
    const auto& vi = voxel_instance[class_index++];
    for (std::size_t v = 0; v < cv.keys.size(); ++v) {
      dump.pos.push_back(cv.stats[v].mean.cast<float>());
      dump.semantic.push_back(cls);
      dump.instance.push_back(vi[v]);
      dump.primitive.push_back(-1);
      dump.cell.push_back(-1);
    }
  }
  // Voxel positions in the dump follow class order; members index into their class.
  std::map<const ClassVoxels*, std::size_t> offset_of;
  std::size_t off = 0;
  for (const auto& [cls, cv] : voxels.classes()) {
    offset_of[&cv] = off;
    off += cv.keys.size();
  }
  for (std::size_t i = 0; i < instances.size(); ++i) {
    const std::size_t base = offset_of.at(instances[i].voxels);
    for (std::size_t k = 0; k < instances[i].members.size(); ++k) {
      const std::size_t d = base + instances[i].members[k];
      const std::int32_t lp = outputs[i].voxel_primitive[k];
      const std::int32_t lc = outputs[i].voxel_cell[k];
      dump.primitive[d] = lp < 0 ? -1 : static_cast<std::int32_t>(prim_base[i]) + lp;
      dump.cell[d] = lc < 0 ? -1 : static_cast<std::int32_t>(cell_base[i]) + lc;
    }
  }
}

}  // namespace

EaNdtMap build_ea_ndt(const SemanticVoxels& voxels, const EaNdtConfig& cfg, int num_threads,
                      EaNdtReport* report, StageDump* dump) {
  cfg.validate();
  if (std::abs(voxels.voxel_size() - cfg.voxel_m) > 1e-12) {
    throw InvalidArgument("build_ea_ndt: voxel size of the input differs from voxel_m");
  }
  EaNdtReport rep;
  rep.voxels = voxels.voxels();
  rep.points = voxels.points();
  auto t0 = Clock::now();
  tbb::task_arena arena(std::max(1, num_threads));
  std::vector<std::vector<std::int32_t>> voxel_instance;  // per class, for the dump
  const std::vector<Instance> instances =
      cluster_instances(voxels, cfg, arena, rep, voxel_instance);
  rep.instances = instances.size();
  rep.time_cluster_s = seconds_since(t0);
  // Primitives and cells per instance, in parallel; gathered in instance order.
  t0 = Clock::now();
  std::vector<InstanceOutput> outputs(instances.size());
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, instances.size(), [&](std::size_t i) {
      outputs[i] = InstanceModeller(instances[i], cfg, mix(cfg.seed, i)).run();
    });
  });
  rep.time_primitives_s = seconds_since(t0);
  t0 = Clock::now();
  EaNdtMap m;
  m.label_space = voxels.label_space();
  m.cell_size_m = cfg.cell_size_m;
  m.min_points_per_cell = cfg.min_points_per_cell;
  m.min_eigen_ratio = cfg.min_eigen_ratio;
  std::vector<std::uint32_t> prim_base, cell_base;
  gather_outputs(outputs, m, rep, prim_base, cell_base);
  rep.cells = m.cells.size();
  if (dump) fill_dump(voxels, instances, outputs, voxel_instance, prim_base, cell_base, *dump);
  rep.time_cells_s = seconds_since(t0);
  if (report) *report = rep;
  return m;
}

SemanticVoxels relabel_geometric(SemanticVoxels voxels, const GeometricLabellerConfig& geo) {
  auto& classes = voxels.mutable_classes();
  // Keys are unique within a class, not across classes. One class (unlabelled scans, as
  // Labeller::geometric aggregates them) is moved, not copied.
  const bool unique_keys = classes.size() <= 1;
  ClassVoxels all;
  for (auto& [cls, cv] : classes) {
    if (unique_keys) {
      all = std::move(cv);
      break;
    }
    all.keys.insert(all.keys.end(), cv.keys.begin(), cv.keys.end());
    all.stats.insert(all.stats.end(), cv.stats.begin(), cv.stats.end());
  }
  const std::vector<std::uint16_t> labels = label_geometric(all.stats, geo);
  SemanticVoxels out(voxels.voxel_size());
  out.set_label_space(map::LabelSpace::geometric);
  if (!unique_keys) {  // a key in several classes: merged through the index when labels agree
    for (std::size_t i = 0; i < labels.size(); ++i) out.add(labels[i], all.keys[i], all.stats[i]);
    return out;
  }
  // Unique keys move straight into their new classes, in order (add() rebuilds the index lazily).
  std::map<std::uint16_t, std::size_t> counts;
  for (const std::uint16_t l : labels) ++counts[l];
  for (const auto& [l, n] : counts) {
    ClassVoxels& c = out.mutable_classes()[l];
    c.keys.reserve(n);
    c.stats.reserve(n);
  }
  for (std::size_t i = 0; i < labels.size(); ++i) {
    ClassVoxels& c = out.mutable_classes().find(labels[i])->second;
    c.keys.push_back(all.keys[i]);
    c.stats.push_back(all.stats[i]);
  }
  return out;
}

SemanticVoxels aggregate_scans(const io::ScanSource& seq, const std::vector<std::size_t>& frames,
                               const EaNdtConfig& cfg, map::ScanFilter filter, Labeller labeller,
                               int num_threads, map::BuildReport* report,
                               const map::Progress& progress, const GeometricLabellerConfig& geo) {
  if (labeller == Labeller::truth && !seq.has_labels()) {
    throw InvalidArgument(seq.name() +
                          ": EA-NDT with true labels needs labels/; use the geometric labeller");
  }
  if (labeller == Labeller::geometric) {
    filter.keep_labels = false;
    filter.drop_transient = false;
  } else {
    filter.keep_labels = true;
  }
  // Scans are loaded in parallel; each is then added to the sharded accumulator in frame order.
  VoxelAccumulator acc(cfg.voxel_m, num_threads);
  map::accumulate_map_scans(
      seq, frames, filter, num_threads, [&](const PointCloud& cloud) { return acc.prepare(cloud); },
      [&](VoxelAccumulator::Prepared&& p) { acc.insert(p); }, report, progress);
  SemanticVoxels all = acc.take();
  if (labeller == Labeller::geometric) return relabel_geometric(std::move(all), geo);
  return all;
}

SemanticVoxels aggregate_cloud(PointCloud cloud, const EaNdtConfig& cfg, Labeller labeller,
                               const GeometricLabellerConfig& geo) {
  if (labeller == Labeller::truth && !cloud.has_labels()) {
    throw InvalidArgument(
        "EA-NDT with true labels needs a labelled cloud; use the geometric labeller");
  }
  if (labeller == Labeller::geometric) {
    cloud.label.clear();
  } else {
    cloud = map::without_transient(cloud);
  }
  SemanticVoxels voxels(cfg.voxel_m);
  voxels.insert(cloud);
  if (labeller == Labeller::geometric) return relabel_geometric(std::move(voxels), geo);
  return voxels;
}

map::MapFileContent to_map_file_content(const EaNdtMap& m) {
  map::MapFileContent c;
  c.info.type = map::MapType::ea_ndt;
  c.info.cell_size_m = m.cell_size_m;
  c.info.frame = m.frame;
  c.info.min_points_per_cell = m.min_points_per_cell;
  c.info.min_eigen_ratio = static_cast<float>(m.min_eigen_ratio);
  c.info.label_space = m.label_space;
  c.cells.reserve(m.cells.size());
  if (!m.cells.empty()) {  // origin on the cell grid near the centroid keeps floats precise
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const auto& cell : m.cells) sum += cell.stats.mean;
    c.info.origin =
        (sum / static_cast<double>(m.cells.size()) / m.cell_size_m).array().floor() * m.cell_size_m;
  }
  for (const auto& cell : m.cells) {
    if (cell.stats.count < m.min_points_per_cell) continue;
    map::StoredCell s;
    s.mean = cell.stats.mean;
    s.intensity = static_cast<float>(cell.stats.intensity_mean);
    s.cov = map::pack_cov(cell.stats.covariance());
    s.count = cell.stats.count;
    s.label = cell.label;
    c.cells.push_back(s);
  }
  return c;
}

void save_ea_ndt_map(const std::filesystem::path& path, const EaNdtMap& m,
                     const map::MapEncoding& encoding,
                     const std::optional<io::Geodetic>& geodetic_origin) {
  map::MapFileContent content = to_map_file_content(m);
  content.info.encoding = encoding;
  content.info.geodetic_origin = geodetic_origin;
  map::write_map_file(path, content);
}

}  // namespace ndtkit::eandt
