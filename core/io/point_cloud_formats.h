// Internal to core/io: the PCD, PLY and LAS parsers. Each reads bytes in memory, checks the
// header's declared point count against the bytes present and the cap before allocating
// anything for the points, and streams the points to a sink in batches.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/io/point_cloud.h"

namespace digmap::io::internal {

// What a file's header says, before its points.
struct CloudInfo {
  std::string crs;           // the CRS the file names ("" = none)
  std::uint64_t points = 0;  // declared point count
};

class PointSink {
 public:
  virtual ~PointSink() = default;
  // Once, before any point. A non-OK status stops the parser and is returned.
  [[nodiscard]] virtual absl::Status Begin(const CloudInfo& info) = 0;
  // Points in file coordinates; the sink may change them in place.
  [[nodiscard]] virtual absl::Status Add(std::span<Point3d> batch) = 0;
};

// Collects points into a bounded batch and hands them to the sink.
class PointBatcher {
 public:
  static constexpr std::size_t kBatch = 4096;
  explicit PointBatcher(PointSink& sink) : sink_(sink) { batch_.reserve(kBatch); }
  [[nodiscard]] absl::Status Push(double x, double y, double z) {
    batch_.push_back({x, y, z});
    return batch_.size() == kBatch ? Flush() : absl::OkStatus();
  }
  [[nodiscard]] absl::Status Flush() {
    if (batch_.empty()) return absl::OkStatus();
    absl::Status st = sink_.Add(batch_);
    batch_.clear();
    return st;
  }

 private:
  PointSink& sink_;
  std::vector<Point3d> batch_;
};

// Errors are INVALID_ARGUMENT naming `label` (malformed, truncated, no x/y/z, no points),
// UNIMPLEMENTED (LAZ, unsupported LAS versions) and RESOURCE_EXHAUSTED (more than
// `max_points` declared), or the sink's.
[[nodiscard]] absl::Status ReadPcd(std::span<const std::uint8_t> bytes, const std::string& label,
                                   std::int64_t max_points, PointSink& sink);
[[nodiscard]] absl::Status ReadPly(std::span<const std::uint8_t> bytes, const std::string& label,
                                   std::int64_t max_points, PointSink& sink);
[[nodiscard]] absl::Status ReadLas(std::span<const std::uint8_t> bytes, const std::string& label,
                                   std::int64_t max_points, PointSink& sink);

// The message for LAZ files (no LASzip decompressor in Debian 12).
extern const char kLazMessage[];

// Scalar sample types shared by PCD and PLY.
enum class Sample { kI8, kU8, kI16, kU16, kI32, kU32, kI64, kU64, kF32, kF64 };
[[nodiscard]] int SampleSize(Sample s);
// The value at `p` (little-endian unless `big_endian`).
[[nodiscard]] double ReadSample(const std::uint8_t* p, Sample s, bool big_endian = false);
// Parses one number of an ASCII record; false when `text` is not one.
[[nodiscard]] bool ParseNumber(std::string_view text, double* out);

// Header lines of a text header ending with a line starting with `last` (e.g. "DATA",
// "end_header"): the lines (without line ends) and the offset of the first data byte.
// INVALID_ARGUMENT when there is no such line within `max_header` bytes.
struct TextHeader {
  std::vector<std::string> lines;
  std::size_t data_offset = 0;
};
[[nodiscard]] absl::StatusOr<TextHeader> SplitHeader(std::span<const std::uint8_t> bytes,
                                                     std::string_view last,
                                                     const std::string& label,
                                                     std::size_t max_header = 1 << 16);
// Whitespace-separated tokens of a line.
[[nodiscard]] std::vector<std::string_view> Tokens(std::string_view line);

}  // namespace digmap::io::internal
