// Error handling used by every module.
//
// Three kinds of checks, used deliberately (docs/STYLE.md):
//  - TP_THROW_UNLESS(cond, msg): bad caller or user input. Throws tp::InputError with a message
//  that
//    names the file, field, camera or frame at fault. Messages are streamed: `"rig.yaml: field 'K'"
//    << x`.
//  - TP_CHECK(cond): a broken internal invariant. Prints file:line and aborts.
//  - TP_DCHECK(cond): hot-path precondition, checked in debug builds only.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace tp {

// Thrown for bad input: a file, field, value, camera or frame that the caller supplied.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

[[noreturn]] void AbortWithMessage(const char* file, int line, const char* condition);

}  // namespace tp

#define TP_THROW_UNLESS(cond, msg)                    \
  do {                                                \
    if (!(cond)) {                                    \
      std::ostringstream tp_throw_stream_;            \
      tp_throw_stream_ << msg; /* NOLINT */           \
      throw ::tp::InputError(tp_throw_stream_.str()); \
    }                                                 \
  } while (false)

#define TP_THROW(msg) TP_THROW_UNLESS(false, msg)

#define TP_CHECK(cond)                                              \
  do {                                                              \
    if (!(cond)) ::tp::AbortWithMessage(__FILE__, __LINE__, #cond); \
  } while (false)

#ifdef NDEBUG
#define TP_DCHECK(cond) \
  do {                  \
  } while (false && (cond))
#else
#define TP_DCHECK(cond) TP_CHECK(cond)
#endif
