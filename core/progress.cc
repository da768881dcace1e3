#include "core/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace tp {

Progress::Progress(std::string label, int64_t total, bool enabled, double min_interval_s)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      is_tty_(isatty(STDERR_FILENO) != 0),
      min_interval_s_(min_interval_s),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

Progress::~Progress() {
  if (!finished_) Finish();
}

double Progress::ElapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::Update(int64_t done) {
  done_ = done;
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  const double interval = is_tty_ ? 0.1 : min_interval_s_;
  if (std::chrono::duration<double>(now - last_print_).count() < interval) return;
  last_print_ = now;
  Print(done, false);
}

void Progress::Finish() {
  if (finished_) return;
  finished_ = true;
  if (enabled_) Print(total_ > 0 ? total_ : done_, true);
}

void Progress::Print(int64_t done, bool final_line) {
  const double elapsed = ElapsedSeconds();
  if (total_ > 0) {
    const double frac = static_cast<double>(done) / static_cast<double>(total_);
    const double eta = frac > 0 ? elapsed * (1.0 - frac) / frac : 0.0;
    std::fprintf(stderr, "%s[%s] %lld/%lld (%.0f%%) %.1fs elapsed%s", is_tty_ ? "\r" : "",
                 label_.c_str(), static_cast<long long>(done), static_cast<long long>(total_),
                 100.0 * frac, elapsed,
                 final_line ? "" : (" eta " + std::to_string(std::lround(eta)) + "s").c_str());
  } else {
    std::fprintf(stderr, "%s[%s] %lld done %.1fs elapsed", is_tty_ ? "\r" : "", label_.c_str(),
                 static_cast<long long>(done), elapsed);
  }
  std::fprintf(stderr, "%s", (final_line || !is_tty_) ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace tp
