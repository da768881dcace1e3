#include "transport/region_codec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zstd.h>

#include <cmath>
#include <random>

#include "core/check.h"
#include "core/test_support.h"
#include "transport/synthetic_regions.h"

namespace tp::transport {
namespace {

// Decoded positions are box_min + q * res in double, then rounded to float: half a step plus the
// float rounding of coordinates of a few metres (~2.4e-7 m).
constexpr double kFloatSlack = 1e-6;

acq::PointRegion Synthetic(int n, uint64_t seed = 1) {
  SyntheticRegionOptions o;
  o.num_points = n;
  o.seed = seed;
  return MakeSyntheticRegion("t0", 3, 17, o);
}

struct Encoded {
  EncodedHeader header;
  std::vector<uint8_t> payload;
};

Encoded Encode(const acq::PointRegion& r, Codec codec, double res = 1e-3) {
  CodecOptions o;
  o.codec = codec;
  o.resolution_m = res;
  Encoded e;
  CodecScratch scratch;
  EncodeRegion(r, o, &e.header, &e.payload, &scratch);
  return e;
}

DecodeStatus Decode(const Encoded& e, acq::PointRegion* out) {
  CodecScratch scratch;
  return DecodeRegion(e.header, e.payload.data(), e.payload.size(), out, &scratch);
}

class CodecRoundTrip : public ::testing::TestWithParam<std::tuple<Codec, int, double>> {};

TEST_P(CodecRoundTrip, WithinHalfAStepAndColoursExact) {
  const auto [codec, n, res] = GetParam();
  const acq::PointRegion r = Synthetic(n);
  ASSERT_EQ(r.num_points(), n);
  const Encoded e = Encode(r, codec, res);
  EXPECT_EQ(e.header.num_points, static_cast<uint32_t>(n));
  acq::PointRegion out;
  ASSERT_EQ(Decode(e, &out), DecodeStatus::kOk);
  ASSERT_EQ(out.num_points(), n);
  const double tol = codec == Codec::kRaw ? 0.0 : res / 2 + kFloatSlack;
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    worst =
        std::max(worst, static_cast<double>((out.points[i] - r.points[i]).cwiseAbs().maxCoeff()));
    ASSERT_EQ(out.colors[i], r.colors[i]) << "point " << i;
  }
  EXPECT_LE(worst, tol);
  if (codec != Codec::kRaw && n > 100) {
    EXPECT_GT(worst, res / 4) << "quantisation should be visible";
  }
  EXPECT_EQ(out.box_min, r.box_min);
  EXPECT_EQ(out.box_max, r.box_max);
}

INSTANTIATE_TEST_SUITE_P(Codecs, CodecRoundTrip,
                         ::testing::Combine(::testing::Values(Codec::kRaw, Codec::kQuantZstd,
                                                              Codec::kQuantLz4, Codec::kQuantNone),
                                            ::testing::Values(0, 1, 1000, 60000),
                                            ::testing::Values(1e-3, 2.5e-4)));

TEST(RegionCodec, UnorderedPointsAndExtremeLevelsRoundTrip) {
  // Random order (large deltas, wrap-around mod 2^16) and points on the box corners.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-30.f, 35.f);
  acq::PointRegion r;
  r.source = "t1";
  for (int i = 0; i < 5000; ++i) {
    r.points.emplace_back(u(rng), u(rng) * 0.01f, u(rng));
    r.colors.push_back(
        {static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng())});
  }
  r.UpdateBox();
  r.points.push_back(r.box_min);
  r.points.push_back(r.box_max);
  r.colors.push_back({0, 0, 0});
  r.colors.push_back({255, 255, 255});
  const Encoded e = Encode(r, Codec::kQuantZstd, 1e-3);
  acq::PointRegion out;
  ASSERT_EQ(Decode(e, &out), DecodeStatus::kOk);
  for (size_t i = 0; i < r.points.size(); ++i) {
    ASSERT_LE((out.points[i] - r.points[i]).cwiseAbs().maxCoeff(), 0.5e-3 + 4e-6)
        << i;  // |x| up to 35 m
    ASSERT_EQ(out.colors[i], r.colors[i]);
  }
}

