// SPDX-License-Identifier: BSD-3-Clause
// Writes the seed corpus of every fuzz target (fuzz/corpus/<target>/) with ndtkit's own writers:
// small valid files of each format, so fuzzing starts from inputs that pass the checks. Inputs
// of targets that pick a reader with their first byte (kitti, trajectory, side_files) carry that
// byte. Usage: make_seeds OUT_DIR SOURCE_DIR (the scenarios are copied from SOURCE_DIR/config).
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "ndtkit/config/config.hpp"
#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/atomic_file.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/io/kitti.hpp"
#include "ndtkit/io/ros_messages.hpp"
#include "ndtkit/io/trajectory.hpp"
#include "ndtkit/map/tiles.hpp"
#include "seed_maps.hpp"

namespace fs = std::filesystem;
using namespace ndtkit;

namespace {

ndtkit::PointCloud small_cloud(bool labels, bool times, bool rings) {
  ndtkit::PointCloud c;
  for (int i = 0; i < 12; ++i) {
    c.xyz.emplace_back(0.5f * i, 1.0f - 0.25f * i, 0.1f * (i % 3));
    c.intensity.push_back(0.1f * i);
    if (labels) c.label.push_back(i % 2 ? 40u : 50u);
    if (times) c.time.push_back(0.008f * i);
    if (rings) c.ring.push_back(static_cast<std::uint16_t>(i % 4));
  }
  return c;
}

/// `file` with the reader-picking byte `which` in front, as `out`.
void with_selector(const fs::path& file, char which, const fs::path& out) {
  const std::vector<std::uint8_t> body = io::read_file_bytes(file);
  std::string bytes(1, which);
  bytes.append(body.begin(), body.end());
  io::write_file_atomic(out, bytes);
  fs::remove(file);
}

void text(const fs::path& out, const std::string& s) { io::write_file_atomic(out, s); }

void clouds(const fs::path& out) {
  const ndtkit::PointCloud full = small_cloud(true, true, true), plain = small_cloud(false, 0, 0);
  io::write_pcd(out / "pcd/ascii_all_fields.pcd", full, io::PcdEncoding::ascii);
  io::write_pcd(out / "pcd/binary_all_fields.pcd", full, io::PcdEncoding::binary);
  io::write_pcd(out / "pcd/compressed.pcd", full, io::PcdEncoding::binary_compressed);
  io::write_pcd(out / "pcd/ascii_xyzi.pcd", plain, io::PcdEncoding::ascii);
  io::write_ply(out / "ply/all_fields.ply", full);
  io::write_ply(out / "ply/xyzi.ply", plain);
  text(out / "ply/ascii.ply",
       "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n0 0 0\n1 2 3\n");
}

void kitti(const fs::path& out) {
  const fs::path k = out / "kitti";
  io::write_kitti_bin(k / "bin", small_cloud(false, false, false));
  with_selector(k / "bin", 0, k / "scan.bin");
  io::write_labels(k / "labels", {40u, 50u, 0x00010028u, 252u});
  with_selector(k / "labels", 1, k / "scan.label");
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 3; ++i) poses.push_back(lie::pose_from_xyzrpy(i, 0.1 * i, 0, 0, 0, 0.05 * i));
  io::write_kitti_poses(k / "poses", poses);
  with_selector(k / "poses", 2, k / "poses.txt");
  text(k / "times", "0.000000e+00\n1.037359e-01\n2.073381e-01\n");
  with_selector(k / "times", 3, k / "times.txt");
  text(k / "calib", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nTr: 0 -1 0 0 0 0 -1 -0.08 1 0 0 -0.27\n");
  with_selector(k / "calib", 4, k / "calib.txt");

  const fs::path t = out / "trajectory";
  io::Trajectory traj;
  traj.stamps = {0.0, 0.1, 0.2};
  traj.poses = poses;
  io::write_tum(t / "tum", traj);
  with_selector(t / "tum", 0, t / "poses.tum");
  io::write_kitti_trajectory(t / "kitti", traj);
  with_selector(t / "kitti", 1, t / "poses_kitti.txt");

  const fs::path s = out / "side_files";
  text(s / "gnss", "# t x y z sigma\n0.0 1.0 2.0 0.5 0.02\n0.1 1.5 2.0 0.5 0.02\n");
  with_selector(s / "gnss", 0, s / "gnss_ppk.txt");
  text(s / "imu", "# t ax ay az gx gy gz\n0.00 0.1 0 9.81 0 0 0.01\n0.01 0.1 0 9.81 0 0 0.02\n");
  with_selector(s / "imu", 1, s / "imu.txt");
}

/// A pcap of `packets` synthetic Velodyne data packets (Ethernet, IPv4, UDP to port 2368), each
/// block 10 degrees on from the last: three packets a turn. Written byte by byte: the seed must
/// not need libpcap's writer. The first byte is the target's selector: the model from the packets.
void velodyne_pcap(const fs::path& path, int packets, std::uint8_t product) {
  std::string b(1, '\0');
  const auto put = [&](std::uint64_t v, int bytes, bool big = false) {
    for (int k = 0; k < bytes; ++k) b += char((v >> (8 * (big ? bytes - 1 - k : k))) & 0xFF);
  };
  put(0xa1b2c3d4, 4), put(2, 2), put(4, 2), put(0, 4), put(0, 4), put(65535, 4), put(1, 4);
  for (int i = 0; i < packets; ++i) {
    const std::uint32_t t_us = 1000 + 553u * i;
    put(1700000000, 4), put(t_us, 4), put(1248, 4), put(1248, 4);
    b += std::string(12, '\xff');  // Ethernet: broadcast, any source, then IPv4
    put(0x0800, 2, true);
    put(0x4500, 2, true), put(1234, 2, true), put(0, 4), put(0xff11, 2, true), put(0, 2),
        put(0xc0a801c8, 4, true), put(0xffffffff, 4);
    put(2368, 2, true), put(2368, 2, true), put(1214, 2, true), put(0, 2);
    for (int blk = 0; blk < 12; ++blk) {
      put(0xeeff, 2), put(((i * 12 + blk) * 1000) % 36000, 2);
      for (int ch = 0; ch < 32; ++ch) put(500 + 37 * ch + 11 * blk, 2), put(ch * 7, 1);
    }
    put(t_us, 4), put(0x37, 1), put(product, 1);
  }
  text(path, b);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: make_seeds OUT_DIR SOURCE_DIR\n";
    return 2;
  }
  const fs::path out = argv[1], src = argv[2];
  for (const char* t : {"map_file", "tile_index", "pcd", "ply", "kitti", "pcap", "ros",
                        "trajectory", "side_files", "config", "scenario"})
    fs::create_directories(out / t);
  try {
    map::write_map_file(out / "map_file/ndt.ndtmap", fuzz::small_map());
    map::write_map_file(out / "map_file/ea_ndt.ndtmap", fuzz::small_map(map::MapType::ea_ndt));
    for (const auto type : {map::MapType::ndt, map::MapType::ea_ndt}) {
      map::MapFileContent compact = fuzz::small_map(type);
      compact.info.encoding = map::MapEncoding{};
      compact.info.encoding.cells_per_block = 5;  // several blocks
      compact.cells[3].intensity = -1.0f;         // bfloat16 intensities
      map::write_map_file(out / "map_file" / fmt::format("{}_compact.ndtmap", map::to_string(type)),
                          compact);
    }
    const fs::path tiles = out / "tiles.tmp";
    map::write_map_tiles(tiles, fuzz::small_map(), 2.0);  // the recipe fuzz_tile_index uses
    fs::copy_file(tiles / "tiles.yaml", out / "tile_index/tiles.yaml",
                  fs::copy_options::overwrite_existing);
    fs::remove_all(tiles);
    clouds(out);
    kitti(out);
    for (const auto enc : {io::RosEncoding::cdr, io::RosEncoding::ros1}) {  // selectors 0 and 4
      const std::vector<std::uint8_t> m = io::encode_point_cloud2(
          small_cloud(false, true, true), 1'700'000'000'000'000'000, "lidar", enc);
      text(out / "ros" / (enc == io::RosEncoding::cdr ? "cloud.cdr" : "cloud.ros1"),
           std::string(1, enc == io::RosEncoding::cdr ? '\0' : '\4') +
               std::string(m.begin(), m.end()));
    }
    velodyne_pcap(out / "pcap/hdl32e.pcap", 8, 0x21);
    velodyne_pcap(out / "pcap/vlp16.pcap", 8, 0x22);
    text(out / "config/default.yaml", config::dump_config(config::Config{}));
    text(out / "config/small.yaml", "localization:\n  max_correction_m: 1.5\nnum_threads: 2\n");
    for (const auto& e : fs::directory_iterator(src / "config/scenarios"))
      fs::copy_file(e.path(), out / "scenario" / e.path().filename(),
                    fs::copy_options::overwrite_existing);
  } catch (const std::exception& e) {
    std::cerr << "make_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
