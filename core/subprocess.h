// A child process for tests and benchmark programs that run the project's binaries (or peers such
// as ddsperf): started with posix_spawn, its output optionally sent to files, stopped politely or
// killed, and always reaped. The one launcher of the project (tests, tp_bench_transport).
//
//   tp::Subprocess node({tp_acquire, "--dataset", dir}, {.stdout_path = log, .merge_stderr =
//   true});
//   ...
//   const tp::ExitStatus st = node.Terminate();   // SIGTERM, then SIGKILL after the grace period
//   EXPECT_TRUE(st.exited && st.code == 0);
//
// Not for the real-time loop (it allocates and may block in Wait).
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace tp {

struct SubprocessOptions {
  std::string stdout_path;    // "" = inherit the parent's standard output
  std::string stderr_path;    // "" = inherit (or follow stdout when merge_stderr)
  bool merge_stderr = false;  // standard error to the same place as standard output
  bool search_path = true;    // look argv[0] up in PATH when it has no '/'
  // Throws tp::InputError naming the field: stderr_path and merge_stderr together.
  void Check() const;
};

// How a child ended: exited with `code`, or was killed by `signal`.
struct ExitStatus {
  bool exited = false;
  int code = -1;
  int signal = 0;
  static ExitStatus FromWaitStatus(int status);
  std::string ToString() const;  // "exit 3", "signal 9 (Killed)"
};

class Subprocess {
 public:
  // Starts argv[0] with `argv`. Throws tp::InputError naming the program and the reason when it
  // cannot be started (no such file, not executable, an output file that cannot be opened).
  explicit Subprocess(const std::vector<std::string>& argv, const SubprocessOptions& options = {});
  Subprocess(Subprocess&& other) noexcept;
  Subprocess& operator=(Subprocess&& other) noexcept;
  Subprocess(const Subprocess&) = delete;
  Subprocess& operator=(const Subprocess&) = delete;
  // Kills (SIGKILL) and reaps a child still running.
  ~Subprocess();

  pid_t pid() const { return pid_; }
  // True until the child has been reaped (by Wait, TryWait, Terminate or Kill).
  bool running() const { return pid_ > 0; }
  void Signal(int sig) const;
  // Blocks until the child ends. A child already reaped returns its recorded status.
  ExitStatus Wait();
  // True (and *status set) when the child has ended; false while it runs.
  bool TryWait(ExitStatus* status);
  // SIGTERM; SIGKILL when it has not ended after `grace_s` seconds.
  ExitStatus Terminate(double grace_s = 5.0);
  // SIGKILL: a crash, no clean-up in the child.
  ExitStatus Kill();

 private:
  pid_t pid_ = -1;
  ExitStatus last_;
};

// Runs `command` through /bin/sh -c and returns its exit code, or 128 + signal when it was killed
// (the shell's convention); -1 when the shell could not be started.
int RunShell(const std::string& command);

}  // namespace tp