TEST(RegionCodec, OneMillimetreIsAtLeastFiveTimesSmallerThanRawFloats) {
  // Known data (seeded): a 250k-point scan region with 1 mm depth noise and colour noise ±3.
  const acq::PointRegion r = Synthetic(250000);
  const Encoded zstd = Encode(r, Codec::kQuantZstd);
  const Encoded lz4 = Encode(r, Codec::kQuantLz4);
  const double raw = 15.0 * r.num_points();
  EXPECT_GE(raw / zstd.payload.size(), 5.0) << zstd.payload.size() << " bytes";
  EXPECT_GE(raw / lz4.payload.size(), 2.0) << lz4.payload.size() << " bytes";
}

TEST(RegionCodec, EncodeRejectsBadRegionsWithMessages) {
  acq::PointRegion r = Synthetic(100);
  CodecOptions o;
  EncodedHeader h;
  std::vector<uint8_t> p;
  CodecScratch s;
  o.resolution_m = 0;
  EXPECT_NE(InputErrorMessage([&] { EncodeRegion(r, o, &h, &p, &s); }).find("resolution_m"),
            std::string::npos);
  o.resolution_m = 1e-3;
  acq::PointRegion big = r;
  big.points[0].x() += 100.f;  // box from before: point outside it
  EXPECT_NE(InputErrorMessage([&] { EncodeRegion(big, o, &h, &p, &s); }).find("outside the box"),
            std::string::npos);
  big.UpdateBox();  // 100 m box at 1 mm does not fit 16 bits
  EXPECT_NE(
      InputErrorMessage([&] { EncodeRegion(big, o, &h, &p, &s); }).find("does not fit 16-bit"),
      std::string::npos);
  acq::PointRegion mismatch = r;
  mismatch.colors.pop_back();
  EXPECT_NE(InputErrorMessage([&] { EncodeRegion(mismatch, o, &h, &p, &s); }).find("99 colours"),
            std::string::npos);
  EXPECT_NE(InputErrorMessage([] { ParseCodec("gzip"); }).find("'gzip'"), std::string::npos);
}

// Bad input: each malformation gives its own status.
class CodecBadInput : public ::testing::TestWithParam<Codec> {};

TEST_P(CodecBadInput, EachMalformationIsNamed) {
  const Codec codec = GetParam();
  const acq::PointRegion r = Synthetic(2000);
  const Encoded good = Encode(r, codec);
  acq::PointRegion out;
  ASSERT_EQ(Decode(good, &out), DecodeStatus::kOk);

  Encoded e = good;  // declared count does not match the payload
  e.header.num_points += 1;
  EXPECT_EQ(Decode(e, &out), DecodeStatus::kCountMismatch);
  e = good;  // consistent header (count and raw size) but the payload holds fewer points
  if (codec != Codec::kRaw) {
    e.header.num_points -= 10;
    e.header.raw_size -= 10 * kQuantBytesPerPoint;
    const DecodeStatus st = Decode(e, &out);
    if (codec == Codec::kQuantNone) {
      EXPECT_EQ(st, DecodeStatus::kOversized);
    } else if (codec == Codec::kQuantZstd) {
      EXPECT_EQ(st, DecodeStatus::kCountMismatch);  // the zstd frame states its content size
    } else {  // an lz4 block overflowing its destination cannot be told from a damaged one
      EXPECT_EQ(st, DecodeStatus::kTruncated);
    }
  }

  e = good;  // out-of-range quantisation
  if (codec != Codec::kRaw) {
    for (float bad : {0.f, -1e-3f, 1.f, NAN, 1e-7f}) {
      e.header.resolution_m = bad;
      EXPECT_EQ(Decode(e, &out), DecodeStatus::kBadQuantisation) << bad;
    }
    e = good;
    e.header.resolution_m = 1e-5f;  // a 1 m box is 1e5 levels: does not fit 16 bits
    e.header.box_max[0] = e.header.box_min[0] + 1.f;
    EXPECT_EQ(Decode(e, &out), DecodeStatus::kBadQuantisation);
    e = good;
    e.header.box_max[1] = e.header.box_min[1] - 1;
    EXPECT_EQ(Decode(e, &out), DecodeStatus::kBadQuantisation);
  }

  e = good;  // truncated
  e.payload.resize(e.payload.size() - 7);
  EXPECT_EQ(Decode(e, &out), DecodeStatus::kTruncated);
  e = good;  // oversized: trailing bytes
  e.payload.resize(e.payload.size() + (codec == Codec::kQuantLz4 ? 100000 : 7), 0xAB);
  EXPECT_EQ(Decode(e, &out), DecodeStatus::kOversized);
  e = good;  // too many points for any sample
  e.header.num_points = kMaxPoints + 1;
  EXPECT_EQ(Decode(e, &out), DecodeStatus::kOversized);
  e = good;
  e.header.codec = static_cast<Codec>(9);
  EXPECT_EQ(Decode(e, &out), DecodeStatus::kBadCodec);
}

