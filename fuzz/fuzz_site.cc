// libFuzzer harness: fuzz/fuzz_targets.h FuzzSite (corpus fuzz/corpus/site/).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return tp::fuzz::FuzzSite(data, size);
}
