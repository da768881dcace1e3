// libFuzzer harness: fuzz/fuzz_targets.h FuzzPfm (corpus fuzz/corpus/pfm/).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return tp::fuzz::FuzzPfm(data, size);
}