INSTANTIATE_TEST_SUITE_P(Codecs, CodecBadInput,
                         ::testing::Values(Codec::kRaw, Codec::kQuantZstd, Codec::kQuantLz4,
                                           Codec::kQuantNone));

TEST(RegionCodec, ShrunkBoxGivesOutOfBox) {
  const acq::PointRegion r = Synthetic(2000);
  Encoded e = Encode(r, Codec::kQuantNone);
  e.header.box_max[2] = e.header.box_min[2] + 0.5f * (e.header.box_max[2] - e.header.box_min[2]);
  acq::PointRegion out;
  EXPECT_EQ(Decode(e, &out), DecodeStatus::kOutOfBox);
}

TEST(RegionCodec, CorruptZstdStreamIsRejected) {
  const acq::PointRegion r = Synthetic(2000);
  Encoded e = Encode(r, Codec::kQuantZstd);
  e.payload[0] ^= 0xFF;  // magic number
  acq::PointRegion out;
  EXPECT_EQ(Decode(e, &out), DecodeStatus::kBadCodec);
}

TEST(OptionsCheckTest, SyntheticRegionOptionsNameTheField) {
  using ::testing::HasSubstr;
  EXPECT_NO_THROW(SyntheticRegionOptions().Check());
  auto with = [](auto change) {
    SyntheticRegionOptions o;
    change(o);
    return InputErrorMessage([&] { o.Check(); });
  };
  EXPECT_THAT(with([](auto& o) { o.num_points = -1; }),
              HasSubstr("SyntheticRegionOptions.num_points = -1"));
  EXPECT_THAT(with([](auto& o) { o.distance_m = 0; }),
              HasSubstr("SyntheticRegionOptions.distance_m"));
  EXPECT_THAT(with([](auto& o) { o.focal_px = NAN; }),
              HasSubstr("SyntheticRegionOptions.focal_px"));
  EXPECT_THAT(with([](auto& o) { o.depth_noise_m = -1e-3; }),
              HasSubstr("SyntheticRegionOptions.depth_noise_m"));
  EXPECT_THAT(with([](auto& o) { o.color_noise = -2; }),
              HasSubstr("SyntheticRegionOptions.color_noise = -2"));
  SyntheticRegionOptions bad;
  bad.focal_px = 0;
  EXPECT_THAT(InputErrorMessage([&] { MakeSyntheticRegion("t0", 1, 0, bad); }),
              HasSubstr("SyntheticRegionOptions.focal_px = 0"));
}

}  // namespace
}  // namespace tp::transport
