// libFuzzer harness: fuzz/fuzz_targets.h FuzzCameraInfo (corpus fuzz/corpus/camera_info/).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return tp::fuzz::FuzzCameraInfo(data, size);
}
