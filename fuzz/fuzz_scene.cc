// libFuzzer harness: fuzz/fuzz_targets.h FuzzScene (corpus fuzz/corpus/scene/).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return tp::fuzz::FuzzScene(data, size);
}
