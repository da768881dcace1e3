#include "core/cli.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "core/check.h"

namespace tp {
namespace {

struct Argv {
  explicit Argv(std::vector<std::string> a) : args(std::move(a)) {
    for (auto& s : args) ptrs.push_back(s.data());
  }
  int argc() { return static_cast<int>(ptrs.size()); }
  char** argv() { return ptrs.data(); }
  std::vector<std::string> args;
  std::vector<char*> ptrs;
};

TEST(ArgParserTest, ParsesFlagsValuesAndPositionals) {
  ArgParser p("prog", "test");
  bool flag = false;
  std::string out = "x";
  int n = 1;
  double d = 0.5;
  std::vector<std::string> rest;
  p.AddFlag("--flag", &flag, "a flag");
  p.AddString("--out", &out, "DIR", "output");
  p.AddInt("--n", &n, "N", "count");
  p.AddDouble("--d", &d, "X", "value");
  p.AddPositional(&rest, "FILE", "inputs");
  Argv a({"prog", "--flag", "--out", "dir", "--n=4", "--d", "2.5", "a.yaml", "b.yaml"});
  EXPECT_EQ(p.Parse(a.argc(), a.argv()), -1);
  EXPECT_TRUE(flag);
  EXPECT_EQ(out, "dir");
  EXPECT_EQ(n, 4);
  EXPECT_DOUBLE_EQ(d, 2.5);
  EXPECT_EQ(rest, (std::vector<std::string>{"a.yaml", "b.yaml"}));
  EXPECT_NE(p.Usage().find("--out DIR"), std::string::npos);
  EXPECT_NE(p.Usage().find("exit codes"), std::string::npos);
}

TEST(ArgParserTest, UsageErrorsReturnExitCode2AndHelpReturns0) {
  int n = 0;
  auto parse = [&](std::vector<std::string> args) {
    ArgParser p("prog", "test");
    p.AddInt("--n", &n, "N", "count");
    Argv a(std::move(args));
    return p.Parse(a.argc(), a.argv());
  };
  EXPECT_EQ(parse({"prog", "--help"}), kExitOk);
  EXPECT_EQ(parse({"prog", "--nope"}), kExitUsage);
  EXPECT_EQ(parse({"prog", "--n"}), kExitUsage);
  EXPECT_EQ(parse({"prog", "--n", "four"}), kExitUsage);
  EXPECT_EQ(parse({"prog", "stray"}), kExitUsage);
  EXPECT_EQ(parse({"prog", "--n", "3"}), -1);
  EXPECT_EQ(n, 3);
}

TEST(RunWithExitCodesTest, MapsExceptionsToExitCodes) {
  EXPECT_EQ(RunWithExitCodes("prog", [] { return 7; }), 7);
  ::testing::internal::CaptureStderr();
  EXPECT_EQ(
      RunWithExitCodes("prog", []() -> int { throw InputError("data.yaml: missing field 'x'"); }),
      kExitBadInput);
  EXPECT_EQ(::testing::internal::GetCapturedStderr(),
            "prog: error: data.yaml: missing field 'x'\n");
  ::testing::internal::CaptureStderr();
  EXPECT_EQ(RunWithExitCodes("prog", []() -> int { throw std::runtime_error("disk full"); }),
            kExitFailure);
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "prog: failure: disk full\n");
}

}  // namespace
}  // namespace tp
