#include "haptic_ctrl/contact_config.h"

#include <Eigen/Geometry>
#include <cmath>

#include "core/check.h"
#include "core/yaml.h"

namespace tp::haptic {

using Vec3 = Eigen::Vector3d;

// ---------------------------------------------------------------- config

const char* RegionName(Region r) {
  switch (r) {
    case Region::kFree:
      return "free_space";
    case Region::kTopBottom:
      return "top_bottom";
    case Region::kLeftRight:
      return "left_right";
    case Region::kFrontBack:
      return "front_back";
    case Region::kInside:
      return "inside";
    case Region::kInsideBottom:
      return "inside_bottom";
  }
  return "?";
}

namespace {
constexpr GainLevel Z = GainLevel::kZero, L = GainLevel::kLow, M = GainLevel::kMedium,
                    H = GainLevel::kHigh;

GainLevel ParseLevel(const std::string& s, const std::string& where) {
  if (s == "0") return Z;
  if (s == "L") return L;
  if (s == "M") return M;
  if (s == "H") return H;
  TP_THROW(where << ": gain level '" << s << "' is not one of 0, L, M, H");
}
}  // namespace

ContactConfig::ContactConfig() {
  // Paper, Table 2: Kx Ky Kz Bx By Bz.
  table[static_cast<int>(Region::kFree)] = {Z, Z, Z, Z, Z, Z};
  table[static_cast<int>(Region::kTopBottom)] = {Z, Z, H, Z, Z, M};
  table[static_cast<int>(Region::kLeftRight)] = {Z, H, Z, Z, M, Z};
  table[static_cast<int>(Region::kFrontBack)] = {H, Z, Z, M, Z, Z};
  table[static_cast<int>(Region::kInside)] = {Z, H, H, L, H, H};
  table[static_cast<int>(Region::kInsideBottom)] = {H, H, H, L, H, H};
}

void ContactConfig::Check(const std::string& context) const {
  for (int i = 0; i < 4; ++i) {
    TP_THROW_UNLESS(
        std::isfinite(stiffness[i]) && stiffness[i] >= 0,
        context << ": stiffness level " << i << " = " << stiffness[i] << " must be >= 0");
    TP_THROW_UNLESS(std::isfinite(damping[i]) && damping[i] >= 0,
                    context << ": damping level " << i << " = " << damping[i] << " must be >= 0");
  }
  TP_THROW_UNLESS(stiffness[0] == 0 && damping[0] == 0, context << ": level 0 must be zero");
  TP_THROW_UNLESS(laptop_size.allFinite() && laptop_size.minCoeff() > 0,
                  context << ": laptop_size must be positive");
  const Eigen::Matrix3d& R = station_from_task;
  TP_THROW_UNLESS(
      R.allFinite() &&
          (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9 &&
          std::abs(R.determinant() - 1) < 1e-9,
      context << ": station_from_task is not a rotation");
  TP_THROW_UNLESS(slot_min_in_task.allFinite() && slot_max_in_task.allFinite() &&
                      (slot_max_in_task - slot_min_in_task).minCoeff() >= 0,
                  context << ": slot_min must be <= slot_max");
  TP_THROW_UNLESS(
      std::isfinite(max_substep) && max_substep > 0 && max_substep <= 0.5 * laptop_size.minCoeff(),
      context << ": max_substep = " << max_substep << " must be in (0, "
              << 0.5 * laptop_size.minCoeff() << "] (half the laptop's smallest side)");
  TP_THROW_UNLESS(bisection_iterations >= 1 && bisection_iterations <= 30,
                  context << ": bisection_iterations must be in 1..30");
  TP_THROW_UNLESS(std::isfinite(sample_period) && sample_period > 0,
                  context << ": sample_period must be > 0");
  TP_THROW_UNLESS(std::isfinite(swap_fade_time) && swap_fade_time >= 0 && swap_fade_time <= 10,
                  context << ": swap_fade_time must be in [0, 10] s, got " << swap_fade_time);
  TP_THROW_UNLESS(std::isfinite(swap_fade_min_force) && swap_fade_min_force >= 0,
                  context << ": swap_fade_min_force must be >= 0, got " << swap_fade_min_force);
  TP_THROW_UNLESS(max_hit_triangles >= 1 && max_hit_triangles <= 64,
                  context << ": max_hit_triangles must be in [1, 64], got " << max_hit_triangles);
}

namespace {
ContactConfig FromReader(const YamlReader& r, const std::string& name) {
  const YamlNode root = YamlNode::Root(r);
  ContactConfig c;
  const YamlNode lv = root.Required("levels");
  const char* names[3] = {"low", "medium", "high"};
  for (int i = 0; i < 3; ++i) {
    const YamlNode l = lv.Required(names[i]);
    c.stiffness[i + 1] = l.GetDouble("stiffness");
    c.damping[i + 1] = l.GetDouble("damping");
  }
  if (root.Has("table")) {
    const YamlNode t = root["table"];
    for (int r = 0; r < kNumRegions; ++r) {
      const std::string rn = RegionName(static_cast<Region>(r));
      const YamlNode row = t.Required(rn);
      const std::vector<std::string> s = row.AsStrings();
      TP_THROW_UNLESS(s.size() == 6, row.Location() << ": needs 6 levels (Kx Ky Kz Bx By Bz)");
      for (int k = 0; k < 6; ++k) c.table[r][k] = ParseLevel(s[k], row.Location());
    }
  }
  const YamlNode lap = root.Required("laptop_size");
  const Eigen::MatrixXd ls = lap.AsMatrix(1, 3);
  c.laptop_size = ls.row(0).transpose();
  const Eigen::MatrixXd R = root.Required("station_from_task").AsMatrix(3, 3);
  c.station_from_task = R;
  const YamlNode slot = root.Required("slot_in_task");
  c.slot_min_in_task = slot.Required("min").AsMatrix(1, 3).row(0).transpose();
  c.slot_max_in_task = slot.Required("max").AsMatrix(1, 3).row(0).transpose();
  c.max_substep = root.GetDouble("max_substep", c.max_substep);
  c.bisection_iterations = root.GetInt("bisection_iterations", c.bisection_iterations);
  c.sample_period = root.GetDouble("sample_period", c.sample_period);
  c.swap_fade_time = root.GetDouble("swap_fade_time", c.swap_fade_time);
  c.swap_fade_min_force = root.GetDouble("swap_fade_min_force", c.swap_fade_min_force);
  c.max_hit_triangles = root.GetInt("max_hit_triangles", c.max_hit_triangles);
  c.Check(name);
  return c;
}

}  // namespace

ContactConfig ParseContactConfig(const std::string& text, const std::string& name) {
  return FromReader(YamlReader::FromString(text, name), name);
}

ContactConfig LoadContactConfig(const std::string& path) {
  return FromReader(YamlReader(path), path);
}

PassivityReport EvaluatePassivity(const ContactConfig& c) {
  PassivityReport p;
  p.k_high = c.stiffness[3];
  // The damper used on the axis of a high-stiffness spring: largest over the table's rows with K =
  // H.
  for (const auto& row : c.table)
    for (int a = 0; a < 3; ++a)
      if (row[a] == GainLevel::kHigh)
        p.b_high_axis = std::max(p.b_high_axis, c.damping[static_cast<int>(row[3 + a])]);
  p.k_t_half = 0.5 * p.k_high * c.sample_period;
  p.b_required_passive = p.k_t_half + p.b_high_axis;
  p.b_required_stable = p.k_t_half - p.b_high_axis;
  return p;
}

}  // namespace tp::haptic
