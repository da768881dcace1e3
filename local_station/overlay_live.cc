#include "local_station/overlay_live.h"

#include <embree3/rtcore.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "core/check.h"

namespace tp::station {
namespace {

constexpr int kTile = 8;                  // tiles of kTile x kTile pixels are traced or skipped
constexpr int kTileRays = kTile * kTile;  // rays per tile
constexpr int kBoundarySamples = 8;       // samples per edge of a projected rectangle
constexpr double kNearM = 1e-3;           // a box corner closer than this: the whole image
constexpr int kRobotDilatePx = 3;         // the 7x7 ellipse of OverlayRenderer's robot mask
constexpr double kInpaintRadiusPx = 5;    // as OverlayRenderer
constexpr uint8_t kLaptopBit = 1, kModelBit = 2, kRobotBit = 4;

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// The rays of one tile, in the order the packets take them, in the frame of the scene traced.
struct alignas(64) Batch {
  float ox[kTileRays], oy[kTileRays], oz[kTileRays];
  float dx[kTileRays], dy[kTileRays], dz[kTileRays];
  float tfar[kTileRays];
  float ngx[kTileRays], ngy[kTileRays], ngz[kTileRays];
  unsigned geom[kTileRays], prim[kTileRays];
  int valid[kTileRays];  // -1 traced, 0 not (Embree's packet convention)
};

void Intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RTCRayHit4* r) {
  rtcIntersect4(valid, s, c, r);
}
void Intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RTCRayHit8* r) {
  rtcIntersect8(valid, s, c, r);
}
void Intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RTCRayHit16* r) {
  rtcIntersect16(valid, s, c, r);
}

template <int N, typename RayHitN>
void IntersectPackets(RTCScene scene, RTCIntersectContext* ctx, Batch* b) {
  for (int c = 0; c < kTileRays; c += N) {
    alignas(64) int valid[N];
    bool any = false;
    for (int k = 0; k < N; ++k) {
      valid[k] = b->valid[c + k];
      any |= valid[k] != 0;
    }
    if (!any) {
      for (int k = 0; k < N; ++k) b->geom[c + k] = RTC_INVALID_GEOMETRY_ID;
      continue;
    }
    alignas(64) RayHitN rh;
    for (int k = 0; k < N; ++k) {
      rh.ray.org_x[k] = b->ox[c + k];
      rh.ray.org_y[k] = b->oy[c + k];
      rh.ray.org_z[k] = b->oz[c + k];
      rh.ray.dir_x[k] = b->dx[c + k];
      rh.ray.dir_y[k] = b->dy[c + k];
      rh.ray.dir_z[k] = b->dz[c + k];
      rh.ray.tnear[k] = 0;
      rh.ray.tfar[k] = b->tfar[c + k];
      rh.ray.time[k] = 0;
      rh.ray.mask[k] = 0xFFFFFFFFu;
      rh.ray.id[k] = 0;
      rh.ray.flags[k] = 0;
      rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
    }
    Intersect(valid, scene, ctx, &rh);
    for (int k = 0; k < N; ++k) {
      b->geom[c + k] = valid[k] ? rh.hit.geomID[k] : RTC_INVALID_GEOMETRY_ID;
      b->prim[c + k] = rh.hit.primID[k];
      b->tfar[c + k] = rh.ray.tfar[k];
      b->ngx[c + k] = rh.hit.Ng_x[k];
      b->ngy[c + k] = rh.hit.Ng_y[k];
      b->ngz[c + k] = rh.hit.Ng_z[k];
    }
  }
}

void FillRayHit(const Batch& b, int i, RTCRayHit* rh) {
  rh->ray.org_x = b.ox[i];
  rh->ray.org_y = b.oy[i];
  rh->ray.org_z = b.oz[i];
  rh->ray.dir_x = b.dx[i];
  rh->ray.dir_y = b.dy[i];
  rh->ray.dir_z = b.dz[i];
  rh->ray.tnear = 0;
  rh->ray.tfar = b.tfar[i];
  rh->ray.time = 0;
  rh->ray.mask = 0xFFFFFFFFu;
  rh->ray.id = 0;
  rh->ray.flags = 0;
  rh->hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh->hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

void TakeHit(const RTCRayHit& rh, int i, Batch* b) {
  b->geom[i] = rh.hit.geomID;
  b->prim[i] = rh.hit.primID;
  b->tfar[i] = rh.ray.tfar;
  b->ngx[i] = rh.hit.Ng_x;
  b->ngy[i] = rh.hit.Ng_y;
  b->ngz[i] = rh.hit.Ng_z;
}

// Intersects the valid rays of `b` with `scene`; b->geom = RTC_INVALID_GEOMETRY_ID where none hit
// (or the ray was not valid), otherwise the hit's geometry, primitive, distance and normal.
// Returns the rays cast.
int IntersectBatch(RTCScene scene, RayPacket mode, Batch* b) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  int n = 0;
  for (int i = 0; i < kTileRays; ++i) n += b->valid[i] != 0;
  switch (mode) {
    case RayPacket::kSingle:
      for (int i = 0; i < kTileRays; ++i) {
        if (!b->valid[i]) {
          b->geom[i] = RTC_INVALID_GEOMETRY_ID;
          continue;
        }
        RTCRayHit rh;
        FillRayHit(*b, i, &rh);
        rtcIntersect1(scene, &ctx, &rh);
        TakeHit(rh, i, b);
      }
      break;
    case RayPacket::kStream: {
      alignas(64) RTCRayHit rh[kTileRays];
      int index[kTileRays];
      int m = 0;
      for (int i = 0; i < kTileRays; ++i) {
        b->geom[i] = RTC_INVALID_GEOMETRY_ID;
        if (!b->valid[i]) continue;
        FillRayHit(*b, i, &rh[m]);
        index[m++] = i;
      }
      if (m > 0) rtcIntersect1M(scene, &ctx, rh, static_cast<unsigned>(m), sizeof(RTCRayHit));
      for (int j = 0; j < m; ++j) TakeHit(rh[j], index[j], b);
      break;
    }
    case RayPacket::kPacket4:
      IntersectPackets<4, RTCRayHit4>(scene, &ctx, b);
      break;
    case RayPacket::kPacket8:
      IntersectPackets<8, RTCRayHit8>(scene, &ctx, b);
      break;
    case RayPacket::kPacket16:
      IntersectPackets<16, RTCRayHit16>(scene, &ctx, b);
      break;
  }
  return n;
}

