#include "transport/region_codec.h"

#include <lz4.h>
#include <zstd.h>
#include <zstd_errors.h>

#include <cmath>
#include <cstring>
#include <memory>

#include "core/check.h"

namespace tp::transport {
namespace {

struct ZstdContexts {
  ZSTD_CCtx* c = ZSTD_createCCtx();
  ZSTD_DCtx* d = ZSTD_createDCtx();
  ~ZstdContexts() {
    ZSTD_freeCCtx(c);
    ZSTD_freeDCtx(d);
  }
};
ZstdContexts& Zstd() {
  thread_local ZstdContexts contexts;
  return contexts;
}

bool IsQuantised(Codec c) {
  return c == Codec::kQuantZstd || c == Codec::kQuantLz4 || c == Codec::kQuantNone;
}

// Highest level a point inside [lo, hi] quantises to; the encoder and the decoder compute it the
// same way from the same floats. Returns -1 when it does not fit 16 bits or the box is not finite.
int64_t MaxLevel(float lo, float hi, double res) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || hi < lo) return -1;
  const double levels = std::round((static_cast<double>(hi) - static_cast<double>(lo)) / res);
  if (!(levels <= kMaxQuantLevel)) return -1;
  return static_cast<int64_t>(levels);
}

inline uint16_t ZigZag16(uint16_t delta) {
  const int16_t d = static_cast<int16_t>(delta);
  return static_cast<uint16_t>((static_cast<uint16_t>(d) << 1) ^ static_cast<uint16_t>(d >> 15));
}
inline uint16_t UnZigZag16(uint16_t z) { return static_cast<uint16_t>((z >> 1) ^ (~(z & 1) + 1)); }

}  // namespace

const char* CodecName(Codec codec) {
  switch (codec) {
    case Codec::kRaw:
      return "raw";
    case Codec::kQuantZstd:
      return "zstd";
    case Codec::kQuantLz4:
      return "lz4";
    case Codec::kQuantNone:
      return "quant";
  }
  return "unknown";
}

Codec ParseCodec(const std::string& text) {
  for (Codec c : {Codec::kRaw, Codec::kQuantZstd, Codec::kQuantLz4, Codec::kQuantNone}) {
    if (text == CodecName(c)) return c;
  }
  TP_THROW("codec '" << text << "': not one of raw, zstd, lz4, quant");
}

const char* DecodeStatusName(DecodeStatus status) {
  switch (status) {
    case DecodeStatus::kOk:
      return "ok";
    case DecodeStatus::kCountMismatch:
      return "count_mismatch";
    case DecodeStatus::kBadQuantisation:
      return "bad_quantisation";
    case DecodeStatus::kTruncated:
      return "truncated";
    case DecodeStatus::kOversized:
      return "oversized";
    case DecodeStatus::kBadCodec:
      return "bad_codec";
    case DecodeStatus::kOutOfBox:
      return "out_of_box";
    case DecodeStatus::kUnknownSource:
      return "unknown_source";
    case DecodeStatus::kCount_:
      break;
  }
  return "unknown";
}

void CodecOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(resolution_m) && resolution_m >= kMinResolution &&
                      resolution_m <= kMaxResolution,
                  "codec option 'resolution_m' = " << resolution_m << ": must lie in ["
                                                   << kMinResolution << ", " << kMaxResolution
                                                   << "] m");
  TP_THROW_UNLESS(zstd_level >= -7 && zstd_level <= 19,
                  "codec option 'zstd_level' = " << zstd_level << ": must lie in [-7, 19]");
  TP_THROW_UNLESS(static_cast<int>(codec) <= 3,
                  "codec option 'codec': unknown id " << static_cast<int>(codec));
}

size_t MaxPayloadSize(Codec codec, size_t raw_size) {
  switch (codec) {
    case Codec::kRaw:
    case Codec::kQuantNone:
      return raw_size;
    case Codec::kQuantZstd:
      return ZSTD_compressBound(raw_size);
    case Codec::kQuantLz4:
      return static_cast<size_t>(LZ4_compressBound(static_cast<int>(raw_size)));
  }
  return 0;
}

