#include "datasets/frame_source.h"

#include <cmath>
#include <condition_variable>
#include <mutex>
#include <opencv2/videoio.hpp>
#include <thread>

#include "core/check.h"
#include "datasets/synthetic/renderer.h"
#include "datasets/synthetic/scene.h"

namespace tp {
namespace {

void SleepUntil(std::chrono::steady_clock::time_point when) {
  if (when > std::chrono::steady_clock::now()) std::this_thread::sleep_until(when);
}

std::chrono::steady_clock::duration Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(s));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Recorded dataset

void RecordedSourceOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(speed) && speed > 0,
                  "RecordedSourceOptions.speed = " << speed << ": replay speed must be > 0");
  TP_THROW_UNLESS(start_frame >= 0,
                  "RecordedSourceOptions.start_frame = " << start_frame << ": must be >= 0");
  TP_THROW_UNLESS(end_frame < 0 || end_frame > start_frame,
                  "RecordedSourceOptions.end_frame = " << end_frame << ": must be > start_frame = "
                                                       << start_frame << " (or -1 = to the end)");
  read.Check();
}

struct RecordedFrameSource::Ahead {
  std::mutex mutex;
  std::condition_variable cv;
  std::thread worker;
  bool stop = false;
  int64_t requested = -1;  // the index asked for (-1: none)
  bool done = false;       // requested has been decoded (or failed)
  FrameSet frames;
  std::string error;  // non-empty: the requested frame set could not be read
};

RecordedFrameSource::RecordedFrameSource(const std::string& root, RecordedSourceOptions options)
    : reader_(root), options_(options) {
  options_.Check();
  const int64_t n = reader_.num_frames();
  end_ = options_.end_frame < 0 ? n : options_.end_frame;
  TP_THROW_UNLESS(options_.start_frame >= 0 && options_.start_frame < n &&
                      end_ > options_.start_frame && end_ <= n,
                  root << ": frame range [" << options_.start_frame << ", " << end_
                       << ") is outside the dataset's " << n << " frames");
  next_ = options_.start_frame;
  if (options_.preload) {
    const int64_t count = end_ - options_.start_frame;
    preloaded_.resize(static_cast<size_t>(count));
    preload_error_.resize(static_cast<size_t>(count));
    for (int64_t i = 0; i < count; ++i) {
      try {
        reader_.Read(options_.start_frame + i, options_.read, &preloaded_[i]);
        ++preloaded_frames_;
        for (const Frame& f : preloaded_[i].frames)
          preloaded_bytes_ += f.image.total() * f.image.elemSize() +
                              f.depth.total() * f.depth.elemSize() +
                              f.mask.total() * f.mask.elemSize();
      } catch (const InputError& e) {
        preload_error_[i] = e.what();
        preloaded_[i] = FrameSet{};
      }
    }
  } else if (options_.decode_ahead) {
    ahead_ = std::make_unique<Ahead>();
    ahead_->worker = std::thread([this] { AheadLoop(); });
  }
}

RecordedFrameSource::~RecordedFrameSource() {
  if (!ahead_) return;
  {
    std::lock_guard<std::mutex> lock(ahead_->mutex);
    ahead_->stop = true;
  }
  ahead_->cv.notify_all();
  ahead_->worker.join();
}

void RecordedFrameSource::AheadLoop() {
  Ahead& a = *ahead_;
  std::unique_lock<std::mutex> lock(a.mutex);
  while (true) {
    a.cv.wait(lock, [&] { return a.stop || (a.requested >= 0 && !a.done); });
    if (a.stop) return;
    const int64_t index = a.requested;
    FrameSet frames;  // fresh buffers: the caller may still hold the last ones
    std::string error;
    lock.unlock();
    try {
      reader_.Read(index, options_.read, &frames);
    } catch (const InputError& e) {
      error = e.what();
    }
    lock.lock();
    if (a.requested == index) {  // (not re-requested meanwhile)
      a.frames = std::move(frames);
      a.error = std::move(error);
      a.done = true;
      a.cv.notify_all();
    }
  }
}

void RecordedFrameSource::RequestAhead(int64_t index) {
  {
    std::lock_guard<std::mutex> lock(ahead_->mutex);
    ahead_->requested = index;
    ahead_->done = false;
  }
  ahead_->cv.notify_all();
}

int64_t RecordedFrameSource::IndexAfter(int64_t index) const {
  const int64_t next = index + 1;
  if (next < end_) return next;
  return options_.loop ? options_.start_frame : -1;
}

