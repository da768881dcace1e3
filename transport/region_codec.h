// RegionCodec: textured point regions to and from the bytes of a DDS region sample.
//
// Quantised codecs (kQuantZstd, kQuantLz4, kQuantNone): every position is stored as three 16-bit
// integers q = round((p - box_min) / resolution) relative to the region's box, so a decoded point
// lies within resolution / 2 of the original (per axis, plus float rounding of box_min + q * res).
// Points keep their order. The pre-compression buffer ("raw", 9 bytes per point) is laid out for
// the compressor: the positions as per-axis differences to the previous point (mod 2^16, zig-zag),
// split into byte planes (x low, x high, y low, ... ), then the colours as per-channel differences
// (mod 256) in three planes. Depth-map regions come in scan order, so most planes are nearly
// constant and zstd / lz4 shrink them well. kRaw stores float xyz + rgb (15 bytes per point) as a
// reference format.
//
// Limits: a box extent of at most 65535 * resolution per axis (65 m at 1 mm), resolution in
// [kMinResolution, kMaxResolution], at most kMaxPoints points.
//
// Decoding never trusts the sample: DecodeRegion returns a DecodeStatus naming what is wrong (count
// not matching the payload, quantisation out of range, truncated or oversized payload, unknown
// codec, a point outside its box) and leaves `out` unspecified but valid; the subscriber counts it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "acquisition/point_region.h"

namespace tp::transport {

enum class Codec : uint8_t {
  kRaw = 0,        // float xyz + uint8 rgb, uncompressed (15 B / point)
  kQuantZstd = 1,  // quantised, planes, zstd
  kQuantLz4 = 2,   // quantised, planes, lz4
  kQuantNone = 3,  // quantised, planes, no entropy stage (9 B / point)
};
const char* CodecName(Codec codec);
// Parses "raw", "zstd", "lz4", "quant"; throws InputError naming `text`.
Codec ParseCodec(const std::string& text);

constexpr double kMinResolution = 1e-5;    // 10 µm
constexpr double kMaxResolution = 0.1;     // 10 cm
constexpr uint32_t kMaxPoints = 4u << 20;  // 4 Mi points per region
constexpr uint32_t kMaxQuantLevel = 65535;
constexpr size_t kRawBytesPerPoint = 15;
constexpr size_t kQuantBytesPerPoint = 9;

struct CodecOptions {
  Codec codec = Codec::kQuantZstd;  // the entropy stage
  double resolution_m = 1e-3;       // quantisation step per stream (m)
  int zstd_level = 1;               // zstd's level (1 = fastest)
  // Throws InputError naming the field when out of range.
  void Check() const;
};

// What a region sample carries besides its payload.
struct EncodedHeader {
  Codec codec = Codec::kQuantZstd;
  float resolution_m = 0;
  uint32_t num_points = 0;
  uint32_t raw_size = 0;  // bytes after decompression
  float box_min[3] = {0, 0, 0};
  float box_max[3] = {0, 0, 0};
};

enum class DecodeStatus : int {
  kOk = 0,
  kCountMismatch,    // declared count does not match raw_size / the payload
  kBadQuantisation,  // resolution out of range, or the box does not fit 16-bit levels
  kTruncated,        // payload shorter than its header says (or decompresses short)
  kOversized,        // payload longer than possible, or more than kMaxPoints
  kBadCodec,         // unknown codec id or a stream the compressor rejects
  kOutOfBox,         // a decoded level beyond the box
  kUnknownSource,    // (subscriber) a region from a source it was not told about
  kCount_,
};
constexpr int kNumDecodeStatus = static_cast<int>(DecodeStatus::kCount_);
const char* DecodeStatusName(DecodeStatus status);

// Reusable buffers, so steady-state encoding and decoding do not allocate.
struct CodecScratch {
  std::vector<uint8_t> raw;
};

// Encodes region.points / colors (box taken from region.box_min/box_max, which must contain every
// point: call region.UpdateBox() first) into *payload and fills *header. Throws InputError naming
// the region when the box does not fit the resolution, sizes differ, or a point is non-finite /
// outside the box.
void EncodeRegion(const acq::PointRegion& region, const CodecOptions& options,
                  EncodedHeader* header, std::vector<uint8_t>* payload, CodecScratch* scratch);

// Decodes a payload into out->points / colors / box (other fields untouched). Never throws for bad
// data; returns the reason instead.
DecodeStatus DecodeRegion(const EncodedHeader& header, const uint8_t* payload, size_t payload_size,
                          acq::PointRegion* out, CodecScratch* scratch);

// Largest payload a well-formed sample of `raw_size` bytes can have with `codec`.
size_t MaxPayloadSize(Codec codec, size_t raw_size);

}  // namespace tp::transport