// Slot -> pixel offset inside the tile: packets of N take N consecutive slots, which are a compact
// block of pixels (2x2, 4x2, 4x4; 4x4 blocks for single rays and streams too).
struct TileOrder {
  int du[kTileRays], dv[kTileRays];
  explicit TileOrder(RayPacket p) {
    const int bw = p == RayPacket::kPacket4 ? 2 : 4;
    const int bh = (p == RayPacket::kPacket4 || p == RayPacket::kPacket8) ? 2 : 4;
    int s = 0;
    for (int by = 0; by < kTile; by += bh)
      for (int bx = 0; bx < kTile; bx += bw)
        for (int y = 0; y < bh; ++y)
          for (int x = 0; x < bw; ++x, ++s) {
            du[s] = bx + x;
            dv[s] = by + y;
          }
  }
};

const TileOrder& OrderFor(RayPacket p) {
  static const TileOrder orders[] = {
      TileOrder(RayPacket::kSingle), TileOrder(RayPacket::kPacket4), TileOrder(RayPacket::kPacket8),
      TileOrder(RayPacket::kPacket16), TileOrder(RayPacket::kStream)};
  return orders[static_cast<int>(p)];
}

RTCGeometry NewTriangleGeometry(RTCDevice device, const std::vector<Eigen::Vector3f>& vertices,
                                const std::vector<Eigen::Vector3i>& triangles,
                                RTCBuildQuality quality = RTC_BUILD_QUALITY_MEDIUM) {
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetGeometryBuildQuality(g, quality);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
      g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), vertices.size()));
  for (size_t i = 0; i < vertices.size(); ++i)
    for (int k = 0; k < 3; ++k) v[3 * i + k] = vertices[i][k];
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), triangles.size()));
  for (size_t t = 0; t < triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) idx[3 * t + k] = static_cast<unsigned>(triangles[t][k]);
  rtcCommitGeometry(g);
  return g;
}

void CheckDevice(RTCDevice device, const char* what) {
  const RTCError err = rtcGetDeviceError(device);
  TP_THROW_UNLESS(err == RTC_ERROR_NONE, "live overlay: Embree error " << err << " in " << what);
}

}  // namespace

const char* RayPacketName(RayPacket p) {
  switch (p) {
    case RayPacket::kSingle:
      return "single";
    case RayPacket::kPacket4:
      return "packet4";
    case RayPacket::kPacket8:
      return "packet8";
    case RayPacket::kPacket16:
      return "packet16";
    case RayPacket::kStream:
      return "stream";
  }
  return "?";
}

const char* RobotFillName(RobotFill f) { return f == RobotFill::kTelea ? "telea" : "push_pull"; }

void LiveOverlayOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(ambient) && ambient >= 0,
                  "LiveOverlayOptions.ambient = " << ambient << ": must be finite and >= 0");
  TP_THROW_UNLESS(std::isfinite(diffuse) && diffuse >= 0,
                  "LiveOverlayOptions.diffuse = " << diffuse << ": must be finite and >= 0");
  TP_THROW_UNLESS(
      bounds_margin_px >= 0 && bounds_margin_px <= 64,
      "LiveOverlayOptions.bounds_margin_px = " << bounds_margin_px << ": must be in [0, 64]");
  const int p = static_cast<int>(packet);
  TP_THROW_UNLESS(p >= 0 && p <= static_cast<int>(RayPacket::kStream),
                  "LiveOverlayOptions.packet = " << p << ": not a RayPacket");
  const int f = static_cast<int>(robot_fill);
  TP_THROW_UNLESS(f == 0 || f == 1, "LiveOverlayOptions.robot_fill = " << f << ": not a RobotFill");
}

struct LiveOverlay::Piece {
  RTCGeometry geom = nullptr;
  unsigned geom_id = RTC_INVALID_GEOMETRY_ID;
  std::vector<std::array<uint8_t, 3>> rgb;
  Eigen::AlignedBox3f box;  // station frame
};

// Which 8x8 tiles of one eye the laptop / the model may cover, and their bounding rectangle.
struct LiveOverlay::EyeTiles {
  std::vector<uint8_t> bits;  // kLaptopBit | kModelBit per tile
  cv::Rect bounds;            // pixels of the marked tiles (empty: none)
  int count = 0;
};

struct LiveOverlay::Impl {
  RTCDevice device = nullptr;
  RTCScene model = nullptr, laptop = nullptr, robot = nullptr;
  Eigen::AlignedBox3f laptop_box, robot_box;  // laptop frame; tool frame
  bool have_robot = false;
  int width = 0, height = 0, tiles_x = 0, tiles_y = 0;
  std::vector<Eigen::Vector3f> dirs;  // per pixel, camera frame, z = 1 (distortion removed)
  Eigen::Vector2d fov_min, fov_max;   // extent of dirs on the normalised plane
  EyeTiles left, right;
  std::vector<uint8_t> robot_bits;

  ~Impl() {
    if (model) rtcReleaseScene(model);
    if (laptop) rtcReleaseScene(laptop);
    if (robot) rtcReleaseScene(robot);
    if (device) rtcReleaseDevice(device);
  }

