// libFuzzer harness: fuzz/fuzz_targets.h FuzzRegionDecode (corpus fuzz/corpus/region_decode/).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return tp::fuzz::FuzzRegionDecode(data, size);
}
