#include "core/subprocess.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

#include "core/test_support.h"

namespace tp {
namespace {

using ::testing::HasSubstr;

std::string Slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(SubprocessTest, ExitCodeAndOutputToFiles) {
  const std::string dir = testing::MakeTempDir("tp_subprocess");
  SubprocessOptions o;
  o.stdout_path = dir + "/out.txt";
  o.stderr_path = dir + "/err.txt";
  Subprocess p({"/bin/sh", "-c", "echo to-out; echo to-err >&2; exit 3"}, o);
  const ExitStatus st = p.Wait();
  EXPECT_TRUE(st.exited);
  EXPECT_EQ(st.code, 3);
  EXPECT_EQ(st.ToString(), "exit 3");
  EXPECT_FALSE(p.running());
  EXPECT_EQ(Slurp(dir + "/out.txt"), "to-out\n");
  EXPECT_EQ(Slurp(dir + "/err.txt"), "to-err\n");
  // Wait again: the recorded status.
  EXPECT_EQ(p.Wait().code, 3);
}

TEST(SubprocessTest, MergedStderrAndPathSearch) {
  const std::string dir = testing::MakeTempDir("tp_subprocess");
  SubprocessOptions o;
  o.stdout_path = dir + "/log.txt";
  o.merge_stderr = true;
  Subprocess p({"sh", "-c", "echo a; echo b >&2"}, o);  // "sh" found in PATH
  EXPECT_EQ(p.Wait().code, 0);
  EXPECT_EQ(Slurp(dir + "/log.txt"), "a\nb\n");
}

TEST(SubprocessTest, TerminateKillAndTryWait) {
  Subprocess sleeper({"sleep", "30"});
  ExitStatus st;
  EXPECT_FALSE(sleeper.TryWait(&st));
  EXPECT_TRUE(sleeper.running());
  st = sleeper.Terminate(2.0);
  EXPECT_FALSE(st.exited);
  EXPECT_EQ(st.signal, SIGTERM);
  // A child that ignores SIGTERM is killed after the grace period.
  Subprocess stubborn({"sh", "-c", "trap '' TERM; exec sleep 30"});  // no orphan left
  usleep(200000);  // let the shell install its trap
  st = stubborn.Terminate(0.3);
  EXPECT_EQ(st.signal, SIGKILL);
  EXPECT_EQ(st.ToString().rfind("signal 9", 0), 0u) << st.ToString();
  // The destructor kills and reaps a child still running (no zombie left: the pid is gone).
  pid_t pid = -1;
  {
    Subprocess p({"sleep", "30"});
    pid = p.pid();
  }
  EXPECT_EQ(kill(pid, 0), -1);
}

TEST(SubprocessTest, BadCommandsNameTheProgramOrFile) {
  EXPECT_THAT(InputErrorMessage([] { Subprocess p({"/no/such/tp_program"}); }),
              HasSubstr("cannot start /no/such/tp_program"));
  EXPECT_THAT(InputErrorMessage([] { Subprocess p({}); }), HasSubstr("empty command line"));
  SubprocessOptions o;
  o.stdout_path = "/no/such/dir/out.txt";
  EXPECT_THAT(InputErrorMessage([&] { Subprocess p({"true"}, o); }),
              HasSubstr("cannot open /no/such/dir/out.txt"));
  SubprocessOptions both;
  both.stderr_path = "/tmp/err.txt";
  both.merge_stderr = true;
  EXPECT_THAT(InputErrorMessage([&] { Subprocess p({"true"}, both); }),
              HasSubstr("SubprocessOptions.stderr_path = '/tmp/err.txt': cannot be set"));
  EXPECT_NO_THROW(SubprocessOptions().Check());
}

TEST(SubprocessTest, RunShellReturnsTheExitCode) {
  EXPECT_EQ(RunShell("exit 0"), 0);
  EXPECT_EQ(RunShell("exit 7"), 7);
  EXPECT_EQ(RunShell("kill -9 $$"), 128 + 9);
}

}  // namespace
}  // namespace tp