  // The pixel rectangle that the box (in frame obj) can cover; false when it cannot be seen.
  bool ProjectBox(const PinholeCamera& camera, const Eigen::AlignedBox3f& box,
                  const Rigid3d& cam_from_obj, int margin, cv::Rect* rect) const {
    if (box.isEmpty()) return false;
    const Eigen::Matrix3d R = cam_from_obj.RotationMatrix();
    Eigen::Vector2d lo(std::numeric_limits<double>::infinity(),
                       std::numeric_limits<double>::infinity());
    Eigen::Vector2d hi = -lo;
    int behind = 0;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d p =
          R * box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(c)).cast<double>() +
          cam_from_obj.translation;
      if (p.z() <= kNearM) {
        ++behind;
        continue;
      }
      const Eigen::Vector2d xy = p.head<2>() / p.z();
      lo = lo.cwiseMin(xy);
      hi = hi.cwiseMax(xy);
    }
    if (behind == 8) return false;
    if (behind > 0) {  // straddles the camera plane: no finite projection, trace everything
      *rect = cv::Rect(0, 0, width, height);
      return true;
    }
    // Perspective maps the box to the convex hull of its corners' projections; clipped to the
    // field of view, the distortion (one to one there) maps the rectangle's inside to the inside
    // of its boundary's image, so the boundary's pixels bound it.
    lo = lo.cwiseMax(fov_min);
    hi = hi.cwiseMin(fov_max);
    if ((lo.array() > hi.array()).any()) return false;
    double u0 = std::numeric_limits<double>::infinity(), v0 = u0, u1 = -u0, v1 = -u0;
    auto add = [&](double x, double y) {
      const Eigen::Vector2d d = camera.Distort(Eigen::Vector2d(x, y));
      const double u = camera.fx() * d.x() + camera.cx(), v = camera.fy() * d.y() + camera.cy();
      u0 = std::min(u0, u);
      u1 = std::max(u1, u);
      v0 = std::min(v0, v);
      v1 = std::max(v1, v);
    };
    for (int i = 0; i <= kBoundarySamples; ++i) {
      const double s = static_cast<double>(i) / kBoundarySamples;
      const double x = lo.x() + s * (hi.x() - lo.x()), y = lo.y() + s * (hi.y() - lo.y());
      add(x, lo.y());
      add(x, hi.y());
      add(lo.x(), y);
      add(hi.x(), y);
    }
    const int x0 = std::max(0, static_cast<int>(std::floor(u0)) - margin);
    const int y0 = std::max(0, static_cast<int>(std::floor(v0)) - margin);
    const int x1 = std::min(width, static_cast<int>(std::ceil(u1)) + margin + 1);
    const int y1 = std::min(height, static_cast<int>(std::ceil(v1)) + margin + 1);
    if (x1 <= x0 || y1 <= y0) return false;
    *rect = cv::Rect(x0, y0, x1 - x0, y1 - y0);
    return true;
  }

  void MarkTiles(const cv::Rect& r, uint8_t bit, std::vector<uint8_t>* bits) const {
    for (int ty = r.y / kTile; ty <= (r.y + r.height - 1) / kTile; ++ty)
      for (int tx = r.x / kTile; tx <= (r.x + r.width - 1) / kTile; ++tx)
        (*bits)[static_cast<size_t>(ty) * tiles_x + tx] |= bit;
  }

  cv::Rect TileRect(int tx, int ty) const {
    const int x = tx * kTile, y = ty * kTile;
    return cv::Rect(x, y, std::min(kTile, width - x), std::min(kTile, height - y));
  }

  // Fills the rays of tile (tx, ty) for a scene in frame obj (obj_from_cam), skipping pixels
  // where `skip` (may be empty) is set. tfar = +inf.
  void FillTile(int tx, int ty, const TileOrder& order, const Eigen::Matrix3f& R,
                const Eigen::Vector3f& o, const cv::Mat& skip, Batch* b) const {
    const uint8_t* skip_data = skip.empty() ? nullptr : skip.data;
    const size_t skip_step = skip.empty() ? 0 : skip.step[0];
    const bool whole = (tx + 1) * kTile <= width && (ty + 1) * kTile <= height;
    for (int s = 0; s < kTileRays; ++s) {
      const int u = tx * kTile + order.du[s], v = ty * kTile + order.dv[s];
      if ((!whole && (u >= width || v >= height)) ||
          (skip_data && skip_data[static_cast<size_t>(v) * skip_step + u])) {
        b->valid[s] = 0;
        continue;
      }
      b->valid[s] = -1;
      const Eigen::Vector3f& c = dirs[static_cast<size_t>(v) * width + u];
      b->ox[s] = o.x();
      b->oy[s] = o.y();
      b->oz[s] = o.z();
      b->dx[s] = R(0, 0) * c.x() + R(0, 1) * c.y() + R(0, 2) * c.z();
      b->dy[s] = R(1, 0) * c.x() + R(1, 1) * c.y() + R(1, 2) * c.z();
      b->dz[s] = R(2, 0) * c.x() + R(2, 1) * c.y() + R(2, 2) * c.z();
      b->tfar[s] = std::numeric_limits<float>::infinity();
    }
  }
};

