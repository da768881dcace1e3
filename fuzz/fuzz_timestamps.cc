// libFuzzer harness: fuzz/fuzz_targets.h FuzzTimestamps (corpus fuzz/corpus/timestamps/).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return tp::fuzz::FuzzTimestamps(data, size);
}
