// Command-line parsing shared by every binary, so flags, --help and exit codes are consistent.
//
//   ArgParser args("tp_synth", "Renders the synthetic world into datasets.");
//   std::string out = "out"; args.AddString("--out", &out, "DIR", "output folder");
//   bool quiet = false;      args.AddFlag("--quiet", &quiet, "no progress on stderr");
//   if (int code = args.Parse(argc, argv); code >= 0) return code;   // --help or a usage error
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace tp {

// Exit codes of every tp_* binary.
enum ExitCode : int {
  kExitOk = 0,        // success
  kExitFailure = 1,   // the job ran and failed (an I/O error, a target not met, a crash caught)
  kExitUsage = 2,     // bad command line
  kExitBadInput = 3,  // bad input data (file, field, camera or frame named on stderr)
};

// Runs a binary's job and maps what it throws to the exit codes above, printing one line on stderr:
// tp::InputError -> kExitBadInput ("PROGRAM: error: MESSAGE"), any other std::exception ->
// kExitFailure ("PROGRAM: failure: MESSAGE"). Returns `body`'s own code otherwise.
int RunWithExitCodes(const std::string& program, const std::function<int()>& body);

// "a,b,,c" -> {"a", "b", "c"}: the items of a comma-separated option value, empty ones dropped.
std::vector<std::string> SplitList(const std::string& text, char separator = ',');

class ArgParser {
 public:
  ArgParser(std::string program, std::string description);

  void AddFlag(const std::string& name, bool* value, const std::string& help);
  void AddString(const std::string& name, std::string* value, const std::string& metavar,
                 const std::string& help);
  void AddInt(const std::string& name, int* value, const std::string& metavar,
              const std::string& help);
  void AddDouble(const std::string& name, double* value, const std::string& metavar,
                 const std::string& help);
  // Remaining non-flag arguments go here (if not set, they are a usage error).
  void AddPositional(std::vector<std::string>* values, const std::string& metavar,
                     const std::string& help);
  void AddEpilog(const std::string& text) { epilog_ += text; }

  // Returns -1 to go on, kExitOk after printing --help, kExitUsage after a usage error (printed).
  int Parse(int argc, char** argv);
  std::string Usage() const;

 private:
  struct Option {
    std::string name, metavar, help, default_text;
    bool takes_value = false;
    std::function<bool(const std::string&)> set;
  };
  std::string program_, description_, epilog_;
  std::vector<Option> options_;
  std::vector<std::string>* positional_ = nullptr;
  std::string positional_metavar_, positional_help_;
};

}  // namespace tp
