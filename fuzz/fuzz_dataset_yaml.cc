// libFuzzer harness: fuzz/fuzz_targets.h FuzzDatasetYaml (corpus fuzz/corpus/dataset_yaml/).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return tp::fuzz::FuzzDatasetYaml(data, size);
}
