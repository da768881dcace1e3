// Writing the region-sample layout of the fuzz targets (fuzz/fuzz_targets.h): for the seeds and
// the regression tests. Apart from fuzz_targets.h so that the harnesses include no Eigen.
#pragma once

#include <cstdint>
#include <vector>

#include "fuzz/fuzz_targets.h"
#include "transport/region_codec.h"

namespace tp::fuzz {

struct RegionSampleMeta {
  bool background = false;
  bool other_frame = false;  // frame_id "camera" instead of "world"
  int64_t capture_wall_ns = 0, write_wall_ns = 0, take_wall_ns = 0;
  int64_t frame_index = 0;
  uint32_t region_id = 0;
};
// The bytes of one region sample in the layout of fuzz_targets.h (kRegionSampleHeaderSize).
std::vector<uint8_t> MakeRegionSample(const transport::EncodedHeader& header,
                                      const std::vector<uint8_t>& payload,
                                      const RegionSampleMeta& meta);

}  // namespace tp::fuzz