void EncodeRegion(const acq::PointRegion& region, const CodecOptions& options,
                  EncodedHeader* header, std::vector<uint8_t>* payload, CodecScratch* scratch) {
  options.Check();
  const size_t n = region.points.size();
  TP_THROW_UNLESS(region.colors.size() == n, "region " << region.source << "/" << region.region_id
                                                       << ": " << n << " points but "
                                                       << region.colors.size() << " colours");
  TP_THROW_UNLESS(n <= kMaxPoints, "region " << region.source << "/" << region.region_id << ": "
                                             << n << " points, more than the codec's limit "
                                             << kMaxPoints);
  header->codec = options.codec;
  header->num_points = static_cast<uint32_t>(n);
  for (int a = 0; a < 3; ++a) {
    header->box_min[a] = region.box_min[a];
    header->box_max[a] = region.box_max[a];
  }

  if (options.codec == Codec::kRaw) {
    header->resolution_m = 0;
    header->raw_size = static_cast<uint32_t>(n * kRawBytesPerPoint);
    payload->resize(header->raw_size);
    if (n > 0) {
      // Eigen::Vector3f is three packed floats: copy them as floats (12 bytes a point).
      static_assert(sizeof(Eigen::Vector3f) == 12);
      std::memcpy(payload->data(), region.points.data()->data(), n * 12);
      std::memcpy(payload->data() + n * 12, region.colors.data(), n * 3);
    }
    return;
  }

  const double res = options.resolution_m;
  header->resolution_m = static_cast<float>(res);
  const double res_used = header->resolution_m;  // what the decoder will use
  int64_t max_level[3];
  for (int a = 0; a < 3; ++a) {
    max_level[a] = MaxLevel(region.box_min[a], region.box_max[a], res_used);
    TP_THROW_UNLESS(max_level[a] >= 0, "region " << region.source << "/" << region.region_id
                                                 << ": box [" << region.box_min[a] << ", "
                                                 << region.box_max[a] << "] on axis " << a
                                                 << " does not fit 16-bit levels at resolution "
                                                 << res_used << " m (or is not finite)");
  }
  header->raw_size = static_cast<uint32_t>(n * kQuantBytesPerPoint);
  std::vector<uint8_t>& raw = options.codec == Codec::kQuantNone ? *payload : scratch->raw;
  raw.resize(header->raw_size);
  uint8_t* plane[9];
  for (int k = 0; k < 9; ++k) plane[k] = raw.data() + k * n;
  const double inv = 1.0 / res_used;
  const double lo[3] = {region.box_min[0], region.box_min[1], region.box_min[2]};
  uint16_t prev[3] = {0, 0, 0};
  uint8_t prev_c[3] = {0, 0, 0};
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = region.points[i];
    for (int a = 0; a < 3; ++a) {
      // x + 0.5 truncated is round-half-up for x >= -0.5 (std::round is a libm call without
      // SSE4.1).
      const double x = (static_cast<double>(p[a]) - lo[a]) * inv + 0.5;
      const double level = static_cast<double>(static_cast<int64_t>(x >= 0 && x < 1e9 ? x : -1.0));
      TP_THROW_UNLESS(level >= 0 && level <= static_cast<double>(max_level[a]),
                      "region " << region.source << "/" << region.region_id << ": point " << i
                                << " (" << p.transpose()
                                << ") is outside the box or not finite (call UpdateBox)");
      const uint16_t q = static_cast<uint16_t>(level);
      const uint16_t z = ZigZag16(static_cast<uint16_t>(q - prev[a]));
      prev[a] = q;
      plane[2 * a][i] = static_cast<uint8_t>(z & 0xff);
      plane[2 * a + 1][i] = static_cast<uint8_t>(z >> 8);
    }
    const acq::Rgb8& c = region.colors[i];
    for (int k = 0; k < 3; ++k) {
      plane[6 + k][i] = static_cast<uint8_t>(c[k] - prev_c[k]);
      prev_c[k] = c[k];
    }
  }
  if (options.codec == Codec::kQuantNone) return;

  payload->resize(MaxPayloadSize(options.codec, raw.size()));
  size_t written = 0;
  if (options.codec == Codec::kQuantZstd) {
    written = ZSTD_compressCCtx(Zstd().c, payload->data(), payload->size(), raw.data(), raw.size(),
                                options.zstd_level);
    TP_CHECK(!ZSTD_isError(written));
  } else {
    const int w = LZ4_compress_default(
        reinterpret_cast<const char*>(raw.data()), reinterpret_cast<char*>(payload->data()),
        static_cast<int>(raw.size()), static_cast<int>(payload->size()));
    TP_CHECK(w > 0 || raw.empty());
    written = static_cast<size_t>(w);
  }
  payload->resize(written);
}