LiveOverlay::LiveOverlay(const PinholeCamera& camera, const std::vector<SceneObject>& robot_objects,
                         const OverlayOptions& options, const LiveOverlayOptions& live)
    : camera_(camera), options_(options), live_(live), impl_(std::make_unique<Impl>()) {
  options_.Check();
  live_.Check();
  Impl& m = *impl_;
  m.width = camera_.width();
  m.height = camera_.height();
  m.tiles_x = (m.width + kTile - 1) / kTile;
  m.tiles_y = (m.height + kTile - 1) / kTile;
  m.dirs.resize(static_cast<size_t>(m.width) * m.height);
  m.fov_min = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  m.fov_max = -m.fov_min;
  for (int v = 0; v < m.height; ++v)
    for (int u = 0; u < m.width; ++u) {
      const Eigen::Vector3d d = camera_.Unproject(Eigen::Vector2d(u, v));
      m.dirs[static_cast<size_t>(v) * m.width + u] = d.cast<float>();
      m.fov_min = m.fov_min.cwiseMin(d.head<2>());
      m.fov_max = m.fov_max.cwiseMax(d.head<2>());
    }
  // One pixel of slack on the normalised plane beyond the outermost pixel centres.
  const Eigen::Vector2d px(1.0 / camera_.fx(), 1.0 / camera_.fy());
  m.fov_min -= px;
  m.fov_max += px;
  const size_t tiles = static_cast<size_t>(m.tiles_x) * m.tiles_y;
  m.left.bits.assign(tiles, 0);
  m.right.bits.assign(tiles, 0);
  m.robot_bits.assign(tiles, 0);

  // One build thread for this device (Embree takes the largest count asked by any device of the
  // process; the quality path's Renderer asks for all).
  m.device = rtcNewDevice("threads=1");
  TP_THROW_UNLESS(m.device != nullptr,
                  "live overlay: rtcNewDevice failed (error " << rtcGetDeviceError(nullptr) << ")");
  // The model: a two-level BVH (RTC_BUILD_QUALITY_LOW on the scene selects Embree's two-level
  // builder, which keeps the BVHs of unchanged geometries; each piece's own BVH is built with
  // SAH, RTC_BUILD_QUALITY_HIGH). Measured: a 408-triangle piece replaced and committed in
  // 1.5 ms against 19.8 ms for all 63 pieces (overlay_benchmark, "updates"); with MEDIUM on the
  // scene every commit rebuilt everything (~30 ms).
  m.model = rtcNewScene(m.device);
  rtcSetSceneFlags(m.model, RTC_SCENE_FLAG_DYNAMIC);
  rtcSetSceneBuildQuality(m.model, RTC_BUILD_QUALITY_LOW);
  rtcCommitScene(m.model);

  const Mesh box = MakeBox(options_.laptop_size);
  m.laptop = rtcNewScene(m.device);
  RTCGeometry lg = NewTriangleGeometry(m.device, box.vertices, box.triangles);
  rtcAttachGeometry(m.laptop, lg);
  rtcReleaseGeometry(lg);
  rtcCommitScene(m.laptop);
  m.laptop_box = Eigen::AlignedBox3f(-0.5f * options_.laptop_size.cast<float>(),
                                     0.5f * options_.laptop_size.cast<float>());

  Mesh robot;
  for (const SceneObject& o : robot_objects) robot.Append(o.mesh);
  m.robot = rtcNewScene(m.device);
  if (!robot.triangles.empty()) {
    for (const Eigen::Vector3i& t : robot.triangles)
      TP_THROW_UNLESS(
          (t.array() >= 0).all() && (t.array() < static_cast<int>(robot.vertices.size())).all(),
          "live overlay: a robot mesh index is out of range");
    RTCGeometry rg = NewTriangleGeometry(m.device, robot.vertices, robot.triangles);
    rtcAttachGeometry(m.robot, rg);
    rtcReleaseGeometry(rg);
    for (const Eigen::Vector3f& v : robot.vertices) m.robot_box.extend(v);
    m.have_robot = true;
  }
  rtcCommitScene(m.robot);
  CheckDevice(m.device, "construction");
}

LiveOverlay::~LiveOverlay() {
  for (auto& [key, p] : pieces_) rtcReleaseGeometry(p->geom);
}

int64_t LiveOverlay::num_triangles() const {
  int64_t n = 0;
  for (const auto& [key, p] : pieces_) n += static_cast<int64_t>(p->rgb.size());
  return n;
}

void LiveOverlay::SetPiece(uint64_t key, const ColoredMesh& piece) {
  const haptic::TriangleMesh& mesh = piece.mesh;
  TP_THROW_UNLESS(!mesh.triangles.empty(),
                  "live overlay: piece " << key << " has no triangles (use RemovePiece)");
  TP_THROW_UNLESS(piece.rgb.size() == mesh.triangles.size(),
                  "live overlay: piece " << key << " has " << piece.rgb.size() << " colours for "
                                         << mesh.triangles.size() << " triangles");
  TP_THROW_UNLESS(mesh.vertices.size() < (1u << 31),
                  "live overlay: piece " << key << " has " << mesh.vertices.size() << " vertices");
  const int nv = static_cast<int>(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i)
    TP_THROW_UNLESS(mesh.vertices[i].allFinite() &&
                        mesh.vertices[i].cast<float>().array().abs().maxCoeff() < 1e18f,
                    "live overlay: piece " << key << " vertex " << i << " = ("
                                           << mesh.vertices[i].transpose()
                                           << ") is not finite (or beyond float range)");
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    TP_THROW_UNLESS((tri.array() >= 0).all() && (tri.array() < nv).all(),
                    "live overlay: piece " << key << " triangle " << t << " = (" << tri.transpose()
                                           << ") indexes outside its " << nv << " vertices");
  }
  // Valid: build the new geometry before touching the old one.
  auto p = std::make_unique<Piece>();
  std::vector<Eigen::Vector3f> vf(mesh.vertices.size());
  for (size_t i = 0; i < vf.size(); ++i) {
    vf[i] = mesh.vertices[i].cast<float>();
    p->box.extend(vf[i]);
  }
  p->geom = NewTriangleGeometry(impl_->device, vf, mesh.triangles, RTC_BUILD_QUALITY_HIGH);
  p->rgb = piece.rgb;
  RemovePiece(key);
  p->geom_id = rtcAttachGeometry(impl_->model, p->geom);
  CheckDevice(impl_->device, "SetPiece");
  if (piece_of_geom_.size() <= p->geom_id) piece_of_geom_.resize(p->geom_id + 1, nullptr);
  piece_of_geom_[p->geom_id] = p.get();
  pieces_[key] = std::move(p);
  dirty_ = true;
}

