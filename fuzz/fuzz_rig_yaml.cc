// libFuzzer harness: fuzz/fuzz_targets.h FuzzRigYaml (corpus fuzz/corpus/rig_yaml/).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return tp::fuzz::FuzzRigYaml(data, size);
}
