// The live HMD overlay (issue 14): the same picture as OverlayRenderer (overlay.h) -- the remote
// model, the virtual laptop, the user's hand kept in front, the robot hidden, side-by-side stereo
// -- fast enough for the HMD (>= 60 stereo frames/s at 640x480 on one core), with the remote model
// drawn in its RECEIVED colours and held as PIECES that are updated one at a time.
//
// How it is fast (measured by overlay_benchmark.cc):
//  - Its own Embree device and three scenes: the remote model (station frame, one Embree geometry
//    per piece, in a two-level BVH so that a commit rebuilds only the changed pieces' BVHs and the
//    top level), the laptop (its box, laptop frame) and the robot (tool frame). The laptop and
//    robot scenes never change: their rays are moved into their frames instead. The laptop's rays
//    go first (12 triangles); the model's rays then stop at the laptop's hit.
//  - Rays only inside the projected screen bounds: each piece's AABB, the laptop box and the
//    robot's AABB are projected (with the camera's distortion) and mark 8x8-pixel tiles; only
//    marked tiles are traced, in coherent ray packets (LiveOverlayOptions::packet).
//  - Primary rays only: per-triangle colour x (ambient + diffuse |cos|) with a head light (a light
//    at the eye, so every visible face is lit and faces read as 3D), no shadows, no anti-aliasing,
//    no textures, no sensor effects. One thread: the calling one (no parallel loops).
//  - Skin test only inside the traced tiles (SkinMaskInRect). The robot: its mask only inside its
//    bounds; filled only where no virtual object covers it in both eyes, by a push-pull
//    (pyramid) fill from the surrounding pixels (Telea's inpainting, OverlayRenderer's, on
//    request: LiveOverlayOptions::robot_fill).
//
// Differences from OverlayRenderer, on purpose: one fill of the robot for both eyes (a pixel that
// one eye sees uncovered is filled for that eye); hand_pixels counts the skin pixels inside the
// traced bounds only; left and right are views into side_by_side (no copy).
//
// Frames: pieces in the station frame (= the remote world frame), placed in the local robot frame
// by OverlayOptions::robot_from_world; the laptop at cam_from_fiducials *
// OverlayOptions::fiducials_from_laptop; the robot's meshes in the tool frame at robot_from_tool.
//
// Not thread-safe: one thread calls SetPiece / RemovePiece / Commit / Render.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "local_station/colored_mesh.h"
#include "local_station/overlay.h"

namespace tp::station {

// How the rays of an 8x8-pixel tile are handed to Embree.
enum class RayPacket {
  kSingle,    // rtcIntersect1 per ray
  kPacket4,   // rtcIntersect4 on 2x2 pixel blocks
  kPacket8,   // rtcIntersect8 on 4x2 pixel blocks
  kPacket16,  // rtcIntersect16 on 4x4 pixel blocks
  kStream,    // rtcIntersect1M over the tile's 64 rays (coherent flag)
};
const char* RayPacketName(RayPacket p);

// How the robot's pixels are filled from their surroundings.
enum class RobotFill {
  kPushPull,  // pyramid push-pull: means of the known pixels, coarser and coarser, blended back
  kTelea,     // cv::inpaint INPAINT_TELEA, radius 5, as OverlayRenderer (~10 us per pixel)
};
const char* RobotFillName(RobotFill f);

struct LiveOverlayOptions {
  // Shading: rgb x (ambient + diffuse |cos a|), a = angle between the ray and the face normal.
  // ambient + diffuse = 1 draws a face seen head-on in exactly its received colour.
  float ambient = 0.45f;
  float diffuse = 0.55f;
  std::array<uint8_t, 3> laptop_rgb{172, 177, 189};  // the laptop's colour (RGB)
  // Packets of 8 on 4x2 pixel blocks measured fastest (21.4 stereo frames/s against 19.8 for 16,
  // 17.9 stream, 16.0 for 4, 14.7 single; overlay_benchmark, one core); 16 won some loaded runs.
  RayPacket packet = RayPacket::kPacket8;
  // Tiles only the laptop may cover are first probed by their 4 corner rays; when those meet
  // one face of the (convex) box, the tile is shaded from that face without more rays. Off:
  // every pixel is traced (the reference the tests compare with).
  bool laptop_face_shortcut = true;
  RobotFill robot_fill = RobotFill::kPushPull;
  int bounds_margin_px = 2;  // projected bounds grown by this (>= 0), against rounding
  void Check() const;        // throws tp::InputError naming the field
};

// What a Render did (for benchmarks and the station's report).
struct LiveOverlayStats {
  int64_t rays = 0;  // all rays cast (model and laptop, both eyes; robot)
  int tiles_left = 0, tiles_right = 0, tiles_robot = 0;  // 8x8 tiles traced
  int robot_pixels_filled = 0;  // robot pixels not covered in both eyes (filled)
  double ms_setup = 0;          // pending commit, output buffers, tiles
  double ms_hand = 0;           // skin test inside the bounds
  double ms_trace = 0;          // both eyes' rays, shading and compositing
  double ms_robot = 0;          // robot rays, dilation, fill
  double ms_total = 0;          // the whole Render
};

class LiveOverlay {
 public:
  static constexpr int kRemoteModelId = 1;  // id of every piece in OverlayFrame::*_ids
  static constexpr int kLaptopId = 2;       // id of the virtual laptop