bool LiveOverlay::RemovePiece(uint64_t key) {
  auto it = pieces_.find(key);
  if (it == pieces_.end()) return false;
  rtcDetachGeometry(impl_->model, it->second->geom_id);
  rtcReleaseGeometry(it->second->geom);
  piece_of_geom_[it->second->geom_id] = nullptr;
  pieces_.erase(it);
  dirty_ = true;
  return true;
}

void LiveOverlay::Commit() {
  if (!dirty_) return;
  rtcCommitScene(impl_->model);
  CheckDevice(impl_->device, "Commit");
  dirty_ = false;
}

void LiveOverlay::BuildTiles(const Rigid3d& cam_from_station, const Rigid3d& cam_from_laptop,
                             EyeTiles* tiles) const {
  const Impl& m = *impl_;
  std::fill(tiles->bits.begin(), tiles->bits.end(), 0);
  const int margin = live_.bounds_margin_px;
  cv::Rect r;
  if (m.ProjectBox(camera_, m.laptop_box, cam_from_laptop, margin, &r))
    m.MarkTiles(r, kLaptopBit, &tiles->bits);
  for (const auto& [key, p] : pieces_)
    if (m.ProjectBox(camera_, p->box, cam_from_station, margin, &r))
      m.MarkTiles(r, kModelBit, &tiles->bits);
  tiles->count = 0;
  tiles->bounds = cv::Rect();
  for (int ty = 0; ty < m.tiles_y; ++ty)
    for (int tx = 0; tx < m.tiles_x; ++tx) {
      if (!tiles->bits[static_cast<size_t>(ty) * m.tiles_x + tx]) continue;
      ++tiles->count;
      tiles->bounds =
          tiles->bounds.empty() ? m.TileRect(tx, ty) : tiles->bounds | m.TileRect(tx, ty);
    }
}

bool LiveOverlay::LaptopFace(int tx, int ty, const Eigen::Matrix3f& R, const Eigen::Vector3f& o,
                             const cv::Mat& skip, cv::Mat eye_bgr, cv::Mat ids, int* count,
                             int64_t* rays) const {
  const Impl& m = *impl_;
  const int u0 = tx * kTile, v0 = ty * kTile;
  if (u0 + kTile > m.width || v0 + kTile > m.height) return false;
  const int cu[4] = {0, kTile - 1, 0, kTile - 1}, cv_[4] = {0, 0, kTile - 1, kTile - 1};
  alignas(16) int valid[4] = {-1, -1, -1, -1};
  alignas(16) RTCRayHit4 rh;
  for (int k = 0; k < 4; ++k) {
    const int u = u0 + cu[k], v = v0 + cv_[k];
    if (!skip.empty() && skip.at<uint8_t>(v, u)) return false;  // a hand corner: trace it all
    const Eigen::Vector3f d = R * m.dirs[static_cast<size_t>(v) * m.width + u];
    rh.ray.org_x[k] = o.x();
    rh.ray.org_y[k] = o.y();
    rh.ray.org_z[k] = o.z();
    rh.ray.dir_x[k] = d.x();
    rh.ray.dir_y[k] = d.y();
    rh.ray.dir_z[k] = d.z();
    rh.ray.tnear[k] = 0;
    rh.ray.tfar[k] = std::numeric_limits<float>::infinity();
    rh.ray.time[k] = 0;
    rh.ray.mask[k] = 0xFFFFFFFFu;
    rh.ray.id[k] = 0;
    rh.ray.flags[k] = 0;
    rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
  }
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect4(valid, m.laptop, &ctx, &rh);
  *rays += 4;
  // All four corners on faces with one normal: the same face of the (convex) box. Its image is
  // convex and nothing else can be in this tile (no piece's bounds reach it; a hand pixel is kept
  // below), so every pixel of the tile sees that face: shade each from its own ray.
  const Eigen::Vector3f n(rh.hit.Ng_x[0], rh.hit.Ng_y[0], rh.hit.Ng_z[0]);
  for (int k = 0; k < 4; ++k) {
    if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) return false;
    const Eigen::Vector3f nk(rh.hit.Ng_x[k], rh.hit.Ng_y[k], rh.hit.Ng_z[k]);
    if (n.dot(nk) <= 0 || n.cross(nk).squaredNorm() > 1e-8f * n.squaredNorm() * nk.squaredNorm())
      return false;
  }
  const Eigen::Vector3f n_unit = n.normalized();
  // n . (R d) = (R^T n) . d: the face normal in the camera frame, once per tile.
  const Eigen::Vector3f n_cam = R.transpose() * n_unit;
  const float alpha = static_cast<float>(options_.virtual_alpha);
  const std::array<uint8_t, 3>& rgb = live_.laptop_rgb;
  for (int dv = 0; dv < kTile; ++dv) {
    const int v = v0 + dv;
    const uint8_t* sk = skip.empty() ? nullptr : skip.ptr<uint8_t>(v);
    uint8_t* dst = eye_bgr.ptr<uint8_t>(v);
    uint8_t* id = ids.ptr<uint8_t>(v);
    const Eigen::Vector3f* dir = &m.dirs[static_cast<size_t>(v) * m.width];
    for (int du = 0; du < kTile; ++du) {
      const int u = u0 + du;
      if (sk && sk[u]) continue;
      const Eigen::Vector3f& d = dir[u];
      const float cosine = std::fabs(n_cam.dot(d)) / d.norm();
      const float shade = live_.ambient + live_.diffuse * cosine;
      uint8_t* px = dst + 3 * u;
      for (int k = 0; k < 3; ++k)
        px[k] = cv::saturate_cast<uint8_t>(alpha * (rgb[2 - k] * shade) + (1 - alpha) * px[k]);
      id[u] = kLaptopId;
      ++*count;
    }
  }
  return true;
}