DecodeStatus DecodeRegion(const EncodedHeader& header, const uint8_t* payload, size_t payload_size,
                          acq::PointRegion* out, CodecScratch* scratch) {
  const uint8_t codec_id = static_cast<uint8_t>(header.codec);
  if (codec_id > 3) return DecodeStatus::kBadCodec;
  const Codec codec = header.codec;
  const size_t n = header.num_points;
  if (n > kMaxPoints) return DecodeStatus::kOversized;
  const size_t per_point = IsQuantised(codec) ? kQuantBytesPerPoint : kRawBytesPerPoint;
  if (static_cast<size_t>(header.raw_size) != n * per_point) return DecodeStatus::kCountMismatch;

  int64_t max_level[3] = {0, 0, 0};
  if (IsQuantised(codec)) {
    const double res = header.resolution_m;
    if (!std::isfinite(res) || res < kMinResolution * 0.999 || res > kMaxResolution * 1.001)
      return DecodeStatus::kBadQuantisation;
    for (int a = 0; a < 3; ++a) {
      max_level[a] = MaxLevel(header.box_min[a], header.box_max[a], res);
      if (max_level[a] < 0) return DecodeStatus::kBadQuantisation;
    }
  } else {
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(header.box_min[a]) || !std::isfinite(header.box_max[a]))
        return DecodeStatus::kBadQuantisation;
    }
  }

  // The bytes before the entropy stage.
  const uint8_t* raw = payload;
  const size_t raw_size = header.raw_size;
  if (codec == Codec::kRaw || codec == Codec::kQuantNone) {
    if (payload_size < raw_size) return DecodeStatus::kTruncated;
    if (payload_size > raw_size) return DecodeStatus::kOversized;
  } else if (codec == Codec::kQuantZstd) {
    if (payload_size > MaxPayloadSize(codec, raw_size)) return DecodeStatus::kOversized;
    const size_t frame = ZSTD_findFrameCompressedSize(payload, payload_size);
    if (ZSTD_isError(frame)) {
      // A frame cut short is the common failure; anything else is not a zstd stream of ours.
      return ZSTD_getErrorCode(frame) == ZSTD_error_srcSize_wrong ? DecodeStatus::kTruncated
                                                                  : DecodeStatus::kBadCodec;
    }
    if (frame < payload_size) return DecodeStatus::kOversized;  // trailing bytes
    const unsigned long long content = ZSTD_getFrameContentSize(payload, payload_size);
    if (content == ZSTD_CONTENTSIZE_ERROR || content == ZSTD_CONTENTSIZE_UNKNOWN)
      return DecodeStatus::kBadCodec;
    if (content != raw_size) return DecodeStatus::kCountMismatch;
    scratch->raw.resize(raw_size);
    const size_t got =
        ZSTD_decompressDCtx(Zstd().d, scratch->raw.data(), raw_size, payload, payload_size);
    if (ZSTD_isError(got)) return DecodeStatus::kBadCodec;
    if (got != raw_size) return DecodeStatus::kTruncated;
    raw = scratch->raw.data();
  } else {  // lz4 block: no frame header, so a short or damaged block shows as a decoding error
    if (payload_size > MaxPayloadSize(codec, raw_size)) return DecodeStatus::kOversized;
    scratch->raw.resize(raw_size);
    if (raw_size > 0 || payload_size > 0) {
      const int got = LZ4_decompress_safe(
          reinterpret_cast<const char*>(payload), reinterpret_cast<char*>(scratch->raw.data()),
          static_cast<int>(payload_size), static_cast<int>(raw_size));
      if (got < 0) return DecodeStatus::kTruncated;
      if (static_cast<size_t>(got) != raw_size) return DecodeStatus::kCountMismatch;
    }
    raw = scratch->raw.data();
  }

  out->points.resize(n);
  out->colors.resize(n);
  for (int a = 0; a < 3; ++a) {
    out->box_min[a] = header.box_min[a];
    out->box_max[a] = header.box_max[a];
  }
  if (codec == Codec::kRaw) {
    if (n > 0) {
      std::memcpy(static_cast<void*>(out->points.data()), raw, n * 12);
      std::memcpy(static_cast<void*>(out->colors.data()), raw + n * 12, n * 3);
    }
    for (size_t i = 0; i < n; ++i) {
      if (!out->points[i].allFinite()) return DecodeStatus::kOutOfBox;
    }
    return DecodeStatus::kOk;
  }
  const uint8_t* plane[9];
  for (int k = 0; k < 9; ++k) plane[k] = raw + k * n;
  const double res = header.resolution_m;
  const double lo[3] = {header.box_min[0], header.box_min[1], header.box_min[2]};
  uint16_t q[3] = {0, 0, 0};
  uint8_t c[3] = {0, 0, 0};
  bool in_box = true;
  for (size_t i = 0; i < n; ++i) {
    Eigen::Vector3f& p = out->points[i];
    for (int a = 0; a < 3; ++a) {
      const uint16_t z = static_cast<uint16_t>(plane[2 * a][i] | (plane[2 * a + 1][i] << 8));
      q[a] = static_cast<uint16_t>(q[a] + UnZigZag16(z));
      in_box &= q[a] <= max_level[a];
      p[a] = static_cast<float>(lo[a] + q[a] * res);
    }
    acq::Rgb8& rgb = out->colors[i];
    for (int k = 0; k < 3; ++k) {
      c[k] = static_cast<uint8_t>(c[k] + plane[6 + k][i]);
      rgb[k] = c[k];
    }
  }
  return in_box ? DecodeStatus::kOk : DecodeStatus::kOutOfBox;
}

}  // namespace tp::transport
