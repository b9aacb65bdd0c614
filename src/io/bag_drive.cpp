// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/io/bag_drive.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <deque>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/lidar_capture.hpp"
#include "ouster_frames.hpp"
#include "velodyne_sweeps.hpp"

namespace ndtkit::io {

namespace {

std::string topic_list(const BagReader& bag) {
  std::string s;
  for (const BagTopic& t : bag.topics())
    s += fmt::format("{}{} ({})", s.empty() ? "" : ", ", t.name, t.type);
  return s.empty() ? "none" : s;
}

/// The topic named `name`, else the one topic whose type is one of `types` (none: std::nullopt;
/// several: FormatError asking for `option`).
std::optional<std::size_t> pick_topic(const BagReader& bag, const std::string& name,
                                      std::initializer_list<RosType> types, const char* option) {
  const auto& ts = bag.topics();
  if (!name.empty()) {
    for (std::size_t t = 0; t < ts.size(); ++t)
      if (ts[t].name == name) return t;
    throw FormatError(
        fmt::format("{}: no topic {}; it holds {}", bag.name(), name, topic_list(bag)));
  }
  std::vector<std::size_t> hits;
  for (std::size_t t = 0; t < ts.size(); ++t) {
    const RosType type = ros_type(ts[t].type);
    // The Ouster drivers record the IMU's packets with the same message type.
    if (type == RosType::ouster_packet && ts[t].name.find("imu") != std::string::npos) continue;
    if (std::find(types.begin(), types.end(), type) != types.end() && ts[t].messages)
      hits.push_back(t);
  }
  if (hits.size() > 1) {
    std::string names;
    for (std::size_t t : hits) names += fmt::format("{}{}", names.empty() ? "" : ", ", ts[t].name);
    throw FormatError(fmt::format("{}: several topics could be meant ({}): choose one with {}",
                                  bag.name(), names, option));
  }
  if (hits.empty()) return std::nullopt;
  return hits[0];
}

std::string what(const BagReader& bag, const BagTopic& t, std::size_t i) {
  return fmt::format("{}: topic {} message {}", bag.name(), t.name, i);
}

}  // namespace

BagDrive::BagDrive(std::unique_ptr<BagReader> bag, BagDriveConfig config)
    : bag_(std::move(bag)), config_(std::move(config)) {
  const std::optional<std::size_t> lidar = pick_topic(
      *bag_, config_.lidar_topic,
      {RosType::point_cloud2, RosType::velodyne_scan, RosType::ouster_packet}, "--lidar-topic");
  if (!lidar)
    throw FormatError(
        fmt::format("{}: no lidar topic (sensor_msgs/PointCloud2, velodyne_msgs/VelodyneScan or "
                    "Ouster packets); it holds {}",
                    bag_->name(), topic_list(*bag_)));
  lidar_ = *lidar;
  const BagTopic& t = bag_->topics()[lidar_];
  const RosType type = ros_type(t.type);
  if ((type != RosType::point_cloud2 && type != RosType::velodyne_scan &&
       type != RosType::ouster_packet) ||
      !t.decodable)
    throw FormatError(fmt::format("{}: topic {} is {}, which holds no scans ndtkit decodes",
                                  bag_->name(), t.name, t.type));
  lidar_msgs_ = bag_->messages(lidar_);
  if (type == RosType::velodyne_scan) {
    lidar_kind_ = Lidar::velodyne;
    index_packets();
    has_point_times_ = true;
  } else if (type == RosType::ouster_packet) {
    lidar_kind_ = Lidar::ouster;
    index_ouster();
    has_point_times_ = true;
  } else {
    cloud_stamps_.resize(lidar_msgs_.size());
    if (!lidar_msgs_.empty()) {
      const PointCloud first = scan(0);
      has_point_times_ = first.has_time(), has_labels_ = first.has_labels();
    }
  }
  if (const auto g = pick_topic(*bag_, config_.gnss_topic, {RosType::nav_sat_fix}, "--gnss-topic"))
    read_gnss(bag_->topics()[*g].name);
  lidar_frame_ = read_lidar_frame();
  read_tf_static();
  if (const auto m = pick_topic(*bag_, config_.imu_topic, {RosType::imu}, "--imu-topic"))
    read_imu(bag_->topics()[*m].name);
}

void BagDrive::read_tf_static() {
  for (std::size_t t = 0; t < bag_->topics().size(); ++t) {
    const BagTopic& topic = bag_->topics()[t];
    if (topic.name != "/tf_static" || ros_type(topic.type) != RosType::tf_message) continue;
    const auto refs = bag_->messages(t);
    for (std::size_t i = 0; i < refs.size(); ++i)
      for (const FrameTransform& f :
           decode_tf_message(bag_->read(refs[i]), topic.encoding, what(*bag_, topic, i)))
        tf_.add(f);
  }
}

std::string BagDrive::read_lidar_frame() const {
  if (lidar_msgs_.empty() || lidar_kind_ == Lidar::ouster) return "";
  const BagTopic& t = bag_->topics()[lidar_];
  const auto bytes = bag_->read(lidar_msgs_.front());
  return lidar_kind_ == Lidar::velodyne
             ? decode_velodyne_scan(bytes, t.encoding, what(*bag_, t, 0)).header.frame_id
             : decode_point_cloud2(bytes, t.encoding, what(*bag_, t, 0)).header.frame_id;
}

void BagDrive::index_packets() {
  const BagTopic& t = bag_->topics()[lidar_];
  detail::SweepIndexer indexer(config_.velodyne.scan_phase_deg);
  detail::DeviceClock clock;
  std::size_t accepted = 0;
  for (std::size_t m = 0; m < lidar_msgs_.size(); ++m) {
    accepted_before_.push_back(accepted);
    const RosPackets p =
        decode_velodyne_scan(bag_->read(lidar_msgs_[m]), t.encoding, what(*bag_, t, m));
    ++packets_summary_.records;
    for (std::size_t k = 0; k < p.payloads.size(); ++k) {
      const auto h = parse_velodyne_header(p.payloads[k]);
      const std::optional<double> us = h ? clock.unwrap(h->timestamp_us) : std::nullopt;
      if (!us) {
        if (packets_summary_.malformed_packets++ == 0)
          packets_summary_.first_malformed = fmt::format("message {} packet {}", m, k);
        continue;
      }
      ++packets_summary_.data_packets;
      indexer.add(static_cast<std::int64_t>(m), *h, *us, 1e-9 * double(p.stamp_ns[k]));
      ++accepted;
    }
  }
  sweeps_ = indexer.finish(config_.velodyne, fmt::format("{}: topic {}", bag_->name(), t.name),
                           packets_summary_, calibration_);
}

namespace {

/// An Ouster driver's packet: ouster-ros sends one byte more than the packet.
std::span<const std::uint8_t> ouster_payload(const std::vector<std::uint8_t>& buf,
                                             const OusterMetadata& m) {
  const std::span<const std::uint8_t> s(buf);
  return s.size() == m.packet_bytes() + 1 ? s.first(m.packet_bytes()) : s;
}

}  // namespace

void BagDrive::index_ouster() {
  const BagTopic& t = bag_->topics()[lidar_];
  if (!config_.ouster.metadata.empty()) {
    ouster_ = read_ouster_metadata(config_.ouster.metadata);
    ouster_metadata_ = config_.ouster.metadata.string();
  } else {
    std::optional<std::size_t> meta;
    for (std::size_t k = 0; k < bag_->topics().size(); ++k)
      if (ros_type(bag_->topics()[k].type) == RosType::string &&
          bag_->topics()[k].name.ends_with("metadata") && bag_->topics()[k].messages)
        meta = k;
    if (!meta)
      throw FormatError(fmt::format(
          "{}: Ouster packets on {} without a metadata topic (give the sensor's metadata JSON "
          "with --lidar-calibration)",
          bag_->name(), t.name));
    const BagTopic& mt = bag_->topics()[*meta];
    const std::string what_meta = what(*bag_, mt, 0);
    ouster_ = parse_ouster_metadata(
        decode_string(bag_->read(bag_->messages(*meta).front()), mt.encoding, what_meta),
        what_meta);
    ouster_metadata_ = fmt::format("topic {}", mt.name);
  }
  rays_ = ouster_rays(ouster_);
  detail::OusterFrameIndexer indexer(ouster_);
  for (std::size_t m = 0; m < lidar_msgs_.size(); ++m) {
    const std::vector<std::uint8_t> buf =
        decode_packet_msg(bag_->read(lidar_msgs_[m]), t.encoding, what(*bag_, t, m));
    ++ouster_summary_.records;
    if (indexer.add(std::int64_t(m), ouster_payload(buf, ouster_),
                    1e-9 * double(lidar_msgs_[m].stamp_ns))) {
      ++ouster_summary_.lidar_packets;
    } else if (ouster_summary_.malformed_packets++ == 0) {
      ouster_summary_.first_malformed =
          fmt::format("message {}: {} B, not the {} B of a {} packet", m, buf.size(),
                      ouster_.packet_bytes(), to_string(ouster_.profile));
    }
  }
  frames_ = indexer.finish(config_.ouster.min_frame_share, ouster_summary_);
}

OusterFrame BagDrive::ouster_frame(std::size_t i) const {
  if (lidar_kind_ != Lidar::ouster)
    throw InvalidArgument(fmt::format("{}: the lidar topic holds no Ouster packets", name()));
  const OusterFrameRef& ref = frames_.at(i);
  const BagTopic& t = bag_->topics()[lidar_];
  detail::OusterFrameBuilder builder(ouster_, ref);
  for (std::size_t m = static_cast<std::size_t>(ref.position);
       m < lidar_msgs_.size() && !builder.complete(); ++m)
    builder.add(ouster_payload(
        decode_packet_msg(bag_->read(lidar_msgs_[m]), t.encoding, what(*bag_, t, m)), ouster_));
  if (!builder.complete())
    throw FormatError(fmt::format("{}: topic {}: frame {} ends early", bag_->name(), t.name, i));
  return std::move(builder.frame());
}

PointCloud BagDrive::sweep(std::size_t i) const {
  const VelodyneSweep& s = sweeps_.at(i);
  const BagTopic& t = bag_->topics()[lidar_];
  std::deque<RosPackets> held;  // the messages the sweep spans (a deque: spans into it stay valid)
  std::vector<detail::SweepPacket> list;
  detail::DeviceClock clock;
  std::size_t ordinal = accepted_before_.at(static_cast<std::size_t>(s.position));
  for (std::size_t m = static_cast<std::size_t>(s.position);
       m < lidar_msgs_.size() && list.size() < s.packets; ++m) {
    held.push_back(decode_velodyne_scan(bag_->read(lidar_msgs_[m]), t.encoding, what(*bag_, t, m)));
    for (const auto& payload : held.back().payloads) {
      const auto h = parse_velodyne_header(payload);
      const std::optional<double> us = h ? clock.unwrap(h->timestamp_us) : std::nullopt;
      if (!us) continue;
      if (ordinal++ >= s.first_packet && list.size() < s.packets) list.push_back({payload, *us});
    }
  }
  if (list.size() < s.packets)
    throw FormatError(fmt::format("{}: topic {}: sweep {} ends early", bag_->name(), t.name, i));
  return detail::decode_sweep(list, s, calibration_, packets_summary_.return_mode);
}

std::size_t BagDrive::size() const {
  switch (lidar_kind_) {
    case Lidar::velodyne:
      return sweeps_.size();
    case Lidar::ouster:
      return frames_.size();
    default:
      return lidar_msgs_.size();
  }
}

PointCloud BagDrive::scan(std::size_t i, ReadReport* report) const {
  if (lidar_kind_ != Lidar::clouds) {
    PointCloud c = lidar_kind_ == Lidar::velodyne
                       ? sweep(i)
                       : ouster_cloud(ouster_frame(i), rays_, config_.ouster.cloud);
    if (report) *report = ReadReport{c.size(), 0, 0};
    return c;
  }
  const BagTopic& t = bag_->topics()[lidar_];
  RosCloud rc = decode_point_cloud2(bag_->read(lidar_msgs_.at(i)), t.encoding, what(*bag_, t, i));
  {
    std::lock_guard lock(stamps_mutex_);
    cloud_stamps_[i] = 1e-9 * double(rc.stamp_ns);
  }
  if (report)
    *report = ReadReport{rc.cloud.size() + rc.dropped_non_finite, rc.dropped_non_finite, 0};
  return std::move(rc.cloud);
}

std::optional<double> BagDrive::recorded_stamp(std::size_t i) const {
  if (lidar_kind_ == Lidar::velodyne) return sweeps_.at(i).stamp_s;
  if (lidar_kind_ == Lidar::ouster) return frames_.at(i).stamp_s;
  {
    std::lock_guard lock(stamps_mutex_);
    if (cloud_stamps_.at(i)) return cloud_stamps_[i];
  }
  (void)scan(i);
  std::lock_guard lock(stamps_mutex_);
  return cloud_stamps_[i];
}

double BagDrive::sweep_period_s() const {
  if (lidar_kind_ == Lidar::velodyne) return packets_summary_.sweep_period_s;
  if (lidar_kind_ == Lidar::ouster) return ouster_summary_.frame_period_s;
  if (lidar_msgs_.size() < 2) return 0.1;
  return 1e-9 * double(lidar_msgs_.back().stamp_ns - lidar_msgs_.front().stamp_ns) /
         double(lidar_msgs_.size() - 1);
}

const Eigen::Isometry3d& BagDrive::T_lidar0_lidar(std::size_t) const {
  throw InvalidArgument(
      fmt::format("{}: a recording holds no reference poses (give --poses)", name()));
}

void BagDrive::read_gnss(const std::string& topic) {
  gnss_topic_ = topic;
  std::optional<LocalEnu> enu;
  if (config_.geodetic_origin) enu.emplace(*config_.geodetic_origin), origin_ = enu->origin();
  for (std::size_t t = 0; t < bag_->topics().size(); ++t) {
    if (bag_->topics()[t].name != topic) continue;
    const auto refs = bag_->messages(t);
    for (std::size_t i = 0; i < refs.size(); ++i) {
      const RosNavSatFix f = decode_nav_sat_fix(bag_->read(refs[i]), bag_->topics()[t].encoding,
                                                what(*bag_, bag_->topics()[t], i));
      if (f.status < 0 || !std::isfinite(f.latitude_deg) || !std::isfinite(f.longitude_deg) ||
          !std::isfinite(f.altitude_m) || std::abs(f.latitude_deg) > 90 ||
          std::abs(f.longitude_deg) > 180)
        continue;  // no fix
      const Geodetic fix{f.latitude_deg, f.longitude_deg, f.altitude_m};
      if (!enu) enu.emplace(fix), origin_ = fix;
      GnssFix g;
      g.t = 1e-9 * double(f.header.stamp_ns);
      g.position = enu->to_enu(fix);
      const double var = std::max(f.variance_east, f.variance_north);
      g.sigma_m = var > 0 && std::isfinite(var) ? std::sqrt(var) : 1.0;
      if (gnss_.empty() || g.t > gnss_.back().t) gnss_.push_back(g);
    }
  }
}

void BagDrive::read_imu(const std::string& topic) {
  imu_topic_ = topic;
  for (std::size_t t = 0; t < bag_->topics().size(); ++t) {
    if (bag_->topics()[t].name != topic) continue;
    const auto refs = bag_->messages(t);
    for (std::size_t i = 0; i < refs.size(); ++i) {
      const RosImu m = decode_imu(bag_->read(refs[i]), bag_->topics()[t].encoding,
                                  what(*bag_, bag_->topics()[t], i));
      ImuSample s;
      s.t = 1e-9 * double(m.header.stamp_ns);
      s.gyro = Eigen::Vector3d(m.gyro[0], m.gyro[1], m.gyro[2]);
      s.accel = Eigen::Vector3d(m.accel[0], m.accel[1], m.accel[2]);
      if (i == 0) {
        imu_frame_ = m.header.frame_id;
        if (!lidar_frame_.empty() && !imu_frame_.empty() && lidar_frame_ != imu_frame_)
          T_lidar_imu_ = tf_.transform(lidar_frame_, imu_frame_);
      }
      // Rotated into the lidar frame (the lever arm's centripetal terms are left out).
      if (T_lidar_imu_)
        s.gyro = T_lidar_imu_->linear() * s.gyro, s.accel = T_lidar_imu_->linear() * s.accel;
      if (s.gyro.allFinite() && s.accel.allFinite() && (imu_.empty() || s.t > imu_.back().t))
        imu_.push_back(s);
    }
  }
}

std::vector<GnssFix> BagDrive::gnss(GnssKind kind, Need need) const {
  if (kind == GnssKind::online && !gnss_.empty()) return gnss_;
  if (need == Need::required)
    throw IoError(fmt::format("{}: no {} GNSS fixes (NavSatFix topics: {})", name(),
                              to_string(kind), gnss_topic_.empty() ? "none" : gnss_topic_));
  return {};
}

std::vector<ImuSample> BagDrive::imu(Need need) const {
  if (imu_.empty() && need == Need::required)
    throw IoError(fmt::format("{}: no Imu topic", name()));
  return imu_;
}

std::string BagDrive::scan_name(std::size_t i) const {
  return fmt::format("{} topic {} scan {}", name(), bag_->topics()[lidar_].name, i);
}

DriveSummary BagDrive::summary() const {
  DriveSummary d{bag_->kind(), "", {}, {}, bag_->warnings()};
  d.facts = {{"lidar_topic", bag_->topics()[lidar_].name},
             {"lidar_type", bag_->topics()[lidar_].type},
             {"gnss_topic", gnss_topic_},
             {"imu_topic", imu_topic_}};
  for (const BagTopic& t : bag_->topics())
    d.facts.push_back({"topic " + t.name, fmt::format("{} ({} messages)", t.type, t.messages)});
  const std::string& lidar = lidar_frame_;
  if (!lidar.empty()) d.facts.push_back({"lidar_frame", lidar});
  if (!tf_.empty() && !lidar.empty()) {
    const auto [root, T] = tf_.root_of(lidar);
    const Eigen::Vector3d p = T.translation(), rpy = T.linear().eulerAngles(2, 1, 0).reverse();
    d.facts.push_back(
        {fmt::format("T_{}_{}", root, lidar),
         fmt::format("{:.4f} {:.4f} {:.4f} m, rpy {:.3f} {:.3f} {:.3f} deg", p.x(), p.y(), p.z(),
                     rpy[0] * 180 / M_PI, rpy[1] * 180 / M_PI, rpy[2] * 180 / M_PI)});
  }
  if (!imu_frame_.empty()) {
    d.facts.push_back({"imu_frame", imu_frame_});
    if (imu_frame_ != lidar && !lidar.empty() && !T_lidar_imu_)
      d.warnings.push_back(fmt::format(
          "{}: no /tf_static transform from the IMU's frame {} to the lidar's {}: the IMU is "
          "taken to be mounted as the lidar",
          name(), imu_frame_, lidar));
  }
  if (origin_) {
    d.figures.push_back({"origin_latitude_deg", origin_->latitude_deg});
    d.figures.push_back({"origin_longitude_deg", origin_->longitude_deg});
    d.figures.push_back({"origin_altitude_m", origin_->altitude_m});
  }
  if (lidar_kind_ == Lidar::ouster) {
    d.sensor = ouster_.product_line;
    d.facts.push_back({"profile", to_string(ouster_.profile)});
    d.facts.push_back({"metadata", ouster_metadata_});
    d.figures.push_back({"lidar_packets", double(ouster_summary_.lidar_packets)});
    d.figures.push_back({"malformed_packets", double(ouster_summary_.malformed_packets)});
    d.figures.push_back({"partial_frames", double(ouster_summary_.partial_frames)});
    for (std::string& w : packet_stream_warnings(name(), "", ouster_summary_.malformed_packets,
                                                 ouster_summary_.first_malformed))
      d.warnings.push_back(std::move(w));
  }
  if (lidar_kind_ == Lidar::velodyne) {
    d.sensor = to_string(packets_summary_.model);
    d.facts.push_back({"return_mode", to_string(packets_summary_.return_mode)});
    d.figures.push_back({"data_packets", double(packets_summary_.data_packets)});
    d.figures.push_back({"malformed_packets", double(packets_summary_.malformed_packets)});
    d.figures.push_back({"partial_sweeps", double(packets_summary_.partial_sweeps)});
    for (std::string& w : packet_stream_warnings(name(), "", packets_summary_.malformed_packets,
                                                 packets_summary_.first_malformed))
      d.warnings.push_back(std::move(w));
  }
  return d;
}

}  // namespace ndtkit::io