void RecordedFrameSource::Fetch(int64_t index, FrameSet* out) {
  if (options_.preload) {
    const size_t i = static_cast<size_t>(index - options_.start_frame);
    TP_THROW_UNLESS(preload_error_[i].empty(), preload_error_[i]);
    const FrameSet& src = preloaded_[i];
    out->index = src.index;
    out->timestamp_s = src.timestamp_s;
    out->frames.resize(src.frames.size());
    for (size_t k = 0; k < src.frames.size(); ++k) {
      const Frame& f = src.frames[k];
      Frame& o = out->frames[k];
      o.camera = f.camera;
      o.camera_name = f.camera_name;
      o.frame_index = f.frame_index;
      o.timestamp_s = f.timestamp_s;
      // A copy, as a camera delivers a new buffer: consumers may keep or change theirs.
      f.image.copyTo(o.image);
      f.depth.copyTo(o.depth);
      f.mask.copyTo(o.mask);
    }
    return;
  }
  if (ahead_) {
    Ahead& a = *ahead_;
    std::unique_lock<std::mutex> lock(a.mutex);
    if (a.requested != index) {  // first call, or after a Seek: ask now
      a.requested = index;
      a.done = false;
      a.cv.notify_all();
    }
    a.cv.wait(lock, [&] { return a.done; });
    std::string error = std::move(a.error);
    FrameSet frames = std::move(a.frames);
    a.error.clear();
    a.frames = FrameSet{};
    lock.unlock();
    const int64_t after = IndexAfter(index);
    if (after >= 0) RequestAhead(after);  // decoded while the caller works
    TP_THROW_UNLESS(error.empty(), error);
    *out = std::move(frames);
    return;
  }
  reader_.Read(index, options_.read, out);
}

void RecordedFrameSource::Seek(int64_t frame) {
  TP_THROW_UNLESS(frame >= options_.start_frame && frame < end_,
                  reader_.root() << ": cannot seek to frame " << frame << " outside ["
                                 << options_.start_frame << ", " << end_ << ")");
  next_ = frame;
  pace_started_ = false;
}

bool RecordedFrameSource::Next(FrameSet* out) {
  while (true) {
    if (next_ >= end_) {
      if (!options_.loop) return false;
      next_ = options_.start_frame;
      pace_started_ = false;
    }
    const int64_t index = next_++;
    if (options_.pacing == Pacing::kRealTime) {
      const double stamp = reader_.timestamp(index);
      if (!pace_started_) {
        pace_started_ = true;
        pace_origin_ = std::chrono::steady_clock::now();
        pace_first_stamp_ = stamp;
      }
      SleepUntil(pace_origin_ + Seconds((stamp - pace_first_stamp_) / options_.speed));
    }
    try {
      Fetch(index, out);
    } catch (const InputError& e) {
      ++stats_.skipped;
      stats_.last_error = e.what();
      continue;  // survive a bad frame: skip and count it
    }
    ++stats_.delivered;
    return true;
  }
}

std::string RecordedFrameSource::Describe() const {
  return "dataset " + reader_.root() + " (" + std::to_string(reader_.num_frames()) + " frames, " +
         std::to_string(reader_.rig().num_cameras()) + " cameras)";
}

// ---------------------------------------------------------------------------------------------
// Live cameras / video files

struct VideoCaptureFrameSource::Device {
  std::string spec;
  cv::VideoCapture capture;
};

void VideoSourceOptions::Check() const {
  for (size_t i = 0; i < specs.size(); ++i)
    TP_THROW_UNLESS(!specs[i].empty(), "VideoSourceOptions.specs[" << i << "] is empty");
  TP_THROW_UNLESS(max_consecutive_failures >= 1,
                  "VideoSourceOptions.max_consecutive_failures = " << max_consecutive_failures
                                                                   << ": must be >= 1");
}

VideoCaptureFrameSource::VideoCaptureFrameSource(Rig rig, VideoSourceOptions options)
    : rig_(std::move(rig)), options_(std::move(options)) {
  options_.Check();
  TP_THROW_UNLESS(static_cast<int>(options_.specs.size()) == rig_.num_cameras(),
                  "video source: " << options_.specs.size() << " device specs given for a rig of "
                                   << rig_.num_cameras() << " cameras");
  for (int i = 0; i < rig_.num_cameras(); ++i) {
    auto dev = std::make_shared<Device>();
    dev->spec = options_.specs[i];
    const std::string& cam = rig_.cameras()[i].name;
    bool opened = false;
    const bool numeric =
        !dev->spec.empty() && dev->spec.find_first_not_of("0123456789") == std::string::npos;
    try {
      opened = numeric ? dev->capture.open(std::stoi(dev->spec)) : dev->capture.open(dev->spec);
    } catch (const cv::Exception& e) {
      TP_THROW("camera '" << cam << "': cannot open video source '" << dev->spec << "': " << e.err);
    }
    TP_THROW_UNLESS(opened && dev->capture.isOpened(),
                    "camera '" << cam << "': cannot open video source '" << dev->spec << "'");
    const double f = dev->capture.get(cv::CAP_PROP_FPS);
    if (i == 0 && f > 0 && f < 1000) fps_ = f;
    devices_.push_back(dev);
  }
  origin_ = std::chrono::steady_clock::now();
}

