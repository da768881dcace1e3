// What the remote site emits: textured world-frame points of the regions that changed against the
// static background, and the background itself (computed once, kept for late joiners).
//
// This header is the contract between the acquisition node (acquisition/), the transport
// (transport/, which encodes regions for Cyclone DDS) and the local station. It depends on Eigen
// and the standard library only.
#pragma once

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

namespace tp {
class Rig;
}

namespace tp::acq {

// The wall clock every capture stamp is read from: CLOCK_REALTIME in nanoseconds since the Unix
// epoch, the clock Cyclone DDS's dds_time() and its sample source timestamps use, so a stamp and a
// DDS write time compare directly on one host; across hosts only as far as their clocks are
// synchronised (NTP, PTP). It can step (an NTP correction); never use it for durations inside a
// process (std::chrono::steady_clock is for that).
int64_t WallClockNs();

using Rgb8 = std::array<uint8_t, 3>;  // red, green, blue

// One connected changed region seen by one triple at one frame.
// (*) capture_wall_ns: acquisition nodes stamp a frame set when it enters the node
// (acquisition_node.h says where exactly); the station measures the region's age from it
// (transport/region_subscriber.h RegionInfo).
struct PointRegion {
  std::string source;              // the producing node/triple, e.g. "t0"
  uint32_t region_id = 0;          // unique within (source); stable while the region persists
  int64_t frame_index = -1;        // the frame set it was computed from
  double timestamp_s = 0;          // capture time of that frame set (s; dataset / source clock)
  int64_t capture_wall_ns = 0;     // the same capture on WallClockNs() (ns); 0 = unknown (*)
  std::string frame_id = "world";  // the frame its points are in (ARCHITECTURE.md: world, metres)
  Eigen::Vector3f box_min = Eigen::Vector3f::Zero();  // axis-aligned bounds of `points`
  Eigen::Vector3f box_max = Eigen::Vector3f::Zero();
  std::vector<Eigen::Vector3f> points;  // metres, in frame_id
  std::vector<Rgb8> colors;             // one per point

  int num_points() const { return static_cast<int>(points.size()); }
  // Sets box_min/box_max from the points (zero box when empty).
  void UpdateBox();
};

// All that one triple emits for one frame set: the regions that are (still) changed, and the ids of
// regions that were present in the previous frame set and are gone now.
struct RegionFrame {
  std::string source;
  int64_t frame_index = -1;
  double timestamp_s = 0;
  std::vector<PointRegion> regions;
  std::vector<uint32_t> removed;
  int64_t capture_wall_ns = 0;  // as PointRegion::capture_wall_ns; the removal notices carry it
};

// Node health, published periodically by an acquisition node.
struct NodeStatus {
  std::string source;
  double frames_per_s = 0;  // frame sets processed per second (recent window)
  int64_t frames_processed = 0;
  int64_t frames_skipped = 0;  // unreadable frame sets (source side)
  int64_t frames_dropped = 0;  // frame sets dropped because processing fell behind
  int64_t regions_emitted = 0;
  int64_t sink_drops = 0;      // region frames the sink dropped (slow consumer)
  double mean_latency_ms = 0;  // capture to emit
  bool healthy = true;
  std::string message;  // last problem, empty when healthy
};

// Where an acquisition node sends its output. The transport implements it with DDS publishers;
// PlyRegionSink writes files. Calls come from the node's threads (one per triple), so an
// implementation must be thread-safe and must not block for long: it drops instead, and counts.
class RegionSink {
 public:
  virtual ~RegionSink() = default;
  // Once at start (and again if the calibration changes).
  virtual void PublishRig(const Rig& rig) { (void)rig; }
  // The static background points of one triple, computed once.
  virtual void PublishBackground(const PointRegion& background) = 0;
  // Every processed frame set of one triple.
  virtual void PublishRegions(const RegionFrame& frame) = 0;
  virtual void PublishStatus(const NodeStatus& status) { (void)status; }
  // Region frames dropped inside the sink so far.
  virtual int64_t drops() const { return 0; }
};

// Binary little-endian PLY with float x y z and uchar red green blue; atomic (temp file + rename).
// Throws InputError naming the file on failure.
void WritePly(const std::string& path, const std::vector<Eigen::Vector3f>& points,
              const std::vector<Rgb8>& colors);
void WritePly(const std::string& path, const PointRegion& region);
// Reads what WritePly writes, and ASCII or binary PLY with float/double x y z and optional uchar
// colour. Throws InputError naming the file and the header line or vertex at fault.
void ReadPly(const std::string& path, std::vector<Eigen::Vector3f>* points,
             std::vector<Rgb8>* colors);
// The same from the file's bytes in memory; `name` stands for the path in messages.
void ParsePly(const std::string& data, const std::string& name,
              std::vector<Eigen::Vector3f>* points, std::vector<Rgb8>* colors);

// Writes <dir>/background_<source>.ply once and <dir>/<source>_f<frame>_r<id>.ply per region
// (optionally only every n-th frame); thread-safe.
class PlyRegionSink : public RegionSink {
 public:
  explicit PlyRegionSink(std::string dir, int every_nth_frame = 1);
  void PublishBackground(const PointRegion& background) override;
  void PublishRegions(const RegionFrame& frame) override;
  int64_t files_written() const;

 private:
  std::string dir_;
  int every_nth_;
  std::atomic<int64_t> files_written_{0};
};

}  // namespace tp::acq
