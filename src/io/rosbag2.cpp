// SPDX-License-Identifier: BSD-3-Clause
// rosbag2's sqlite3 storage, read with Debian's libsqlite3.
#include <fmt/format.h>
#include <sqlite3.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <map>
#include <mutex>

#include "ndtkit/core/error.hpp"
#include "ndtkit/io/bag.hpp"

namespace ndtkit::io {

namespace fs = std::filesystem;

namespace {

/// One database, opened read-only, its statements used under a lock.
class Database {
 public:
  explicit Database(const fs::path& path) : path_(path) {
    if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, nullptr) !=
        SQLITE_OK) {
      const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
      sqlite3_close(db_);
      throw FormatError(
          fmt::format("{}: cannot open as a rosbag2 database: {}", path.string(), why));
    }
  }
  ~Database() { sqlite3_close(db_); }
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  /// Runs `sql`, calling `row` for each result row.
  template <typename Row>
  void query(const std::string& sql, Row&& row, std::int64_t bind = -1) const {
    std::lock_guard lock(mutex_);
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &st, nullptr) != SQLITE_OK) fail(sql);
    if (bind >= 0) sqlite3_bind_int64(st, 1, bind);
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) row(st);
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE) fail(sql);
  }
  [[noreturn]] void fail(const std::string& sql) const {
    throw FormatError(
        fmt::format("{}: {} ({})", path_.string(), sqlite3_errmsg(db_), sql.substr(0, 40)));
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
  sqlite3* db_ = nullptr;
  mutable std::mutex mutex_;
};

std::string text(sqlite3_stmt* st, int col) {
  const unsigned char* t = sqlite3_column_text(st, col);
  return t ? reinterpret_cast<const char*>(t) : "";
}

/// The storage and files of a recording, in order.
struct BagFiles {
  std::string storage;  ///< sqlite3 or mcap
  std::vector<fs::path> files;
};

BagFiles bag_files(const fs::path& path) {
  if (!fs::is_directory(path)) return {path.extension() == ".mcap" ? "mcap" : "sqlite3", {path}};
  BagFiles b;
  const fs::path meta = path / "metadata.yaml";
  if (fs::exists(meta)) {
    try {
      const YAML::Node info = YAML::LoadFile(meta.string())["rosbag2_bagfile_information"];
      b.storage = info["storage_identifier"].as<std::string>("");
      for (const YAML::Node& f : info["relative_file_paths"])
        b.files.push_back(path / f.as<std::string>());
    } catch (const YAML::Exception& e) {
      throw FormatError(fmt::format("{}: {}", meta.string(), e.what()));
    }
    if (b.storage != "sqlite3" && b.storage != "mcap")
      throw FormatError(
          fmt::format("{}: storage '{}': ndtkit reads sqlite3 and mcap", meta.string(), b.storage));
  } else {
    for (const char* ext : {".db3", ".mcap"}) {
      for (const auto& e : fs::directory_iterator(path))
        if (e.path().extension() == ext) b.files.push_back(e.path());
      if (!b.files.empty()) {
        b.storage = ext == std::string(".db3") ? "sqlite3" : "mcap";
        break;
      }
    }
    std::sort(b.files.begin(), b.files.end());  // name_0, name_1, ...
  }
  if (b.files.empty()) throw FormatError(fmt::format("{}: no .db3 or .mcap files", path.string()));
  return b;
}

class Rosbag2 final : public BagReader {
 public:
  Rosbag2(const fs::path& path, const std::vector<fs::path>& files) : path_(path) {
    for (const fs::path& f : files) dbs_.push_back(std::make_unique<Database>(f));
    std::map<std::string, std::size_t> by_name;
    for (std::uint32_t k = 0; k < dbs_.size(); ++k) {
      dbs_[k]->query(
          "SELECT id, name, type, serialization_format FROM topics", [&](sqlite3_stmt* st) {
            const std::string name = text(st, 1);
            auto [it, fresh] = by_name.emplace(name, topics_.size());
            if (fresh)
              topics_.push_back({name, text(st, 2), RosEncoding::cdr, 0}), refs_.emplace_back();
            ids_[{k, sqlite3_column_int64(st, 0)}] = it->second;
          });
      dbs_[k]->query("SELECT id, topic_id, timestamp FROM messages ORDER BY timestamp, id",
                     [&](sqlite3_stmt* st) {
                       const auto t = ids_.find({k, sqlite3_column_int64(st, 1)});
                       if (t == ids_.end()) return;  // a message of no topic
                       refs_[t->second].push_back(
                           {sqlite3_column_int64(st, 2), k, sqlite3_column_int64(st, 0)});
                     });
    }
    for (std::size_t t = 0; t < topics_.size(); ++t) {
      sort_by_stamp(refs_[t]);
      topics_[t].messages = refs_[t].size();
    }
  }

  const std::vector<BagTopic>& topics() const override { return topics_; }
  std::vector<BagMessageRef> messages(std::size_t t) const override { return refs_.at(t); }
  std::vector<std::uint8_t> read(const BagMessageRef& m) const override {
    const Database& db = *dbs_.at(m.file);
    std::vector<std::uint8_t> out;
    bool found = false;
    db.query(
        "SELECT data FROM messages WHERE id = ?",
        [&](sqlite3_stmt* st) {
          const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st, 0));
          out.assign(p, p + sqlite3_column_bytes(st, 0));
          found = true;
        },
        m.id);
    if (!found) throw FormatError(fmt::format("{}: no message {}", db.path().string(), m.id));
    return out;
  }
  std::string name() const override { return path_.string(); }
  std::string kind() const override {
    return fmt::format("rosbag2 sqlite3, {} file(s)", dbs_.size());
  }

 private:
  fs::path path_;
  std::vector<std::unique_ptr<Database>> dbs_;
  std::vector<BagTopic> topics_;
  std::vector<std::vector<BagMessageRef>> refs_;
  std::map<std::pair<std::uint32_t, std::int64_t>, std::size_t> ids_;
};

}  // namespace

void sort_by_stamp(std::vector<BagMessageRef>& refs) {
  std::stable_sort(refs.begin(), refs.end(), [](const BagMessageRef& a, const BagMessageRef& b) {
    return a.stamp_ns < b.stamp_ns;
  });
}

std::unique_ptr<BagReader> open_rosbag2(const fs::path& path) {
  const BagFiles b = bag_files(path);
  if (b.storage == "mcap") return open_mcap(b.files, path.string());
  return std::make_unique<Rosbag2>(path, b.files);
}

}  // namespace ndtkit::io
