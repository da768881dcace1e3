#include "haptic_ctrl/delayed_coupling.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"

namespace tp::haptic {

void DelayedCouplingOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(stiffness) && stiffness >= 0,
                  "delayed coupling option 'stiffness' = " << stiffness << ": must be >= 0 N/m");
  TP_THROW_UNLESS(std::isfinite(damping) && damping >= 0,
                  "delayed coupling option 'damping' = " << damping << ": must be >= 0 N s/m");
  TP_THROW_UNLESS(
      std::isfinite(wave_impedance) && wave_impedance > 0,
      "delayed coupling option 'wave_impedance' = " << wave_impedance << ": must be > 0 N s/m");
  TP_THROW_UNLESS(std::isfinite(tick_s) && tick_s > 0 && tick_s <= 0.1,
                  "delayed coupling option 'tick_s' = " << tick_s << ": must lie in (0, 0.1] s");
  TP_THROW_UNLESS(
      std::isfinite(wave_filter_hz) && wave_filter_hz >= 0,
      "delayed coupling option 'wave_filter_hz' = " << wave_filter_hz << ": must be >= 0 Hz");
}

namespace {
// First-order low-pass gain per tick; 1 (pass-through) for no filter.
double FilterAlpha(const DelayedCouplingOptions& o) {
  if (o.wave_filter_hz <= 0) return 1.0;
  return 1.0 - std::exp(-2.0 * M_PI * o.wave_filter_hz * o.tick_s);
}
}  // namespace

void DelayLine::Configure(int delay_ticks, double initial) {
  TP_THROW_UNLESS(
      delay_ticks >= 0 && delay_ticks <= kMaxTicks,
      "delay line: delay of " << delay_ticks << " ticks: must lie in [0, " << kMaxTicks << "]");
  buffer_.assign(static_cast<size_t>(delay_ticks), initial);
  head_ = 0;
}

double DelayLine::Step(double sent) noexcept {
  if (buffer_.empty()) return sent;
  const double out = buffer_[head_];
  buffer_[head_] = sent;
  head_ = head_ + 1 == buffer_.size() ? 0 : head_ + 1;
  return out;
}

WavePortA::WavePortA(const DelayedCouplingOptions& options) {
  options.Check();
  b_ = options.wave_impedance;
  sqrt_2b_ = std::sqrt(2.0 * b_);
  alpha_ = FilterAlpha(options);
}

double WavePortA::Step(double xdot_a, double v_in, double* u_out) noexcept {
  v_filtered_ += alpha_ * (v_in - v_filtered_);
  const double v = v_filtered_;
  const double f_a = b_ * xdot_a - sqrt_2b_ * v;  // A's push into the channel
  *u_out = sqrt_2b_ * xdot_a - v;
  return -f_a;
}

WavePortB::WavePortB(const DelayedCouplingOptions& options, double proxy_x0)
    : o_(options), x_p_(proxy_x0) {
  o_.Check();
  TP_THROW_UNLESS(std::isfinite(proxy_x0),
                  "wave port B: proxy start " << proxy_x0 << " is not finite");
  sqrt_2b_ = std::sqrt(2.0 * o_.wave_impedance);
  alpha_ = FilterAlpha(o_);
}

double WavePortB::Step(double u_raw, double x_b, double xdot_b, double* v_out) noexcept {
  u_filtered_ += alpha_ * (u_raw - u_filtered_);
  const double u_in = u_filtered_;
  const double b = o_.wave_impedance;
  const double p = x_p_ - x_b;
  double f = 0.0;
  if (p > 0.0) {
    // The damping term uses this tick's proxy velocity, which depends on f: solved in closed form.
    f = (o_.stiffness * p + o_.damping * (sqrt_2b_ * u_in / b - xdot_b)) / (1.0 + o_.damping / b);
    f = std::max(0.0, f);
  }
  const double xdot_p = (sqrt_2b_ * u_in - f) / b;
  *v_out = u_in - sqrt_2b_ / b * f;  // sqrt(2/b) f
  x_p_ += xdot_p * o_.tick_s;
  return f;
}

DirectCouplingEnd::DirectCouplingEnd(const DelayedCouplingOptions& options) : o_(options) {
  o_.Check();
}

double DirectCouplingEnd::Step(double x_a, double xdot_a, double x_b,
                               double xdot_b) const noexcept {
  const double p = x_a - x_b;
  if (p <= 0.0) return 0.0;
  return std::max(0.0, o_.stiffness * p + o_.damping * (xdot_a - xdot_b));
}

}  // namespace tp::haptic