void LiveOverlay::TraceEye(const Rigid3d& cam_from_station, const Rigid3d& cam_from_laptop,
                           const EyeTiles& tiles, cv::Mat eye_bgr, cv::Mat ids, int* virtual_pixels,
                           int64_t* rays) const {
  const Impl& m = *impl_;
  const Rigid3d station_from_cam = cam_from_station.Inverse();
  const Rigid3d laptop_from_cam = cam_from_laptop.Inverse();
  const Eigen::Matrix3f Rs = station_from_cam.RotationMatrix().cast<float>();
  const Eigen::Vector3f ts = station_from_cam.translation.cast<float>();
  const Eigen::Matrix3f Rl = laptop_from_cam.RotationMatrix().cast<float>();
  const Eigen::Vector3f tl = laptop_from_cam.translation.cast<float>();
  const TileOrder& order = OrderFor(live_.packet);
  const float alpha = static_cast<float>(options_.virtual_alpha);
  const float ambient = live_.ambient, diffuse = live_.diffuse;
  const cv::Mat no_skip;
  const cv::Mat& skip = options_.keep_hand ? hand_mask_ : no_skip;
  Batch model, laptop;
  int count = 0;
  for (int ty = 0; ty < m.tiles_y; ++ty) {
    for (int tx = 0; tx < m.tiles_x; ++tx) {
      const uint8_t bits = tiles.bits[static_cast<size_t>(ty) * m.tiles_x + tx];
      if (!bits) continue;
      // The laptop first (12 triangles: cheap), then the model's rays stop at the laptop's hit,
      // which prunes their traversal. Depths compare directly: both frames are rigid moves of the
      // camera's and the rays keep their z = 1 length.
      const bool with_laptop = bits & kLaptopBit, with_model = bits & kModelBit;
      if (with_laptop && !with_model && live_.laptop_face_shortcut &&
          LaptopFace(tx, ty, Rl, tl, skip, eye_bgr, ids, &count, rays))
        continue;
      if (with_laptop) {
        m.FillTile(tx, ty, order, Rl, tl, skip, &laptop);
        *rays += IntersectBatch(m.laptop, live_.packet, &laptop);
      }
      if (with_model) {
        m.FillTile(tx, ty, order, Rs, ts, skip, &model);
        if (with_laptop)
          for (int s = 0; s < kTileRays; ++s)
            if (laptop.geom[s] != RTC_INVALID_GEOMETRY_ID) model.tfar[s] = laptop.tfar[s];
        *rays += IntersectBatch(m.model, live_.packet, &model);
      }
      for (int s = 0; s < kTileRays; ++s) {
        const Batch* hit;
        std::array<uint8_t, 3> rgb;
        uint8_t id;
        if (with_model && model.geom[s] != RTC_INVALID_GEOMETRY_ID) {  // nearer than the laptop
          hit = &model;
          const Piece* p = piece_of_geom_[model.geom[s]];
          TP_DCHECK(p != nullptr);
          rgb = p->rgb[model.prim[s]];
          id = kRemoteModelId;
        } else if (with_laptop && laptop.geom[s] != RTC_INVALID_GEOMETRY_ID) {
          hit = &laptop;
          rgb = live_.laptop_rgb;
          id = kLaptopId;
        } else {
          continue;  // no hit, or no ray (outside the image, a hand pixel)
        }
        // Head light: |cos| between the ray and the geometric normal (both in the hit's frame).
        const float ng2 =
            hit->ngx[s] * hit->ngx[s] + hit->ngy[s] * hit->ngy[s] + hit->ngz[s] * hit->ngz[s];
        const float d2 =
            hit->dx[s] * hit->dx[s] + hit->dy[s] * hit->dy[s] + hit->dz[s] * hit->dz[s];
        const float dot =
            hit->ngx[s] * hit->dx[s] + hit->ngy[s] * hit->dy[s] + hit->ngz[s] * hit->dz[s];
        const float cosine = ng2 > 0 ? std::fabs(dot) / std::sqrt(ng2 * d2) : 1.0f;
        const float shade = ambient + diffuse * cosine;
        const int u = tx * kTile + order.du[s], v = ty * kTile + order.dv[s];
        uint8_t* dst = eye_bgr.ptr<uint8_t>(v) + 3 * u;
        if (alpha == 1.0f) {
          for (int k = 0; k < 3; ++k) dst[k] = cv::saturate_cast<uint8_t>(rgb[2 - k] * shade);
        } else {
          for (int k = 0; k < 3; ++k)
            dst[k] =
                cv::saturate_cast<uint8_t>(alpha * (rgb[2 - k] * shade) + (1 - alpha) * dst[k]);
        }
        ids.ptr<uint8_t>(v)[u] = id;
        ++count;
      }
    }
  }
  *virtual_pixels = count;
}

