// The contact configuration (paper Sec. 3.2, Table 2): gain levels, the per-region gain table, the
// laptop's size, the task frame and the slot volume, read from config/contact.yaml, and the
// passivity bounds of the chosen gains. How the renderer uses them: haptic_ctrl/contact.h.
//
// Gain levels H, M, L are numbers in the config (config/contact.yaml); the table is the paper's.
//
// PASSIVITY. A sampled virtual wall K with virtual damper B on a device with physical damping b is
// passive if b > K T / 2 + |B| (Colgate & Schenkel 1997); treating the zero-order hold as a
// negative damping -K T / 2, the coupled system stays stable while b + B > K T / 2 (Gillespie &
// Cutkosky 1996). PassivityReport evaluates both for the configured levels; the eval tool shows
// stability in simulation (tp_eval_haptics, section stability).
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>

namespace tp::haptic {

enum class Region : int { kFree = 0, kTopBottom, kLeftRight, kFrontBack, kInside, kInsideBottom };
constexpr int kNumRegions = 6;
const char* RegionName(Region r);
enum class GainLevel : int { kZero = 0, kLow, kMedium, kHigh };

struct ContactConfig {
  // Gain levels (Table 2's H, M, L): stiffness N/m, damping N s/m, each >= 0.
  std::array<double, 4> stiffness{0.0, 500.0, 1000.0, 2500.0};  // indexed by GainLevel
  std::array<double, 4> damping{0.0, 2.0, 6.0, 10.0};
  // Table 2: per region, Kx Ky Kz Bx By Bz as levels. Default = the paper's table.
  std::array<std::array<GainLevel, 6>, kNumRegions> table{};
  Eigen::Vector3d laptop_size{0.30, 0.22, 0.025};                        // m, station axes
  Eigen::Matrix3d station_from_task = Eigen::Matrix3d::Identity();       // rotation
  Eigen::Vector3d slot_min_in_task{0, 0, 0}, slot_max_in_task{0, 0, 0};  // "inside" volume of x
  double max_substep = 0.005;     // m, <= laptop's smallest side / 2
  int bisection_iterations = 10;  // 1..30
  double sample_period = 1e-3;    // s, the loop period (PassivityReport, swap_fade_time)
  // A model swap that changes the force by more than swap_fade_min_force (a surface from received
  // points vanished, or appeared, under a device in contact) blends from the old force to the new
  // one over swap_fade_time instead of in one tick; 0 = off. >= 0 each.
  double swap_fade_time = 0.5;       // s
  double swap_fade_min_force = 0.5;  // N
  // Triangles a constraint query collects (BoxProbe::set_hit_capacity, 1..BoxProbe::kMaxHits):
  // 8 = the first 8 FCL's traversal finds (the docking default; see contact.cc); kMaxHits = the 8
  // of lowest global index among up to 64, identical for a model and any split of it into pieces.
  int max_hit_triangles = 8;

  ContactConfig();  // fills `table` with the paper's Table 2
  // Throws tp::InputError (prefixed by `context`) for a negative or non-finite gain, a
  // non-rotation, a bad laptop size, slot_min > slot_max, max_substep outside (0, smallest side /
  // 2], bad iterations.
  void Check(const std::string& context) const;
};

// Reads config/contact.yaml (see that file for the fields). Missing optional fields keep the
// defaults.
ContactConfig LoadContactConfig(const std::string& path);
ContactConfig ParseContactConfig(const std::string& yaml_text, const std::string& name);

struct PassivityReport {
  double k_high = 0, b_high_axis = 0, k_t_half = 0;  // K_H, B on the same axis, K_H T / 2
  // b_required_passive = K T/2 + B (Colgate), b_required_stable = K T/2 - B (Gillespie-Cutkosky)
  double b_required_passive = 0, b_required_stable = 0;
};
PassivityReport EvaluatePassivity(const ContactConfig& c);

}  // namespace tp::haptic
