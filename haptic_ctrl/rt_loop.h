// The real-time loop around HapticController: read the device, Step, write the torque, sleep to the
// next absolute deadline (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)), so that jitter does not
// accumulate. A late tick is counted as an overrun and the next deadline is re-based on now (no
// burst of catch-up ticks).
//
// Statistics (LoopStats, Welford running mean/variance, no allocation): period (time between the
// starts of consecutive ticks) and compute time (read + Step + write), min/mean/max/std in
// seconds, overruns (compute longer than the period, or a tick starting later than its deadline
// plus one period), ticks.
//
// Threading: Run() blocks the calling thread until `ticks` ticks have run or Stop() is called from
// another thread (the local station runs it in its own thread). RunSimulated() runs the same tick
// without sleeping and advances the simulated device by the period (simulated time = ticks *
// period): what the tests and the evaluation use.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>

#include "haptic_ctrl/haptic_controller.h"
#include "haptic_ctrl/haptic_device.h"

namespace tp::haptic {

struct RunningStats {
  long n = 0;
  double min = std::numeric_limits<double>::infinity(),
         max = -std::numeric_limits<double>::infinity();
  double mean = 0.0, m2 = 0.0;
  void Add(double x) noexcept {
    ++n;
    min = x < min ? x : min;
    max = x > max ? x : max;
    const double d = x - mean;
    mean += d / n;
    m2 += d * (x - mean);
  }
  double stddev() const noexcept;
};

struct LoopStats {
  RunningStats period, compute;  // s
  long ticks = 0, overruns = 0, write_failures = 0, read_failures = 0;
};

class RtLoop {
 public:
  // Called after every tick with the output (on the loop's thread; must not block or allocate).
  using Observer = std::function<void(const DeviceState&, const StepOutput&)>;
  // Neither is owned; both must outlive the loop.
  RtLoop(HapticController* controller, HapticDevice* device);

  // Real time: ticks at controller->config().rate_hz until `ticks` (<= 0: until Stop()).
  // `clock_offset` is added to CLOCK_MONOTONIC seconds to form DeviceState::t.
  LoopStats Run(long ticks, double clock_offset = 0.0);
  // Simulated time: starts at t0, advances the device by the period every tick; no sleeping.
  LoopStats RunSimulated(long ticks, double t0 = 0.0);
  void Stop() { stop_.store(true, std::memory_order_release); }
  void SetObserver(Observer f) { observer_ = std::move(f); }
  double period() const { return period_; }
  static double MonotonicSeconds() noexcept;

 private:
  void Tick(double t, LoopStats* stats) noexcept;

  HapticController* controller_;
  HapticDevice* device_;
  double period_;
  std::atomic<bool> stop_{false};
  Observer observer_;
  DeviceState state_;
};

}  // namespace tp::haptic