int LiveOverlay::RobotMask(const Rigid3d& cam_from_tool, int* tiles, int64_t* rays) {
  Impl& m = *impl_;
  *tiles = 0;
  robot_roi_ = cv::Rect();
  cv::Rect r;
  if (!m.have_robot ||
      !m.ProjectBox(camera_, m.robot_box, cam_from_tool, live_.bounds_margin_px, &r))
    return 0;
  std::fill(m.robot_bits.begin(), m.robot_bits.end(), 0);
  m.MarkTiles(r, kRobotBit, &m.robot_bits);
  // The mask's region: the marked tiles plus what the dilation and the fill reach.
  const int reach = kRobotDilatePx + static_cast<int>(std::ceil(kInpaintRadiusPx)) + 2;
  cv::Rect tiles_rect;
  for (int ty = 0; ty < m.tiles_y; ++ty)
    for (int tx = 0; tx < m.tiles_x; ++tx)
      if (m.robot_bits[static_cast<size_t>(ty) * m.tiles_x + tx])
        tiles_rect = tiles_rect.empty() ? m.TileRect(tx, ty) : tiles_rect | m.TileRect(tx, ty);
  const cv::Rect roi = cv::Rect(tiles_rect.x - reach, tiles_rect.y - reach,
                                tiles_rect.width + 2 * reach, tiles_rect.height + 2 * reach) &
                       cv::Rect(0, 0, m.width, m.height);
  robot_mask_.create(roi.size(), CV_8UC1);
  robot_mask_.setTo(0);
  const Rigid3d tool_from_cam = cam_from_tool.Inverse();
  const Eigen::Matrix3f R = tool_from_cam.RotationMatrix().cast<float>();
  const Eigen::Vector3f t = tool_from_cam.translation.cast<float>();
  const TileOrder& order = OrderFor(live_.packet);
  const cv::Mat no_skip;
  Batch b;
  int hits = 0;
  for (int ty = 0; ty < m.tiles_y; ++ty)
    for (int tx = 0; tx < m.tiles_x; ++tx) {
      if (!m.robot_bits[static_cast<size_t>(ty) * m.tiles_x + tx]) continue;
      ++*tiles;
      m.FillTile(tx, ty, order, R, t, no_skip, &b);
      *rays += IntersectBatch(m.robot, live_.packet, &b);
      for (int s = 0; s < kTileRays; ++s) {
        if (b.geom[s] == RTC_INVALID_GEOMETRY_ID) continue;
        robot_mask_.at<uint8_t>(ty * kTile + order.dv[s] - roi.y,
                                tx * kTile + order.du[s] - roi.x) = 255;
        ++hits;
      }
    }
  if (hits == 0) return 0;
  cv::dilate(robot_mask_, robot_dilated_,
             cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                       {2 * kRobotDilatePx + 1, 2 * kRobotDilatePx + 1}));
  robot_roi_ = roi;
  return cv::countNonZero(robot_dilated_);
}

void LiveOverlay::Fill(const cv::Mat& bgr, const cv::Mat& hole, cv::Mat* out) {
  if (live_.robot_fill == RobotFill::kTelea) {
    cv::inpaint(bgr, hole, *out, kInpaintRadiusPx, cv::INPAINT_TELEA);
    return;
  }
  // Push-pull: level 0 holds the known pixels premultiplied by their weight (1 known, 0 hole);
  // each coarser level the area means of both, so A/W is the mean of the known pixels below a
  // cell. Back down, a cell keeps its own mean in proportion to its known fraction W and takes
  // the coarser level's (bilinearly upsampled) value for the rest; known pixels stay as they are.
  pyr_a_.resize(1);
  pyr_w_.resize(1);
  cv::Mat known;
  cv::compare(hole, 0, known, cv::CMP_EQ);
  known.convertTo(pyr_w_[0], CV_32F, 1.0 / 255);
  bgr.convertTo(pyr_a_[0], CV_32FC3);
  cv::Mat w3;
  cv::cvtColor(pyr_w_[0], w3, cv::COLOR_GRAY2BGR);
  cv::multiply(pyr_a_[0], w3, pyr_a_[0]);
  while (std::min(pyr_a_.back().cols, pyr_a_.back().rows) > 2) {
    const cv::Size half((pyr_a_.back().cols + 1) / 2, (pyr_a_.back().rows + 1) / 2);
    cv::Mat a, w;
    cv::resize(pyr_a_.back(), a, half, 0, 0, cv::INTER_AREA);
    cv::resize(pyr_w_.back(), w, half, 0, 0, cv::INTER_AREA);
    pyr_a_.push_back(a);
    pyr_w_.push_back(w);
  }
  // The coarsest level: the known mean where there is any; else (no known pixel at all there)
  // nothing to fill from.
  cv::Mat value;
  {
    const cv::Mat& a = pyr_a_.back();
    const cv::Mat& w = pyr_w_.back();
    value.create(a.size(), CV_32FC3);
    for (int v = 0; v < a.rows; ++v)
      for (int u = 0; u < a.cols; ++u) {
        const float wt = w.at<float>(v, u);
        value.at<cv::Vec3f>(v, u) = wt > 0 ? a.at<cv::Vec3f>(v, u) / wt : cv::Vec3f(0, 0, 0);
      }
  }
  for (int k = static_cast<int>(pyr_a_.size()) - 2; k >= 0; --k) {
    cv::Mat up;
    cv::resize(value, up, pyr_a_[k].size(), 0, 0, cv::INTER_LINEAR);
    const cv::Mat& a = pyr_a_[k];
    const cv::Mat& w = pyr_w_[k];
    for (int v = 0; v < a.rows; ++v) {
      const cv::Vec3f* ar = a.ptr<cv::Vec3f>(v);
      const float* wr = w.ptr<float>(v);
      cv::Vec3f* ur = up.ptr<cv::Vec3f>(v);
      for (int u = 0; u < a.cols; ++u) {
        const float wt = std::min(1.0f, wr[u]);
        // a / w * wt + up * (1 - wt), with a / w * wt = a when wt = w <= 1.
        if (wr[u] > 0) ur[u] = ar[u] * (wt / wr[u]) + ur[u] * (1 - wt);
      }
    }
    value = up;
  }
  bgr.copyTo(*out);
  for (int v = 0; v < bgr.rows; ++v) {
    const uint8_t* h = hole.ptr<uint8_t>(v);
    const cv::Vec3f* src = value.ptr<cv::Vec3f>(v);
    cv::Vec3b* dst = out->ptr<cv::Vec3b>(v);
    for (int u = 0; u < bgr.cols; ++u)
      if (h[u])
        dst[u] =
            cv::Vec3b(cv::saturate_cast<uint8_t>(src[u][0]), cv::saturate_cast<uint8_t>(src[u][1]),
                      cv::saturate_cast<uint8_t>(src[u][2]));
  }
}

