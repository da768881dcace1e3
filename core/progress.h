// Progress reporting for long work (rendering, calibration, replay): one line on stderr that is
// rewritten in place on a terminal and printed at most every `min_interval_s` otherwise.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace tp {

class Progress {
 public:
  // `label` prefixes every line; `total` is the number of steps (0 if unknown).
  Progress(std::string label, int64_t total, bool enabled = true, double min_interval_s = 0.5);
  ~Progress();

  // Marks `done` steps as complete and prints if enough time has passed.
  void Update(int64_t done);
  // Prints the final line with the elapsed time.
  void Finish();

  double ElapsedSeconds() const;

 private:
  void Print(int64_t done, bool final_line);

  std::string label_;
  int64_t total_;
  bool enabled_;
  bool is_tty_;
  bool finished_ = false;
  double min_interval_s_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
  int64_t done_ = 0;
};

}  // namespace tp
