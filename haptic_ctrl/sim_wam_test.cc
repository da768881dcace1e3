#include "haptic_ctrl/sim_wam.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/check.h"
#include "core/test_support.h"
#include "sim/simulated_wam_device.h"

namespace tp::haptic {
namespace {

const WamModel& Nominal() {
  static const WamModel m =
      WamModel::FromYaml(std::string(TP_SOURCE_DIR) + "/haptic_ctrl/config/wam4.yaml");
  return m;
}

double EnergyDrift(SimIntegrator integ) {
  SimWamConfig c;
  c.friction = {FrictionParams{0, 0, 0.05}, FrictionParams{0, 0, 0.05}, FrictionParams{0, 0, 0.05},
                FrictionParams{0, 0, 0.05}};
  c.integrator = integ;
  SimWam sim(Nominal(), c);
  sim.Reset(WamVector(0.2, 0.5, -0.3, 1.2), WamVector(0.5, -0.4, 0.8, 1.0));
  const double e0 = sim.Energy();
  double worst = 0.0;
  for (int k = 0; k < 5000; ++k) {  // 1 s at 5 kHz
    sim.Step(WamVector::Zero(), 2e-4);
    worst = std::max(worst, std::abs(sim.Energy() - e0));
  }
  return worst;
}

TEST(SimWamTest, Rk4ConservesEnergyWithoutFrictionOrTorque) {
  // Gravity on, arm swinging freely (it falls; |V| changes by tens of J). RK4's local error is
  // O(dt^5); measured max drift 1.9e-10 J; bound 1e-6 J.
  const double drift = EnergyDrift(SimIntegrator::kRk4);
  std::printf("RK4 max |E - E0| over 1 s: %.3e J\n", drift);
  EXPECT_LT(drift, 1e-6);
  // Symplectic Euler: bounded O(dt) oscillation of energy (measured 0.12 J of ~20 J swings).
  const double drift_euler = EnergyDrift(SimIntegrator::kSemiImplicitEuler);
  std::printf("semi-implicit Euler max |E - E0| over 1 s: %.3e J\n", drift_euler);
  EXPECT_LT(drift_euler, 0.5);  // measured 0.12 J
}

TEST(SimWamTest, FrictionDissipates) {
  SimWamConfig c;
  c.gravity = false;
  c.friction = {FrictionParams{0.2, 0.5, 0.05}, FrictionParams{0.2, 0.5, 0.05},
                FrictionParams{0.1, 0.2, 0.05}, FrictionParams{0.05, 0.1, 0.05}};
  SimWam sim(Nominal(), c);
  sim.Reset(WamVector(0.2, 0.5, -0.3, 1.2), WamVector(0.5, -0.4, 0.8, 1.0));
  double e = sim.Energy();
  for (int k = 0; k < 2000; ++k) {
    sim.Step(WamVector::Zero(), 2e-4);
    const double en = sim.Energy();
    EXPECT_LE(en, e + 1e-9);
    e = en;
  }
}

TEST(SimWamTest, PerturbationIsSeededAndBounded) {
  const WamParams a = PerturbParams(Nominal().params(), 0.1, 0.2, 5);
  const WamParams b = PerturbParams(Nominal().params(), 0.1, 0.2, 5);
  for (int i = 0; i < kWamDof; ++i) {
    EXPECT_EQ(a.joints[i].mass, b.joints[i].mass);
    const double m0 = Nominal().params().joints[i].mass;
    EXPECT_LE(std::abs(a.joints[i].mass - m0), 0.1 * m0 + 1e-12);
  }
}

TEST(SimWamTest, HookAndBadInput) {
  SimWamConfig c;
  c.gravity = false;
  SimWam sim(Nominal(), c);
  sim.Reset(WamVector(0, 0.5, 0, 1.0));
  sim.SetExternalTorque(
      [](double, const WamVector&, const WamVector&) { return WamVector(1, 0, 0, 0); });
  sim.Step(WamVector::Zero(), 2e-4);
  EXPECT_GT(sim.qd()[0], 0.0);
  EXPECT_THROW(sim.Step(WamVector::Zero(), 0.0), InputError);
  SimWamConfig bad;
  bad.mass_rel = 2.0;
  EXPECT_THROW(SimWam(Nominal(), bad), InputError);
  bad = SimWamConfig();
  bad.friction[2].band = -1;
  EXPECT_THROW(SimWam(Nominal(), bad), InputError);
}

// SimWamConfig and the simulation layer's configs (sim/ has no test binary of its own).
TEST(OptionsCheckTest, SimConfigsNameTheField) {
  using ::testing::HasSubstr;
  EXPECT_NO_THROW(SimWamConfig().Check());
  EXPECT_NO_THROW(sim::UserHandConfig().Check());
  EXPECT_NO_THROW(sim::SimulatedWamDeviceConfig().Check());

  SimWamConfig w;
  w.mass_rel = 0.95;
  EXPECT_THAT(InputErrorMessage([&] { w.Check(); }), HasSubstr("SimWamConfig.mass_rel = 0.95"));
  w = {};
  w.com_rel = NAN;
  EXPECT_THAT(InputErrorMessage([&] { w.Check(); }), HasSubstr("SimWamConfig.com_rel"));
  w = {};
  w.torque_noise_std = -1;
  EXPECT_THAT(InputErrorMessage([&] { SimWam s(Nominal(), w); }),
              HasSubstr("SimWamConfig.torque_noise_std = -1"));

  sim::UserHandConfig h;
  h.stiffness = -1;
  EXPECT_THAT(InputErrorMessage([&] { h.Check(); }), HasSubstr("UserHandConfig.stiffness = -1"));
  h = {};
  h.damping = NAN;
  EXPECT_THAT(InputErrorMessage([&] { h.Check(); }), HasSubstr("UserHandConfig.damping"));
  h = {};
  h.handle_in_tool.x() = NAN;
  EXPECT_THAT(InputErrorMessage([&] { h.Check(); }), HasSubstr("UserHandConfig.handle_in_tool"));
  h = {};
  h.sensor_noise_torque = -0.1;
  EXPECT_THAT(InputErrorMessage([&] { sim::UserHand u(h, Eigen::Vector3d::Zero(), {{}}); }),
              HasSubstr("UserHandConfig.sensor_noise_torque"));

  sim::SimulatedWamDeviceConfig d;
  d.sim_dt = 0;
  EXPECT_THAT(InputErrorMessage([&] { d.Check(); }),
              HasSubstr("SimulatedWamDeviceConfig.sim_dt = 0"));
  d = {};
  d.wam.mass_rel = -0.1;
  EXPECT_THAT(InputErrorMessage([&] { d.Check(); }), HasSubstr("SimWamConfig.mass_rel"));
  d = {};
  d.ripple_config.pole_pairs = 0;
  EXPECT_THAT(InputErrorMessage([&] { sim::SimulatedWamDevice dev(Nominal(), d); }),
              HasSubstr("MotorRippleConfig.pole_pairs = 0"));
}

}  // namespace
}  // namespace tp::haptic
