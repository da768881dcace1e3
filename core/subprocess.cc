#include "core/subprocess.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "core/check.h"

extern char** environ;

namespace tp {

ExitStatus ExitStatus::FromWaitStatus(int status) {
  ExitStatus s;
  if (WIFEXITED(status)) {
    s.exited = true;
    s.code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    s.signal = WTERMSIG(status);
  }
  return s;
}

std::string ExitStatus::ToString() const {
  if (exited) return "exit " + std::to_string(code);
  if (signal != 0) return "signal " + std::to_string(signal) + " (" + strsignal(signal) + ")";
  return "unknown";
}

void SubprocessOptions::Check() const {
  TP_THROW_UNLESS(
      stderr_path.empty() || !merge_stderr,
      "SubprocessOptions.stderr_path = '" << stderr_path << "': cannot be set with merge_stderr");
}

Subprocess::Subprocess(const std::vector<std::string>& argv, const SubprocessOptions& options) {
  options.Check();
  TP_THROW_UNLESS(!argv.empty() && !argv[0].empty(), "Subprocess: empty command line");
  for (const std::string& out : {options.stdout_path, options.stderr_path}) {
    if (out.empty()) continue;
    // Open once here so a bad path is reported by name (posix_spawn would only say EACCES/ENOENT).
    const int fd = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    TP_THROW_UNLESS(fd >= 0, "Subprocess " << argv[0] << ": cannot open " << out << " ("
                                           << std::strerror(errno) << ")");
    close(fd);
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (!options.stdout_path.empty())
    posix_spawn_file_actions_addopen(&fa, 1, options.stdout_path.c_str(), O_WRONLY | O_TRUNC, 0644);
  if (options.merge_stderr) {
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
  } else if (!options.stderr_path.empty()) {
    posix_spawn_file_actions_addopen(&fa, 2, options.stderr_path.c_str(), O_WRONLY | O_TRUNC, 0644);
  }
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const int rc = options.search_path
                     ? posix_spawnp(&pid_, args[0], &fa, nullptr, args.data(), environ)
                     : posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    pid_ = -1;
    TP_THROW("Subprocess: cannot start " << argv[0] << " (" << std::strerror(rc) << ")");
  }
}

Subprocess::Subprocess(Subprocess&& other) noexcept : pid_(other.pid_), last_(other.last_) {
  other.pid_ = -1;
}

Subprocess& Subprocess::operator=(Subprocess&& other) noexcept {
  if (this != &other) {
    if (running()) Kill();
    pid_ = other.pid_;
    last_ = other.last_;
    other.pid_ = -1;
  }
  return *this;
}

Subprocess::~Subprocess() {
  if (running()) Kill();
}

void Subprocess::Signal(int sig) const {
  if (pid_ > 0) kill(pid_, sig);
}

ExitStatus Subprocess::Wait() {
  if (pid_ <= 0) return last_;
  int status = 0;
  while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  pid_ = -1;
  last_ = ExitStatus::FromWaitStatus(status);
  return last_;
}

bool Subprocess::TryWait(ExitStatus* status) {
  if (pid_ <= 0) {
    *status = last_;
    return true;
  }
  int st = 0;
  if (waitpid(pid_, &st, WNOHANG) != pid_) return false;
  pid_ = -1;
  last_ = ExitStatus::FromWaitStatus(st);
  *status = last_;
  return true;
}

ExitStatus Subprocess::Terminate(double grace_s) {
  if (pid_ <= 0) return last_;
  Signal(SIGTERM);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(std::max(0.0, grace_s));
  ExitStatus st;
  while (std::chrono::steady_clock::now() < deadline) {
    if (TryWait(&st)) return st;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return Kill();
}

ExitStatus Subprocess::Kill() {
  if (pid_ <= 0) return last_;
  Signal(SIGKILL);
  return Wait();
}

int RunShell(const std::string& command) {
  const int status = std::system(command.c_str());
  if (status < 0) return -1;
  const ExitStatus s = ExitStatus::FromWaitStatus(status);
  return s.exited ? s.code : 128 + s.signal;
}

}  // namespace tp
