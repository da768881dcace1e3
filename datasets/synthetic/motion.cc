#include "datasets/synthetic/motion.h"

#include <cmath>
#include <random>

#include "core/check.h"
#include "core/yaml.h"

namespace tp {
namespace {

Eigen::Vector3d SumSines(const std::vector<SineTerm>& terms, double t) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  for (const SineTerm& term : terms) {
    for (int i = 0; i < 3; ++i)
      s[i] += term.amplitude[i] * std::sin(2 * M_PI * term.frequency_hz * t + term.phase[i]);
  }
  return s;
}

Eigen::Vector3d Vec3(const YamlNode& node) {
  const Eigen::MatrixXd m = node.AsMatrix(1, 3);
  return Eigen::Vector3d(m(0, 0), m(0, 1), m(0, 2));
}

// terms: [{amplitude: [..], frequency: f, phase: [..]}] ; missing phase -> from the seed.
std::vector<SineTerm> ParseTerms(const YamlNode& list, double amplitude_scale, std::mt19937* rng) {
  std::vector<SineTerm> out;
  if (list.node.empty() || list.node.isNone()) return out;
  TP_THROW_UNLESS(list.IsSeq(), list.Location() << ": expected a list of {amplitude, frequency}");
  std::uniform_real_distribution<double> phase(0, 2 * M_PI);
  for (int i = 0; i < list.size(); ++i) {
    const YamlNode n = list.At(i);
    SineTerm term;
    term.amplitude = Vec3(n.Required("amplitude")) * amplitude_scale;
    term.frequency_hz = n.GetDouble("frequency");
    TP_THROW_UNLESS(term.frequency_hz >= 0, n["frequency"].Location() << ": must be >= 0");
    if (n.Has("phase")) {
      term.phase = Vec3(n["phase"]);
    } else {
      for (int k = 0; k < 3; ++k) term.phase[k] = phase(*rng);
    }
    out.push_back(term);
  }
  return out;
}

}  // namespace

Eigen::Quaterniond QuaternionFromRpy(double roll, double pitch, double yaw) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
}

Rigid3d ParsePose(const YamlNode& node) {
  if (node.node.empty() || node.node.isNone()) return Rigid3d();
  if (node.Has("matrix"))
    return RigidFromMatrix(node["matrix"].AsMatrix(3, 4), node["matrix"].Location());
  Rigid3d pose;
  if (node.Has("translation")) pose.translation = Vec3(node["translation"]);
  if (node.Has("rpy_deg")) {
    const Eigen::Vector3d rpy = Vec3(node["rpy_deg"]) * (M_PI / 180.0);
    pose.rotation = QuaternionFromRpy(rpy[0], rpy[1], rpy[2]);
  }
  return pose;
}

Motion ParseMotion(const YamlNode& node, const Rigid3d& base) {
  Motion m;
  m.pose = base;
  if (node.node.empty() || node.node.isNone()) return m;
  std::mt19937 rng(static_cast<uint32_t>(node.GetInt("seed", 1)));
  const std::string type = node.GetString("type");
  if (type == "static") {
    m.type = Motion::Type::kStatic;
  } else if (type == "sinusoid") {
    m.type = Motion::Type::kSinusoid;
    m.translation_terms = ParseTerms(node["translation"], 1.0, &rng);
    m.rotation_terms = ParseTerms(node["rotation_deg"], M_PI / 180.0, &rng);
  } else if (type == "keyframes") {
    m.type = Motion::Type::kKeyframes;
    const YamlNode keys = node.Required("keys");
    TP_THROW_UNLESS(keys.IsSeq() && keys.size() >= 1, keys.Location()
                                                          << ": needs at least one key");
    for (int i = 0; i < keys.size(); ++i) {
      Keyframe k;
      k.t = keys.At(i).GetDouble("t");
      k.pose = base * ParsePose(keys.At(i));
      TP_THROW_UNLESS(m.keys.empty() || k.t > m.keys.back().t, keys.At(i)["t"].Location()
                                                                   << ": key times must increase");
      m.keys.push_back(k);
    }
  } else if (type == "look_at") {
    m.type = Motion::Type::kLookAt;
    m.look_at_frame = node.GetString("frame");
    m.eye = Vec3(node.Required("eye"));
    if (node.Has("target_offset")) m.target_offset = Vec3(node["target_offset"]);
    if (node.Has("up")) m.up = Vec3(node["up"]);
    m.translation_terms = ParseTerms(node["eye_motion"], 1.0, &rng);
    m.target_terms = ParseTerms(node["target_motion"], 1.0, &rng);
  } else {
    TP_THROW(node["type"].Location()
             << ": unknown motion type '" << type << "' (static, sinusoid, keyframes, look_at)");
  }
  return m;
}

Eigen::Vector3d Motion::TargetOffset(double t) const {
  return target_offset + SumSines(target_terms, t);
}

Rigid3d Motion::Evaluate(double t, const Eigen::Vector3d& target_in_parent) const {
  switch (type) {
    case Type::kStatic:
    case Type::kExternal:
      return pose;
    case Type::kSinusoid: {
      const Eigen::Vector3d dt = SumSines(translation_terms, t);
      const Eigen::Vector3d rpy = SumSines(rotation_terms, t);
      return pose * Rigid3d(QuaternionFromRpy(rpy[0], rpy[1], rpy[2]), dt);
    }
    case Type::kKeyframes: {
      if (t <= keys.front().t) return keys.front().pose;
      if (t >= keys.back().t) return keys.back().pose;
      size_t i = 1;
      while (keys[i].t < t) ++i;
      const Keyframe& a = keys[i - 1];
      const Keyframe& b = keys[i];
      double s = (t - a.t) / (b.t - a.t);
      s = s * s * (3 - 2 * s);
      return Rigid3d(a.pose.rotation.slerp(s, b.pose.rotation),
                     a.pose.translation + s * (b.pose.translation - a.pose.translation));
    }
    case Type::kLookAt: {
      const Eigen::Vector3d eye_now = eye + SumSines(translation_terms, t);
      return LookAt(eye_now, target_in_parent, up);
    }
  }
  return pose;
}

}  // namespace tp
