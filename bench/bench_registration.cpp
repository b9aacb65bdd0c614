// SPDX-License-Identifier: BSD-3-Clause
// ndtkit_bench_registration: our P2D and D2D against PCL's NormalDistributionsTransform on the
// same scan pair, the same preprocessed inputs and the same initial guesses, in one process.
//   ndtkit_bench_registration [--data DIR] [--draws N] [--json]
#include <pcl/point_types.h>
#include <pcl/registration/ndt.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "ndtkit/core/lie.hpp"
#include "ndtkit/io/cloud_file.hpp"
#include "ndtkit/registration/align.hpp"
#include "ndtkit/registration/source.hpp"

using namespace ndtkit;
using namespace ndtkit::registration;

namespace {

struct Row {
  std::string method, start;
  int threads = 1;
  std::vector<double> ms, t_err, r_err, t_err2, r_err2;
};

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const std::vector<Eigen::Vector3d>& pts) {
  auto c = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : pts) c->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
  return c;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}
double maxv(const std::vector<double>& v) {
  return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = "../shared/data";
  int draws = 5;
  bool json = false;
  CLI::App app("ndtkit_bench_registration: the real scan pair against PCL's NDT");
  app.add_option("--data", data, "data folder holding scanpair_velodyne_pcd/");
  app.add_option("--draws", draws, "perturbed starts per setting")->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "JSON on stdout");
  CLI11_PARSE(app, argc, argv);
  const std::string dir = data + "/scanpair_velodyne_pcd";
  PointCloud tgt, src;
  Eigen::Matrix4d M;
  try {
    tgt = io::read_pcd(dir + "/251370668.pcd");
    src = io::read_pcd(dir + "/251371071.pcd");
    std::ifstream in(dir + "/relative.txt");
    for (int i = 0; i < 16; ++i) in >> M(i / 4, i % 4);
    if (!in) throw std::runtime_error(dir + "/relative.txt: cannot read 16 numbers");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  const Eigen::Isometry3d T_ref(M);
  // small_gicp's reference for the same pair (differs from fast_gicp's by 1.9 cm / 0.22 deg).
  Eigen::Matrix4d M2 = M;
  {
    std::ifstream in2(data + "/scanpair_velodyne_ply/T_target_source.txt");
    for (int i = 0; i < 16; ++i) in2 >> M2(i / 4, i % 4);
    if (!in2) M2 = M;
  }
  const Eigen::Isometry3d T_ref2(M2);
  const SourceConfig sc;
  const map::NdtMapConfig mc;  // 1 m target cells
  const PointCloud tgt_f = range_filtered(tgt, sc.min_range_m);
  const NdtTarget target = make_target(map::build_ndt_map(tgt_f, mc));
  const auto pts = prepare_p2d_source(src, sc);        // 0.1 m voxel filter
  const auto cells = prepare_d2d_source(src, sc, mc);  // 2 m source cells
  auto pcl_src = to_pcl(pts);
  auto pcl_tgt = to_pcl(registration::to_points(tgt_f));

  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<std::pair<std::string, Eigen::Isometry3d>> starts;
  for (int k = 0; k < draws; ++k) {
    const Eigen::Vector3d dt = Eigen::Vector3d(u(rng), u(rng), 0.2 * u(rng)).normalized() * 0.5;
    const Eigen::Vector3d dr = Eigen::Vector3d(0.1 * u(rng), 0.1 * u(rng), u(rng)).normalized();
    Eigen::Isometry3d a = Eigen::Isometry3d::Identity(), b;  // errors in the source frame
    a.translation() = dt;
    b = a;
    b.linear() = lie::so3_exp(dr * lie::rad(4.0));
    starts.push_back({"0.5m", T_ref * a});
    starts.push_back({"0.5m+4deg", T_ref * b});
  }
  std::vector<Row> rows;
  const auto row = [&](const std::string& m, const std::string& s, int th) -> Row& {
    for (Row& r : rows)
      if (r.method == m && r.start == s && r.threads == th) return r;
    rows.push_back({m, s, th, {}, {}, {}, {}, {}});
    return rows.back();
  };
  const auto record = [&](Row& r, const Eigen::Isometry3d& T, double ms) {
    const Eigen::Isometry3d E = T_ref.inverse() * T;
    r.ms.push_back(ms);
    r.t_err.push_back(E.translation().norm());
    r.r_err.push_back(lie::deg(lie::rotation_angle(E.linear())));
    const Eigen::Isometry3d E2 = T_ref2.inverse() * T;
    r.t_err2.push_back(E2.translation().norm());
    r.r_err2.push_back(lie::deg(lie::rotation_angle(E2.linear())));
  };
  for (const auto& [name, init] : starts) {
    for (int th : {1, 2}) {
      RegistrationSettings s;
      s.num_threads = th;
      const auto p = align_p2d(target, pts, init, s);
      record(row("ndtkit_p2d_k7_coarse8", name, th), p.T_target_source, p.time_ms);
      const auto d = align_d2d(target, cells, init, s);  // 27 leaves by default
      record(row("ndtkit_d2d_2m_k27", name, th), d.T_target_source, d.time_ms);
      RegistrationSettings single = s;
      single.coarse_stride = 1;
      const auto p1 = align_p2d(target, pts, init, single);
      record(row("ndtkit_p2d_k7_single_stage", name, th), p1.T_target_source, p1.time_ms);
      RegistrationSettings s7 = s;
      s7.d2d_neighbourhood = Neighbourhood::k7;
      const auto d7 = align_d2d(target, cells, init, s7);
      record(row("ndtkit_d2d_2m_k7", name, th), d7.T_target_source, d7.time_ms);
    }
    // PCL 1.13 NDT (single-threaded): its epsilon is compared with the squared step, so the
    // value 1e-4 here stops at a 1 cm step, the usual setting.
    pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ> ndt;
    ndt.setResolution(1.0);
    ndt.setStepSize(0.1);
    ndt.setTransformationEpsilon(1e-4);
    ndt.setMaximumIterations(35);
    ndt.setInputTarget(pcl_tgt);
    ndt.setInputSource(pcl_src);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    const auto t0 = std::chrono::steady_clock::now();
    ndt.align(aligned, init.matrix().cast<float>());
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    record(row("pcl_ndt_1m", name, 1),
           Eigen::Isometry3d(ndt.getFinalTransformation().cast<double>()), ms);
  }
  nlohmann::json out = nlohmann::json::array();
  FILE* table = json ? stderr : stdout;  // with --json, stdout holds only the JSON
  std::fprintf(table, "source %zu points / %zu cells, target %zu cells; %d draws per start\n",
               pts.size(), cells.size(), target.size(), draws);
  std::fprintf(table, "%-27s %-10s %3s %10s %11s %12s %12s %12s %12s\n", "method", "start", "thr",
               "median_ms", "max_err_cm", "max_err_deg", "ref2_err_cm", "ref2_err_deg",
               "pcl_ms/ours");
  for (const Row& r : rows) {
    const double pcl = median(row("pcl_ndt_1m", r.start, 1).ms);
    const double ratio = pcl / median(r.ms);
    std::fprintf(table, "%-27s %-10s %3d %10.2f %11.2f %12.3f %12.2f %12.3f %12.1f\n",
                 r.method.c_str(), r.start.c_str(), r.threads, median(r.ms), 100 * maxv(r.t_err),
                 maxv(r.r_err), 100 * maxv(r.t_err2), maxv(r.r_err2), ratio);
    out.push_back({{"method", r.method},
                   {"start", r.start},
                   {"threads", r.threads},
                   {"median_ms", median(r.ms)},
                   {"max_err_m", maxv(r.t_err)},
                   {"max_err_deg", maxv(r.r_err)},
                   {"median_err_m", median(r.t_err)},
                   {"ref2_max_err_m", maxv(r.t_err2)},
                   {"ref2_max_err_deg", maxv(r.r_err2)},
                   {"speedup_vs_pcl", ratio},
                   {"draws", r.ms.size()}});
  }
  if (json) std::cout << out.dump(2) << "\n";
  return 0;
}
