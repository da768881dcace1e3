// libFuzzer harness: fuzz/fuzz_targets.h FuzzStationSample (corpus fuzz/corpus/station_sample/).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return tp::fuzz::FuzzStationSample(data, size);
}
