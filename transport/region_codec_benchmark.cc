// Google Benchmark of the region codec on synthetic scan regions at 1 mm (make bench picks it up);
// the peers (raw float, Draco) and the DDS numbers are in tp_bench_transport.
#include <benchmark/benchmark.h>

#include "transport/region_codec.h"
#include "transport/synthetic_regions.h"

namespace tp::transport {
namespace {

acq::PointRegion Region(int n) {
  SyntheticRegionOptions o;
  o.num_points = n;
  return MakeSyntheticRegion("t0", 1, 7, o);
}

void BM_Encode(benchmark::State& state, Codec codec) {
  const acq::PointRegion r = Region(static_cast<int>(state.range(0)));
  CodecOptions o;
  o.codec = codec;
  EncodedHeader h;
  std::vector<uint8_t> payload;
  CodecScratch scratch;
  for (auto _ : state) {
    EncodeRegion(r, o, &h, &payload, &scratch);
    benchmark::DoNotOptimize(payload.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
  state.counters["bytes_per_point"] = static_cast<double>(payload.size()) / state.range(0);
}

void BM_Decode(benchmark::State& state, Codec codec) {
  const acq::PointRegion r = Region(static_cast<int>(state.range(0)));
  CodecOptions o;
  o.codec = codec;
  EncodedHeader h;
  std::vector<uint8_t> payload;
  CodecScratch scratch;
  EncodeRegion(r, o, &h, &payload, &scratch);
  acq::PointRegion out;
  for (auto _ : state) {
    const DecodeStatus st = DecodeRegion(h, payload.data(), payload.size(), &out, &scratch);
    benchmark::DoNotOptimize(st);
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

BENCHMARK_CAPTURE(BM_Encode, zstd, Codec::kQuantZstd)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(60000)
    ->Arg(250000);
BENCHMARK_CAPTURE(BM_Decode, zstd, Codec::kQuantZstd)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(60000)
    ->Arg(250000);
BENCHMARK_CAPTURE(BM_Encode, lz4, Codec::kQuantLz4)->Arg(10000)->Arg(250000);
BENCHMARK_CAPTURE(BM_Decode, lz4, Codec::kQuantLz4)->Arg(10000)->Arg(250000);
BENCHMARK_CAPTURE(BM_Encode, raw, Codec::kRaw)->Arg(10000)->Arg(250000);
BENCHMARK_CAPTURE(BM_Decode, raw, Codec::kRaw)->Arg(10000)->Arg(250000);

}  // namespace
}  // namespace tp::transport

BENCHMARK_MAIN();
