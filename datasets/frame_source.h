// Sources of synchronized frame sets: a recorded dataset, live cameras or video files through
// OpenCV VideoCapture, and the synthetic world. The acquisition node and the local station read
// from this interface, so the same binaries run on recorded, synthetic and real cameras.
//
// A source survives a bad frame: Next() skips a frame set that cannot be read (a missing or
// corrupt file, a camera that returns no image, an image of the wrong size), counts it in stats()
// and records the reason, and goes on. Only a source that cannot start at all throws.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "datasets/dataset_io.h"
#include "datasets/frame.h"

namespace tp {

struct FrameSourceStats {
  int64_t delivered = 0;   // frame sets returned by Next()
  int64_t skipped = 0;     // frame sets skipped as unreadable
  std::string last_error;  // why the last one was skipped
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The rig of the cameras this source delivers, in frame order.
  virtual const Rig& rig() const = 0;
  // Nominal frame rate (Hz); 0 if unknown.
  virtual double fps() const = 0;
  // Fills `out` with the next frame set; false at the end of the stream. Frame buffers in `out` are
  // reused where their size and type already fit.
  virtual bool Next(FrameSet* out) = 0;
  virtual FrameSourceStats stats() const = 0;
  // A short description for logs, e.g. "dataset /data/docking (40 frames, 7 cameras)".
  virtual std::string Describe() const = 0;
};

enum class Pacing {
  kAsFastAsPossible,  // return frames as fast as the caller asks
  kRealTime,          // sleep so frames come at their recorded timestamps
};

struct RecordedSourceOptions {
  Pacing pacing = Pacing::kAsFastAsPossible;
  double speed = 1.0;       // real-time speed factor (2 = twice as fast)
  int64_t start_frame = 0;  // first frame set to deliver
  int64_t end_frame = -1;   // one past the last; -1 = to the end
  bool loop = false;        // start again at start_frame after the last
  // Decode every frame set of [start_frame, end_frame) into memory when the source is made, so
  // that Next() delivers frames as a camera would (a copy, no decoding). A frame set that cannot
  // be read is skipped and counted each time its turn comes, as without preloading.
  bool preload = false;
  // Without preload: decode the next frame set on a worker thread while the caller works on the
  // last one (and while a real-time replay waits for its timestamp), off the critical path.
  bool decode_ahead = false;
  DatasetReadOptions read;  // what to load (images, depth, masks)
  void Check() const;       // throws tp::InputError naming the field
};

class RecordedFrameSource : public FrameSource {
 public:
  // Throws InputError if the dataset cannot be opened or the frame range is invalid.
  RecordedFrameSource(const std::string& root, RecordedSourceOptions options = {});
  ~RecordedFrameSource() override;
  RecordedFrameSource(const RecordedFrameSource&) = delete;
  RecordedFrameSource& operator=(const RecordedFrameSource&) = delete;
  const Rig& rig() const override { return reader_.rig(); }
  double fps() const override { return reader_.info().fps; }
  bool Next(FrameSet* out) override;
  FrameSourceStats stats() const override { return stats_; }
  std::string Describe() const override;
  const DatasetReader& reader() const { return reader_; }
  // Jumps so that the next frame set delivered is `frame`.
  void Seek(int64_t frame);
  // Bytes of decoded images held by preload (0 without it).
  size_t preloaded_bytes() const { return preloaded_bytes_; }
  // Frame sets decoded by preload (the unreadable ones not counted).
  int64_t preloaded_frames() const { return preloaded_frames_; }

 private:
  // Reads frame set `index` into out: from memory (preload), from the worker (decode_ahead) or
  // from the files. Throws InputError for an unreadable one.
  void Fetch(int64_t index, FrameSet* out);
  int64_t IndexAfter(int64_t index) const;  // the frame set Next() delivers after index
  void AheadLoop();
  void RequestAhead(int64_t index);
  DatasetReader reader_;
  RecordedSourceOptions options_;
  int64_t next_ = 0;
  int64_t end_ = 0;
  FrameSourceStats stats_;
  std::chrono::steady_clock::time_point pace_origin_;
  double pace_first_stamp_ = 0;
  bool pace_started_ = false;
  // preload: frame sets by index - start_frame; an empty error = readable.
  std::vector<FrameSet> preloaded_;
  std::vector<std::string> preload_error_;
  size_t preloaded_bytes_ = 0;
  int64_t preloaded_frames_ = 0;
  // decode_ahead: one frame set decoded by a worker thread.
  struct Ahead;
  std::unique_ptr<Ahead> ahead_;
};

// Live cameras or video files, one per rig camera, in rig order. Each spec is a device index
// ("0", "/dev/video0") or a file/URL that cv::VideoCapture opens. Frames are grabbed from all
// devices first and then retrieved, so they are as close in time as the hardware allows.
struct VideoSourceOptions {
  std::vector<std::string> specs;  // one per rig camera
  int max_consecutive_failures =
      30;              // give up (end of stream) after this many failed grabs in a row
  void Check() const;  // throws tp::InputError naming the field
};

class VideoCaptureFrameSource : public FrameSource {
 public:
  // Throws InputError naming the spec and camera when a device or file cannot be opened, or when
  // the number of specs differs from the rig's cameras.
  VideoCaptureFrameSource(Rig rig, VideoSourceOptions options);
  const Rig& rig() const override { return rig_; }
  double fps() const override { return fps_; }
  bool Next(FrameSet* out) override;
  FrameSourceStats stats() const override { return stats_; }
  std::string Describe() const override;

 private:
  Rig rig_;
  VideoSourceOptions options_;
  struct Device;
  std::vector<std::shared_ptr<Device>> devices_;
  double fps_ = 0;
  int64_t next_index_ = 0;
  FrameSourceStats stats_;
  std::chrono::steady_clock::time_point origin_;
};

class Scene;
class Renderer;
struct RenderOptions;

// Renders the synthetic world frame by frame, with ground truth (depth, masks) when asked.
struct SyntheticSourceOptions {
  bool depth = true;
  bool masks = true;
  int64_t num_frames = -1;  // -1 = the scene's
  int threads = 0;          // rendering threads, 0 = all cores
  Pacing pacing = Pacing::kAsFastAsPossible;
  void Check() const;  // throws tp::InputError naming the field
};

class SyntheticFrameSource : public FrameSource {
 public:
  // Takes a scene (see datasets/synthetic/scene.h); throws InputError if it is invalid.
  SyntheticFrameSource(std::shared_ptr<const Scene> scene, SyntheticSourceOptions options = {});
  ~SyntheticFrameSource() override;
  const Rig& rig() const override { return rig_; }
  double fps() const override;
  bool Next(FrameSet* out) override;
  FrameSourceStats stats() const override { return stats_; }
  std::string Describe() const override;
  const Scene& scene() const { return *scene_; }
  int64_t num_frames() const { return num_frames_; }
  // Rays traced so far (for benchmarks).
  int64_t rays() const { return rays_; }

 private:
  std::shared_ptr<const Scene> scene_;
  std::unique_ptr<Renderer> renderer_;
  SyntheticSourceOptions options_;
  Rig rig_;
  int64_t next_ = 0;
  int64_t num_frames_ = 0;
  int64_t rays_ = 0;
  FrameSourceStats stats_;
  std::chrono::steady_clock::time_point origin_;
};

}  // namespace tp