  // `robot_objects`: the robot's meshes in the tool frame (as for OverlayRenderer), hidden.
  // Throws InputError for invalid options or when Embree cannot start.
  LiveOverlay(const PinholeCamera& camera, const std::vector<SceneObject>& robot_objects,
              const OverlayOptions& options = {}, const LiveOverlayOptions& live = {});
  ~LiveOverlay();
  LiveOverlay(const LiveOverlay&) = delete;
  LiveOverlay& operator=(const LiveOverlay&) = delete;

  // Adds or replaces the piece `key` (station frame, one RGB per triangle). Builds its geometry
  // (and, at the next Commit, only its BVH). Throws InputError naming the piece key when the mesh
  // has no triangles, a vertex is not finite, an index is out of range, or rgb's size differs from
  // the triangle count; the renderer then keeps what it had for `key` (or nothing).
  void SetPiece(uint64_t key, const ColoredMesh& piece);
  // Removes the piece `key`; returns false when there is none.
  bool RemovePiece(uint64_t key);
  // Applies the changes since the last commit to the Embree scene (rtcCommitScene). Render
  // commits pending changes itself.
  void Commit();

  size_t num_pieces() const { return pieces_.size(); }
  int64_t num_triangles() const;

  // As OverlayRenderer::Render. `camera_bgr` CV_8UC3 of the camera's size (InputError otherwise).
  // Reuses out's buffers when their sizes match (no allocation in steady state but OpenCV's
  // temporaries in the skin test and the inpainting).
  void Render(const cv::Mat& camera_bgr, const Rigid3d& cam_from_robot,
              const Rigid3d& cam_from_fiducials, const Rigid3d& robot_from_tool,
              const PoseAges& ages, OverlayFrame* out, LiveOverlayStats* stats = nullptr);

  int laptop_id() const { return kLaptopId; }
  const LiveOverlayOptions& live_options() const { return live_; }
  void set_packet(RayPacket p) { live_.packet = p; }  // for the benchmark's sweeps
  void set_robot_fill(RobotFill f) { live_.robot_fill = f; }

 private:
  struct Piece;
  struct Impl;
  struct EyeTiles;
  void BuildTiles(const Rigid3d& cam_from_station, const Rigid3d& cam_from_laptop,
                  EyeTiles* tiles) const;
  void TraceEye(const Rigid3d& cam_from_station, const Rigid3d& cam_from_laptop,
                const EyeTiles& tiles, cv::Mat eye_bgr, cv::Mat ids, int* virtual_pixels,
                int64_t* rays) const;
  // A tile that only the laptop may cover: 4 corner rays; when they meet one face, the tile is
  // drawn from it without more rays (true); otherwise nothing is drawn (false).
  bool LaptopFace(int tx, int ty, const Eigen::Matrix3f& laptop_from_cam_R,
                  const Eigen::Vector3f& laptop_from_cam_t, const cv::Mat& skip, cv::Mat eye_bgr,
                  cv::Mat ids, int* count, int64_t* rays) const;
  // The robot's dilated mask inside robot_roi_ (empty when it is not in view).
  int RobotMask(const Rigid3d& cam_from_tool, int* tiles, int64_t* rays);
  void Fill(const cv::Mat& bgr, const cv::Mat& hole, cv::Mat* out);

  PinholeCamera camera_;
  OverlayOptions options_;
  LiveOverlayOptions live_;
  std::unique_ptr<Impl> impl_;
  std::map<uint64_t, std::unique_ptr<Piece>> pieces_;
  std::vector<const Piece*> piece_of_geom_;  // by Embree geometry id
  bool dirty_ = false;
  cv::Mat hand_mask_, robot_mask_, robot_dilated_, hide_, filled_;
  cv::Rect robot_roi_;
  std::vector<cv::Mat> pyr_a_, pyr_w_;  // push-pull pyramids
};

}  // namespace tp::station
