// libFuzzer harness: fuzz/fuzz_targets.h FuzzPoseStream (corpus fuzz/corpus/pose_stream/).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return tp::fuzz::FuzzPoseStream(data, size);
}
