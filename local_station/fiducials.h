// Colour fiducials (paper §2.5): one green and three red square markers at the corners of a black
// rectangle. Detection by colour segmentation, connected components and sub-pixel weighted
// centroids; identification of the green one and of the order around the rectangle; tracking with
// an alpha-beta filter per fiducial that predicts the search window of the next frame.
//
// Order convention (matches the synthetic target, datasets/synthetic/scenes/headcam_docking.yaml):
// fiducial 0 is the green one; 1, 2, 3 follow counter-clockwise as seen from the marked face, i.e.
// the polygon 0-1-2-3 has a NEGATIVE signed (shoelace) area in image coordinates (x right, y down).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

namespace tp::station {

struct FiducialDetectorOptions {
  // A pixel belongs to a colour when its dominant channel exceeds both others by `min_chroma` grey
  // levels AND by the factor `min_ratio` (ratios make the test independent of the illumination
  // level).
  double min_chroma = 25;
  double min_ratio = 1.8;
  int min_area_px = 4;      // smaller components are noise
  int max_area_px = 40000;  // larger components are not markers
  int max_candidates = 8;   // per colour, the largest components kept
  void Check() const;       // throws tp::InputError naming the field
};

struct ColorBlob {
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();  // pixels, chroma-weighted, sub-pixel
  double area_px = 0;                                  // pixel count
  double weight = 0;                                   // sum of chroma weights
  cv::Rect bbox;
};

struct FiducialDetections {
  std::vector<ColorBlob> green;  // largest first
  std::vector<ColorBlob> red;    // largest first
};

// Segments `bgr` (CV_8UC3) inside `roi` (clipped to the image; an empty rect = whole image) and
// fills `out` (its vectors are reused). Throws InputError for an empty image or a wrong type.
void DetectColorBlobs(const cv::Mat& bgr, const cv::Rect& roi,
                      const FiducialDetectorOptions& options, FiducialDetections* out);

// Picks the largest green and the three largest red blobs and orders them by the convention above.
// Returns false (with a reason) when a colour is missing or the four points do not form a convex
// quadrilateral.
bool OrderTargetFiducials(const FiducialDetections& detections,
                          std::array<Eigen::Vector2d, 4>* ordered, std::string* reason);

// ---------------------------------------------------------------------------------------------------
// Tracking

struct TrackerOptions {
  FiducialDetectorOptions detector;
  double alpha = 0.85;  // position gain of the alpha-beta filter (0..1]
  double beta = 0.4;    // velocity gain (0..2), per frame
  int max_predicted_frames =
      3;  // an unseen fiducial is predicted this many frames, then the target is lost
  double min_window_px = 24;            // half-size of a search window around a prediction
  double window_velocity_factor = 2.0;  // plus this times the predicted speed (px/frame)
  bool output_filtered = true;          // report filtered positions (else the raw measurements)
  // An unseen fiducial moves with the measured ones: its prediction is mapped by the transform that
  // takes the measured fiducials' predictions to their measurements (affine from three, similarity
  // from two, translation from one), and that position updates its filter as a measurement would
  // (it still counts as unseen). False: the constant-velocity prediction alone.
  bool predict_unseen_from_measured = true;
  void Check() const;  // throws tp::InputError naming the field (detector included)
};

enum class TargetState {
  kLost,        // no target; the next frame searches the whole image
  kAcquired,    // found by a whole-image search this frame
  kTracking,    // all four fiducials measured in their predicted windows
  kPredicting,  // at least one fiducial unseen this frame and predicted (at most
                // max_predicted_frames)
};
const char* TargetStateName(TargetState s);

struct FiducialTrack {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // filtered (or raw) position, pixels
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();  // pixels per frame
  Eigen::Vector2d measurement = Eigen::Vector2d::Zero();
  bool measured = false;  // measured this frame
  int frames_unseen = 0;  // consecutive frames without a measurement
  cv::Rect window;        // where it was searched this frame
};

struct TrackerOutput {
  int64_t frame = -1;
  TargetState state = TargetState::kLost;
  std::array<FiducialTrack, 4> fiducials;
  // The four image points for pose estimation (valid unless state == kLost).
  std::array<Eigen::Vector2d, 4> points;
  bool full_search = false;  // this frame searched the whole image
};

struct TrackerStats {
  int64_t frames = 0, tracked = 0, predicted = 0, acquired = 0, lost = 0, full_searches = 0;
};

class FiducialTracker {
 public:
  // Throws InputError naming the field when an option is out of range.
  explicit FiducialTracker(const TrackerOptions& options = {});
  // Processes one frame (CV_8UC3 BGR). Never throws for image content; throws InputError for an
  // empty image or a wrong type.
  void Process(const cv::Mat& bgr, TrackerOutput* out);
  void Reset();
  const TrackerStats& stats() const { return stats_; }
  const TrackerOptions& options() const { return options_; }

 private:
  TrackerOptions options_;
  TrackerStats stats_;
  TrackerOutput state_;
  FiducialDetections scratch_;
  int64_t frame_ = 0;
};

}  // namespace tp::station
