// D, h and c per call for the 4-DOF WAM: RNEA path (what the 1 kHz loop uses) against the
// Jacobian/Christoffel path, in the same run. Pinocchio's C++ headers are not available to this
// build, so the peer is the second in-house implementation.
//   build/bin/wam_model_benchmark [--benchmark_filter=...]
// Reads haptic_ctrl/config/wam4.yaml from the repository (TP_SOURCE_DIR, a compile definition).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "haptic_ctrl/wam_model.h"

namespace {

using tp::haptic::WamMatrix;
using tp::haptic::WamModel;
using tp::haptic::WamVector;

const WamModel& Model() {
  static const WamModel model =
      WamModel::FromYaml(std::string(TP_SOURCE_DIR) + "/haptic_ctrl/config/wam4.yaml");
  return model;
}

std::vector<std::pair<WamVector, WamVector>> States() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  std::vector<std::pair<WamVector, WamVector>> s(256);
  for (auto& [q, qd] : s)
    for (int i = 0; i < 4; ++i) q[i] = u(rng), qd[i] = u(rng);
  return s;
}

// D, h and c together through one of the model's two paths (a member function pointer).
template <void (WamModel::*kPath)(const WamVector&, const WamVector&, WamMatrix*, WamVector*,
                                  WamVector*) const>
void BM_MassCoriolisGravity(benchmark::State& state) {
  const auto s = States();
  WamMatrix D;
  WamVector h, c;
  size_t i = 0;
  for (auto _ : state) {
    const auto& x = s[i++ & 255];
    (Model().*kPath)(x.first, x.second, &D, &h, &c);
    benchmark::DoNotOptimize(D);
    benchmark::DoNotOptimize(h);
    benchmark::DoNotOptimize(c);
  }
}
BENCHMARK_TEMPLATE(BM_MassCoriolisGravity, &WamModel::MassCoriolisGravity)
    ->Name("BM_MassCoriolisGravity_Rnea");
BENCHMARK_TEMPLATE(BM_MassCoriolisGravity, &WamModel::MassCoriolisGravityChristoffel)
    ->Name("BM_MassCoriolisGravity_Christoffel");

void BM_InverseDynamics(benchmark::State& state) {
  const auto s = States();
  size_t i = 0;
  for (auto _ : state) {
    const auto& x = s[i++ & 255];
    benchmark::DoNotOptimize(Model().InverseDynamics(x.first, x.second, x.second));
  }
}
BENCHMARK(BM_InverseDynamics);

}  // namespace

BENCHMARK_MAIN();
