#include "core/cli.h"

#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "core/check.h"

namespace tp {

int RunWithExitCodes(const std::string& program, const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: error: %s\n", program.c_str(), e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: failure: %s\n", program.c_str(), e.what());
    return kExitFailure;
  }
}

ArgParser::ArgParser(std::string program, std::string description)
    : program_(std::move(program)), description_(std::move(description)) {}

void ArgParser::AddFlag(const std::string& name, bool* value, const std::string& help) {
  options_.push_back({name, "", help, "", false, [value](const std::string&) {
                        *value = true;
                        return true;
                      }});
}

void ArgParser::AddString(const std::string& name, std::string* value, const std::string& metavar,
                          const std::string& help) {
  options_.push_back({name, metavar, help, *value, true, [value](const std::string& v) {
                        *value = v;
                        return true;
                      }});
}

void ArgParser::AddInt(const std::string& name, int* value, const std::string& metavar,
                       const std::string& help) {
  options_.push_back(
      {name, metavar, help, std::to_string(*value), true, [value](const std::string& v) {
         char* end = nullptr;
         const long x = std::strtol(v.c_str(), &end, 10);
         if (v.empty() || *end != '\0') return false;
         *value = static_cast<int>(x);
         return true;
       }});
}

void ArgParser::AddDouble(const std::string& name, double* value, const std::string& metavar,
                          const std::string& help) {
  std::ostringstream d;
  d << *value;
  options_.push_back({name, metavar, help, d.str(), true, [value](const std::string& v) {
                        char* end = nullptr;
                        const double x = std::strtod(v.c_str(), &end);
                        if (v.empty() || *end != '\0') return false;
                        *value = x;
                        return true;
                      }});
}

void ArgParser::AddPositional(std::vector<std::string>* values, const std::string& metavar,
                              const std::string& help) {
  positional_ = values;
  positional_metavar_ = metavar;
  positional_help_ = help;
}

std::string ArgParser::Usage() const {
  std::ostringstream s;
  s << "usage: " << program_ << " [options]";
  if (positional_) s << " " << positional_metavar_ << "...";
  s << "\n\n" << description_ << "\n\noptions:\n";
  s << "  --help                 print this help and exit\n";
  for (const Option& o : options_) {
    std::string left = o.name + (o.takes_value ? " " + o.metavar : "");
    if (left.size() < 22) left.resize(22, ' ');
    s << "  " << left << " " << o.help;
    if (o.takes_value && !o.default_text.empty()) s << " (default: " << o.default_text << ")";
    s << "\n";
  }
  if (positional_) s << "  " << positional_metavar_ << "  " << positional_help_ << "\n";
  s << "\nexit codes: 0 ok, 1 failure, 2 usage error, 3 bad input data\n";
  if (!epilog_.empty()) s << "\n" << epilog_ << "\n";
  return s.str();
}

int ArgParser::Parse(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::fputs(Usage().c_str(), stdout);
      return kExitOk;
    }
    std::string value;
    bool has_inline = false;
    if (arg.rfind("--", 0) == 0) {
      const auto eq = arg.find('=');
      if (eq != std::string::npos) {
        value = arg.substr(eq + 1);
        arg = arg.substr(0, eq);
        has_inline = true;
      }
      const Option* opt = nullptr;
      for (const Option& o : options_)
        if (o.name == arg) opt = &o;
      if (!opt) {
        std::fprintf(stderr, "%s: unknown option '%s' (see --help)\n", program_.c_str(),
                     arg.c_str());
        return kExitUsage;
      }
      if (opt->takes_value && !has_inline) {
        if (i + 1 >= argc) {
          std::fprintf(stderr, "%s: option '%s' needs a value %s\n", program_.c_str(), arg.c_str(),
                       opt->metavar.c_str());
          return kExitUsage;
        }
        value = argv[++i];
      }
      if (!opt->takes_value && has_inline) {
        std::fprintf(stderr, "%s: option '%s' takes no value\n", program_.c_str(), arg.c_str());
        return kExitUsage;
      }
      if (!opt->set(value)) {
        std::fprintf(stderr, "%s: bad value '%s' for option '%s'\n", program_.c_str(),
                     value.c_str(), arg.c_str());
        return kExitUsage;
      }
    } else if (positional_) {
      positional_->push_back(arg);
    } else {
      std::fprintf(stderr, "%s: unexpected argument '%s' (see --help)\n", program_.c_str(),
                   arg.c_str());
      return kExitUsage;
    }
  }
  return -1;
}

std::vector<std::string> SplitList(const std::string& text, char separator) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, separator))
    if (!item.empty()) out.push_back(item);
  return out;
}

}  // namespace tp
