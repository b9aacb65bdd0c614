// SPDX-License-Identifier: BSD-3-Clause
// EA-NDT HD-map building (ROADVIEW D5.7 §3.2): semantic voxels -> instances -> primitives -> cells
// -> Gaussians with label vectors, and its storage in the shared map file (48-byte cells, Eq. 8).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "ndtkit/eandt/config.hpp"
#include "ndtkit/eandt/geometric_labeller.hpp"
#include "ndtkit/eandt/primitives.hpp"
#include "ndtkit/eandt/voxels.hpp"
#include "ndtkit/io/scan_source.hpp"
#include "ndtkit/map/map_file.hpp"
#include "ndtkit/map/map_scans.hpp"

namespace ndtkit::eandt {

enum class PrimitiveType : std::uint8_t { plane = 0, cylinder = 1, scattered = 2 };
const char* to_string(PrimitiveType t);

struct PrimitiveInfo {
  PrimitiveType type = PrimitiveType::plane;
  std::uint16_t semantic = 0;
  std::uint32_t instance = 0;  ///< global instance index
  Plane plane;                 ///< plane and scattered (its PCA plane)
  CylinderModel cylinder;      ///< cylinder
  double area_m2 = 0.0;        ///< observed area that fixed the number of cells
  std::uint64_t points = 0;
  std::uint32_t cells = 0;  ///< cells kept
};

/// One EA-NDT cell: exact statistics of its points and the quantised label vector.
struct EaCell {
  map::CellStats stats;
  std::uint32_t label = 0;      ///< pack_label_vector(...)
  std::uint32_t primitive = 0;  ///< index into EaNdtMap::primitives
};

struct EaNdtMap {
  double cell_size_m = 1.0;  ///< nominal cell size; also the search-grid leaf (§3.2.6)
  std::uint32_t min_points_per_cell = 5;
  double min_eigen_ratio = 0.01;
  map::LabelSpace label_space = map::LabelSpace::semantic;  ///< of the voxels it was built from
  std::string frame = "lidar0";  ///< frame of the cell means (the map file's frame)
  std::vector<EaCell> cells;
  std::vector<PrimitiveInfo> primitives;
};

/// Per-voxel stage output for the Figure-2 dumps (-1 = not part of that stage's output).
struct StageDump {
  std::vector<Eigen::Vector3f> pos;
  std::vector<std::uint16_t> semantic;
  std::vector<std::int32_t> instance, primitive, cell;
};

struct EaNdtReport {
  std::size_t voxels = 0;
  std::uint64_t points = 0;                ///< points in the voxels
  std::uint64_t points_dropped_class = 0;  ///< of classes the group table drops
  std::uint64_t points_dropped_small = 0;  ///< in instances below n_p
  std::uint64_t points_unexplained = 0;    ///< leftovers too small to be a primitive
  std::uint64_t points_dropped_cells = 0;  ///< in cells below min_points_per_cell
  std::size_t instances = 0, planes = 0, cylinders = 0, scattered = 0, cells = 0;
  double time_cluster_s = 0.0, time_primitives_s = 0.0, time_cells_s = 0.0;
};

/// Builds the map from semantic voxels (voxel size must equal cfg.voxel_m). Instances are
/// processed in parallel (num_threads); the result is the same for any thread count.
EaNdtMap build_ea_ndt(const SemanticVoxels& voxels, const EaNdtConfig& cfg, int num_threads = 1,
                      EaNdtReport* report = nullptr, StageDump* dump = nullptr);

enum class Labeller : std::uint8_t {
  truth = 0,     ///< the scans' own labels (SemanticKITTI labels/ or the simulator's)
  geometric = 1  ///< ignore labels; label_geometric() on the aggregated voxels
};

/// Aggregates the scans in the map frame (motion-compensated, filtered as `filter` says; with
/// Labeller::truth transient classes are dropped per point) into semantic voxels, relabelling
/// them with the geometric labeller when asked. Scans without labels need Labeller::geometric.
SemanticVoxels aggregate_scans(const io::ScanSource& seq, const std::vector<std::size_t>& frames,
                               const EaNdtConfig& cfg, map::ScanFilter filter, Labeller labeller,
                               int num_threads, map::BuildReport* report = nullptr,
                               const map::Progress& progress = {},
                               const GeometricLabellerConfig& geo = {});

/// Aggregates a cloud already in the map frame (e.g. the accumulated cloud of `ndtkit georef`)
/// into semantic voxels, as aggregate_scans does with scans: with Labeller::truth its transient
/// classes are dropped per point; with Labeller::geometric its labels are ignored and the voxels
/// relabelled. Labeller::truth needs a labelled cloud (InvalidArgument otherwise).
SemanticVoxels aggregate_cloud(PointCloud cloud, const EaNdtConfig& cfg, Labeller labeller,
                               const GeometricLabellerConfig& geo = {});

/// All voxels of every class relabelled by label_geometric (what Labeller::geometric does).
/// Voxels of one key in several classes are merged when they get the same label.
SemanticVoxels relabel_geometric(SemanticVoxels voxels, const GeometricLabellerConfig& geo);

/// Map file content (type ea_ndt, 48-byte cells; cells below min_points dropped) in m.frame.
map::MapFileContent to_map_file_content(const EaNdtMap& m);
/// Writes the map file of `m`; with a geodetic origin, where m.frame lies on Earth.
void save_ea_ndt_map(const std::filesystem::path& path, const EaNdtMap& m,
                     const map::MapEncoding& encoding = {},
                     const std::optional<io::Geodetic>& geodetic_origin = std::nullopt);

}  // namespace ndtkit::eandt