void LiveOverlay::Render(const cv::Mat& camera_bgr, const Rigid3d& cam_from_robot,
                         const Rigid3d& cam_from_fiducials, const Rigid3d& robot_from_tool,
                         const PoseAges& ages, OverlayFrame* out, LiveOverlayStats* stats) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point t0 = Clock::now();
  Impl& m = *impl_;
  TP_THROW_UNLESS(!camera_bgr.empty() && camera_bgr.type() == CV_8UC3 &&
                      camera_bgr.cols == m.width && camera_bgr.rows == m.height,
                  "live overlay: camera image is " << camera_bgr.cols << "x" << camera_bgr.rows
                                                   << ", expected " << m.width << "x" << m.height
                                                   << " CV_8UC3");
  LiveOverlayStats st;
  // Eyes: the left is the camera; the right the camera moved by the eye offset along its x axis.
  const Rigid3d cam2_from_cam(Eigen::Quaterniond::Identity(),
                              Eigen::Vector3d(-options_.eye_offset_m, 0, 0));
  const Rigid3d cam_from_station = cam_from_robot * options_.robot_from_world;
  const Rigid3d cam_from_laptop = cam_from_fiducials * options_.fiducials_from_laptop;

  Commit();

  out->side_by_side.create(m.height, 2 * m.width, CV_8UC3);
  out->left = out->side_by_side(cv::Rect(0, 0, m.width, m.height));
  out->right = out->side_by_side(cv::Rect(m.width, 0, m.width, m.height));
  for (cv::Mat* ids : {&out->left_ids, &out->right_ids}) {
    ids->create(m.height, m.width, CV_8UC1);
    ids->setTo(0);
  }
  BuildTiles(cam_from_station, cam_from_laptop, &m.left);
  BuildTiles(cam2_from_cam * cam_from_station, cam2_from_cam * cam_from_laptop, &m.right);
  st.tiles_left = m.left.count;
  st.tiles_right = m.right.count;
  const Clock::time_point t1 = Clock::now();

  // The hand: only where a ray may be cast.
  out->hand_pixels = 0;
  if (options_.keep_hand) {
    const cv::Rect both = m.left.bounds.empty()    ? m.right.bounds
                          : m.right.bounds.empty() ? m.left.bounds
                                                   : (m.left.bounds | m.right.bounds);
    hand_mask_.create(m.height, m.width, CV_8UC1);
    if (!both.empty())
      out->hand_pixels = SkinMaskInRect(camera_bgr, options_.skin_ycrcb_min,
                                        options_.skin_ycrcb_max, both, &hand_mask_);
  }
  const Clock::time_point t2 = Clock::now();

  // The robot's mask. Opaque virtual objects: trace first, then fill only the robot pixels that
  // an eye still sees. Translucent ones show what is behind them: fill all first.
  out->robot_pixels_hidden =
      options_.hide_robot ? RobotMask(cam_from_robot * robot_from_tool, &st.tiles_robot, &st.rays)
                          : 0;
  const bool robot = out->robot_pixels_hidden > 0;
  const bool fill_first = options_.virtual_alpha < 1;
  const cv::Rect roi = robot_roi_;
  Clock::duration robot_time = Clock::now() - t2;
  if (robot && fill_first) {
    const Clock::time_point tf = Clock::now();
    Fill(camera_bgr(roi), robot_dilated_, &filled_);
    camera_bgr.copyTo(out->left);
    filled_.copyTo(out->left(roi));
    out->left.copyTo(out->right);
    st.robot_pixels_filled = out->robot_pixels_hidden;
    robot_time += Clock::now() - tf;
  } else {
    camera_bgr.copyTo(out->left);
    camera_bgr.copyTo(out->right);
  }
  const Clock::time_point t3 = Clock::now();
  int right_pixels = 0;
  TraceEye(cam_from_station, cam_from_laptop, m.left, out->left, out->left_ids,
           &out->virtual_pixels, &st.rays);
  TraceEye(cam2_from_cam * cam_from_station, cam2_from_cam * cam_from_laptop, m.right, out->right,
           out->right_ids, &right_pixels, &st.rays);
  const Clock::time_point t4 = Clock::now();
  if (robot && !fill_first) {
    // Fill where an eye sees the robot: not covered in both.
    const cv::Mat left_ids = out->left_ids(roi), right_ids = out->right_ids(roi);
    hide_.create(roi.size(), CV_8UC1);
    for (int v = 0; v < roi.height; ++v) {
      const uint8_t* d = robot_dilated_.ptr<uint8_t>(v);
      const uint8_t* l = left_ids.ptr<uint8_t>(v);
      const uint8_t* r = right_ids.ptr<uint8_t>(v);
      uint8_t* h = hide_.ptr<uint8_t>(v);
      for (int u = 0; u < roi.width; ++u) h[u] = (d[u] && !(l[u] && r[u])) ? 255 : 0;
    }
    st.robot_pixels_filled = cv::countNonZero(hide_);
    if (st.robot_pixels_filled > 0) {
      Fill(camera_bgr(roi), hide_, &filled_);
      for (int eye = 0; eye < 2; ++eye) {
        cv::Mat img = (eye == 0 ? out->left : out->right)(roi);
        const cv::Mat& ids = eye == 0 ? left_ids : right_ids;
        for (int v = 0; v < roi.height; ++v) {
          const uint8_t* h = hide_.ptr<uint8_t>(v);
          const uint8_t* id = ids.ptr<uint8_t>(v);
          const cv::Vec3b* f = filled_.ptr<cv::Vec3b>(v);
          cv::Vec3b* dst = img.ptr<cv::Vec3b>(v);
          for (int u = 0; u < roi.width; ++u)
            if (h[u] && !id[u]) dst[u] = f[u];
        }
      }
    }
  }
  MarkStaleness(options_, ages, out);
  const Clock::time_point t5 = Clock::now();
  st.ms_setup = Ms(t0, t1);
  st.ms_hand = Ms(t1, t2);
  st.ms_trace = Ms(t3, t4);
  st.ms_robot = std::chrono::duration<double, std::milli>(robot_time + (t5 - t4)).count();
  st.ms_total = Ms(t0, t5);
  if (stats) *stats = st;
}

}  // namespace tp::station
