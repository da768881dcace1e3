#include "sim/free_space_residual.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <vector>

#include "core/check.h"
#include "haptic_ctrl/haptic_device.h"

namespace tp::sim {

using haptic::DeviceState;
using haptic::HapticController;
using haptic::StepOutput;
using haptic::WamMatrix;
using Vec3 = Eigen::Vector3d;

HapticControllerConfig FreeSpaceControllerConfig() {
  HapticControllerConfig c;
  c.null_kd = 0.3;
  return c;
}

UserHandConfig FirmGrip() {
  UserHandConfig h;
  h.stiffness = 2000.0;
  h.damping = 40.0;
  return h;
}

void FreeSpaceResidualOptions::Check() const {
  plant.Check();
  controller.Check("FreeSpaceResidualOptions.controller");
  hand.Check();
  TP_THROW_UNLESS(start_in_station.allFinite(),
                  "FreeSpaceResidualOptions.start_in_station is not finite");
  TP_THROW_UNLESS(std::isfinite(path_scale) && path_scale > 0 && path_scale <= 2,
                  "FreeSpaceResidualOptions.path_scale = " << path_scale << ": must be in (0, 2]");
  TP_THROW_UNLESS(std::isfinite(settle_s) && settle_s >= 0 && settle_s <= 60,
                  "FreeSpaceResidualOptions.settle_s = " << settle_s << ": must be in [0, 60] s");
}

FreeSpaceResidual MeasureFreeSpaceResidual(const WamModel& nominal, const Compensation& comp,
                                           const FreeSpaceResidualOptions& opt) {
  opt.Check();
  HapticControllerConfig cfg = opt.controller;
  cfg.contact = false;
  HapticController ctl(nominal, comp, cfg);
  SimulatedWamDevice dev(nominal, opt.plant);
  const Rigid3d rs = RobotFromStation();
  const Vec3 start = rs * opt.start_in_station;
  std::vector<HandWaypoint> path;
  if (opt.settle_s > 0) path.push_back({start, opt.settle_s, "settle"});
  for (const HandWaypoint& w : FreeSpacePath(start, opt.path_scale)) path.push_back(w);
  UserHand hand(opt.hand, start, path);
  dev.Reset(haptic::SolveToolPosition(nominal, start, WamVector(0.0, 0.6, 0.0, 1.6)));
  dev.SetHand(&hand);

  const WamModel& truth = dev.sim().true_model();
  const double T = 1.0 / cfg.rate_hz, h = 1e-4;
  const int substeps = 10;
  const double kh = opt.hand.stiffness, bh = opt.hand.damping;
  const long n = std::lround(hand.duration() / T);
  std::vector<double> force, ideal;
  force.reserve(n);
  ideal.reserve(n);
  FreeSpaceResidual r;
  DeviceState s;
  Vec3 e = Vec3::Zero(), ed = Vec3::Zero();  // the ideal arm's lag behind the hand, and its rate
  for (long k = 0; k < n; ++k) {
    s.t = k * T;
    ctl.SetStationPose(rs, s.t);
    dev.Read(&s.q, &s.qd);
    const StepOutput& o = ctl.Step(s);
    dev.Write(o.tau);
    dev.Advance(T);
    // The ideal arm over the same tick: Lambda e'' + Bh e' + Kh e = Lambda a_hand, Lambda^-1 = Jv
    // D^-1 Jv^T at the arm's pose at the start of the tick (semi-implicit Euler, T / 10 steps).
    const Eigen::Matrix<double, 3, kWamDof> Jv = truth.Jacobian(s.q).topRows<3>();
    const Eigen::Matrix3d lambda_inv =
        Jv * truth.MassMatrix(s.q).llt().solve(Jv.transpose().eval());
    for (int i = 0; i < substeps; ++i) {
      const double ti = s.t + (i + 0.5) * T / substeps;
      Vec3 x, v0, v1;
      hand.Target(ti - h, &x, &v0);
      hand.Target(ti + h, &x, &v1);
      const Vec3 a = (v1 - v0) / (2 * h);  // the path's acceleration (its velocity is C^1)
      ed += (T / substeps) * (a - lambda_inv * (kh * e + bh * ed));
      e += (T / substeps) * ed;
      r.peak_hand_accel = std::max(r.peak_hand_accel, a.norm());
    }
    const double t = (k + 1) * T;  // the sensor's time: the end of the tick
    Vec3 x, v;
    hand.Target(t, &x, &v);
    r.peak_hand_speed = std::max(r.peak_hand_speed, v.norm());
    if (t <= opt.settle_s) continue;
    force.push_back(dev.sensor().force_in_robot.norm());
    ideal.push_back((kh * e + bh * ed).norm());
  }
  r.force_N = Summarize(force);
  r.rms_N = Rms(force);
  r.ideal_arm_force_N = Summarize(ideal);
  r.faults = ctl.faults();
  r.ticks = static_cast<long>(force.size());
  return r;
}

Json ToJson(const FreeSpaceResidual& r) {
  Json j;
  j["force_N"] = tp::ToJson(r.force_N);
  j["rms_N"] = r.rms_N;
  j["ideal_arm_force_N"] = tp::ToJson(r.ideal_arm_force_N);
  j["peak_hand_speed_m_s"] = r.peak_hand_speed;
  j["peak_hand_accel_m_s2"] = r.peak_hand_accel;
  j["faults"] = haptic::FaultNames(r.faults);
  j["ticks"] = r.ticks;
  return j;
}

}  // namespace tp::sim