bool VideoCaptureFrameSource::Next(FrameSet* out) {
  int failures = 0;
  while (failures < options_.max_consecutive_failures) {
    bool grabbed = true;
    for (auto& d : devices_) grabbed = d->capture.grab() && grabbed;
    const double stamp =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - origin_).count();
    if (!grabbed) {
      // A file at its end stops grabbing for good; count it as the end after a few tries.
      ++failures;
      ++stats_.skipped;
      stats_.last_error = "grab failed";
      continue;
    }
    out->index = next_index_;
    out->timestamp_s = stamp;
    out->frames.resize(devices_.size());
    bool ok = true;
    for (size_t i = 0; i < devices_.size() && ok; ++i) {
      Frame& f = out->frames[i];
      const RigCamera& rc = rig_.cameras()[i];
      f.camera = CameraId{static_cast<int>(i)};
      f.camera_name = rc.name;
      f.frame_index = next_index_;
      f.timestamp_s = stamp;
      f.depth.release();
      f.mask.release();
      if (!devices_[i]->capture.retrieve(f.image) || f.image.empty()) {
        stats_.last_error =
            "camera '" + rc.name + "', frame " + std::to_string(next_index_) + ": no image";
        ok = false;
      } else if (f.image.cols != rc.camera.width() || f.image.rows != rc.camera.height()) {
        stats_.last_error =
            "camera '" + rc.name + "', frame " + std::to_string(next_index_) + ": image is " +
            std::to_string(f.image.cols) + "x" + std::to_string(f.image.rows) + ", expected " +
            std::to_string(rc.camera.width()) + "x" + std::to_string(rc.camera.height());
        ok = false;
      } else if (f.image.type() != CV_8UC3) {
        stats_.last_error = "camera '" + rc.name + "': unsupported pixel format";
        ok = false;
      }
    }
    ++next_index_;
    if (!ok) {
      ++failures;
      ++stats_.skipped;
      continue;
    }
    ++stats_.delivered;
    return true;
  }
  return false;
}

std::string VideoCaptureFrameSource::Describe() const {
  std::string s = "video capture (";
  for (size_t i = 0; i < devices_.size(); ++i)
    s += (i ? ", " : "") + rig_.cameras()[i].name + "=" + devices_[i]->spec;
  return s + ")";
}

// ---------------------------------------------------------------------------------------------
// Synthetic world

// num_frames < 0 and threads <= 0 are the documented defaults (the scene's, all cores); the rest
// are switches: nothing is out of range today.
void SyntheticSourceOptions::Check() const {}

SyntheticFrameSource::SyntheticFrameSource(std::shared_ptr<const Scene> scene,
                                           SyntheticSourceOptions options)
    : scene_(std::move(scene)), options_(options) {
  options_.Check();
  TP_THROW_UNLESS(scene_ != nullptr, "synthetic source: no scene");
  renderer_ = std::make_unique<Renderer>(*scene_);
  rig_ = scene_->MakeRig(0.0);
  num_frames_ = options_.num_frames < 0 ? scene_->num_frames : options_.num_frames;
  origin_ = std::chrono::steady_clock::now();
}

SyntheticFrameSource::~SyntheticFrameSource() = default;

double SyntheticFrameSource::fps() const { return scene_->fps; }

bool SyntheticFrameSource::Next(FrameSet* out) {
  if (next_ >= num_frames_) return false;
  const int64_t index = next_++;
  const double t = scene_->TimeOfFrame(index);
  if (options_.pacing == Pacing::kRealTime) SleepUntil(origin_ + Seconds(t));
  renderer_->SetTime(t);
  RenderOptions ro;
  ro.threads = options_.threads;
  out->index = index;
  out->timestamp_s = t;
  out->frames.resize(scene_->cameras.size());
  RenderOutput r;
  for (size_t i = 0; i < scene_->cameras.size(); ++i) {
    Frame& f = out->frames[i];
    f.camera = CameraId{static_cast<int>(i)};
    f.camera_name = scene_->cameras[i].name;
    f.frame_index = index;
    f.timestamp_s = t;
    renderer_->RenderCamera(f.camera_name, index, ro, &r);
    f.image = r.image;
    f.depth = options_.depth ? r.depth : cv::Mat();
    f.mask = options_.masks ? r.mask : cv::Mat();
    rays_ += r.rays;
    r = RenderOutput();  // the frame keeps the buffers; render the next camera into new ones
  }
  ++stats_.delivered;
  return true;
}

std::string SyntheticFrameSource::Describe() const {
  return "synthetic scene '" + scene_->name + "' from " + scene_->file + " (" +
         std::to_string(num_frames_) + " frames, " + std::to_string(scene_->cameras.size()) +
         " cameras)";
}

}  // namespace tp
