// libFuzzer harness: fuzz/fuzz_targets.h FuzzPly (corpus fuzz/corpus/ply/).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return tp::fuzz::FuzzPly(data, size);
}
