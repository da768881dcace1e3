// The fuzz targets of issue 17: one function per decoder or parser fed from outside the process.
//
// Each takes arbitrary bytes and feeds them to the parser the way the project receives them (a DDS
// sample, a file's bytes). Bad input is expected: the parser's clear error (tp::InputError, or a
// DecodeStatus / UpdateVerdict for the received samples) is swallowed and the target returns 0.
// Anything else (another exception, a crash, a sanitizer report) escapes and is a bug.
//
// The libFuzzer harnesses (fuzz/fuzz_<name>.cc, built with -DTP_FUZZ=ON and clang) call these;
// so does the regression test (fuzz/fuzz_regression_test.cc, in the normal build and `make test`),
// which replays fuzz/corpus/<name>/ and fuzz/regressions/<name>/ through the same functions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tp::fuzz {

using Target = int (*)(const uint8_t* data, size_t size);

struct NamedTarget {
  const char* name;  // the harness (fuzz_<name>) and its corpus folder (fuzz/corpus/<name>/)
  Target target;
  const char* parser;  // file:function of what it feeds
};

// A received region sample as the fuzzers see it: a fixed little-endian header of
// kRegionSampleHeaderSize bytes (the codec header and the sample's metadata) and the payload.
//   0 u8 codec | 1 u8 flags (bit 0 background, bit 1 frame_id not "world") | 2 u16 unused
//   4 f32 resolution_m | 8 u32 num_points | 12 u32 raw_size | 16 f32 box_min[3] | 28 f32 box_max[3]
//   40 i64 capture_wall_ns | 48 i64 write_wall_ns (DDS source timestamp) | 56 i64 take_wall_ns
//   64 i64 frame_index | 72 u32 region_id | 76 payload...
// (fuzz/region_sample.h writes it.)
constexpr size_t kRegionSampleHeaderSize = 76;

int FuzzRegionDecode(const uint8_t* data, size_t size);   // transport DecodeRegion
int FuzzStationSample(const uint8_t* data, size_t size);  // decode + times + SceneModel checks
int FuzzRigYaml(const uint8_t* data, size_t size);        // calib ParseRig
int FuzzCameraInfo(const uint8_t* data, size_t size);     // calib ParseCameraInfo
int FuzzDatasetYaml(const uint8_t* data, size_t size);    // datasets ParseDatasetInfo
int FuzzTimestamps(const uint8_t* data, size_t size);     // datasets ParseTimestamps
int FuzzPoseStream(const uint8_t* data, size_t size);     // datasets ParsePoseStream
int FuzzPfm(const uint8_t* data, size_t size);            // datasets ParsePfm
int FuzzPly(const uint8_t* data, size_t size);            // acquisition ParsePly
int FuzzScene(const uint8_t* data, size_t size);          // datasets/synthetic ParseScene
int FuzzSite(const uint8_t* data, size_t size);           // local_station ParseSite

// Every target above, in the order `make fuzz` runs them.
const std::vector<NamedTarget>& AllTargets();

}  // namespace tp::fuzz
