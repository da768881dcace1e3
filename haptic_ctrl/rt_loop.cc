#include "haptic_ctrl/rt_loop.h"

#include <time.h>

#include <cmath>

namespace tp::haptic {

double RunningStats::stddev() const noexcept { return n > 1 ? std::sqrt(m2 / (n - 1)) : 0.0; }

RtLoop::RtLoop(HapticController* controller, HapticDevice* device)
    : controller_(controller), device_(device), period_(1.0 / controller->config().rate_hz) {}

double RtLoop::MonotonicSeconds() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

void RtLoop::Tick(double t, LoopStats* stats) noexcept {
  state_.t = t;
  if (!device_->Read(&state_.q, &state_.qd)) ++stats->read_failures;
  const StepOutput& out = controller_->Step(state_);
  if (!device_->Write(out.tau)) ++stats->write_failures;
  if (observer_) observer_(state_, out);
  ++stats->ticks;
}

namespace {
void AddNs(timespec* ts, long ns) {
  ts->tv_nsec += ns;
  while (ts->tv_nsec >= 1000000000L) {
    ts->tv_nsec -= 1000000000L;
    ++ts->tv_sec;
  }
}
double Sec(const timespec& ts) {
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

LoopStats RtLoop::Run(long ticks, double clock_offset) {
  LoopStats stats;
  stop_.store(false, std::memory_order_release);
  const long period_ns = std::lround(period_ * 1e9);
  timespec deadline;
  clock_gettime(CLOCK_MONOTONIC, &deadline);
  double last_start = -1;
  for (long k = 0; (ticks <= 0 || k < ticks) && !stop_.load(std::memory_order_acquire); ++k) {
    const double start = MonotonicSeconds();
    if (last_start >= 0) {
      stats.period.Add(start - last_start);
      if (start - Sec(deadline) > period_) ++stats.overruns;  // woke a whole period late
    }
    last_start = start;
    Tick(start + clock_offset, &stats);
    const double compute = MonotonicSeconds() - start;  // read + Step + write
    stats.compute.Add(compute);
    if (compute > period_) ++stats.overruns;
    device_->Advance(
        period_);  // simulated device: the period passes in simulation (hardware: no-op)
    AddNs(&deadline, period_ns);
    timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    if (Sec(now) > Sec(deadline)) {
      deadline = now;  // late: re-base, no catch-up burst
      continue;
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr) != 0) {
    }
  }
  return stats;
}

LoopStats RtLoop::RunSimulated(long ticks, double t0) {
  LoopStats stats;
  for (long k = 0; k < ticks; ++k) {
    const double start = MonotonicSeconds();
    Tick(t0 + k * period_, &stats);
    stats.compute.Add(MonotonicSeconds() - start);
    device_->Advance(period_);
    stats.period.Add(period_);
  }
  return stats;
}

}  // namespace tp::haptic
