#include "datasets/synthetic/texture.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"
#include "core/yaml.h"

namespace tp {
namespace {

uint32_t Hash(int32_t x, int32_t y, uint32_t seed) {
  uint32_t h = seed * 0x9E3779B9u ^ static_cast<uint32_t>(x) * 0x85EBCA6Bu ^
               static_cast<uint32_t>(y) * 0xC2B2AE35u;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return h;
}

float Lattice(int32_t x, int32_t y, uint32_t seed) {
  return static_cast<float>(Hash(x, y, seed) & 0xFFFFFFu) / static_cast<float>(0xFFFFFF);
}

float Smooth(float t) { return t * t * t * (t * (t * 6 - 15) + 10); }

Eigen::Vector3f Mix(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float t) {
  return a + (b - a) * t;
}

}  // namespace

float ValueNoise(float x, float y, uint32_t seed) {
  const float fx = std::floor(x), fy = std::floor(y);
  const int32_t ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy);
  const float tx = Smooth(x - fx), ty = Smooth(y - fy);
  const float a = Lattice(ix, iy, seed), b = Lattice(ix + 1, iy, seed);
  const float c = Lattice(ix, iy + 1, seed), d = Lattice(ix + 1, iy + 1, seed);
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

float FractalNoise(float x, float y, int octaves, uint32_t seed) {
  float sum = 0, amplitude = 0.5f, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amplitude * ValueNoise(x, y, seed + 1013u * static_cast<uint32_t>(o));
    norm += amplitude;
    x = x * 2.03f + 17.1f;
    y = y * 2.03f - 9.7f;
    amplitude *= 0.5f;
  }
  return sum / norm;
}

Eigen::Vector3f Texture::Evaluate(float u, float v) const {
  const float su = u / scale, sv = v / scale;
  switch (type) {
    case TextureType::kSolid:
      return color;
    case TextureType::kChecker: {
      const bool odd =
          ((static_cast<int64_t>(std::floor(su)) + static_cast<int64_t>(std::floor(sv))) & 1) != 0;
      return odd ? Mix(color, color2, contrast) : color;
    }
    case TextureType::kNoise: {
      float n = FractalNoise(su, sv, octaves, seed);
      n = std::clamp((n - 0.5f) * 2.2f + 0.5f, 0.0f, 1.0f);  // stretch to use the full range
      return Mix(color, color2, n * contrast);
    }
    case TextureType::kWood: {
      const float n = FractalNoise(su * 0.3f, sv * 4.0f, octaves, seed);
      const float ring = 0.5f + 0.5f * std::sin(6.2831853f * (su + 3.0f * n));
      return Mix(color, color2, ring * contrast);
    }
    case TextureType::kBrick: {
      const float row = std::floor(sv * 2.0f);
      const float shifted = su + 0.5f * std::fmod(std::fabs(row), 2.0f);
      const float fu = shifted - std::floor(shifted), fv = sv * 2.0f - row;
      const bool mortar = fu < 0.06f || fv < 0.12f;
      const float n = FractalNoise(su * 3.0f, sv * 3.0f, 2, seed + static_cast<uint32_t>(row));
      return mortar ? color2 : Mix(color, color * 0.6f, n * contrast);
    }
  }
  return color;
}

Texture ParseTexture(const YamlNode& node) {
  Texture t;
  if (node.node.empty() || node.node.isNone()) return t;
  const std::string type = node.GetString("type", "solid");
  if (type == "solid")
    t.type = TextureType::kSolid;
  else if (type == "checker")
    t.type = TextureType::kChecker;
  else if (type == "noise")
    t.type = TextureType::kNoise;
  else if (type == "wood")
    t.type = TextureType::kWood;
  else if (type == "brick")
    t.type = TextureType::kBrick;
  else
    TP_THROW(node["type"].Location()
             << ": unknown texture type '" << type << "' (solid, checker, noise, wood, brick)");
  auto color = [&](const char* key, Eigen::Vector3f* out) {
    if (!node.Has(key)) return;
    const Eigen::MatrixXd c = node[key].AsMatrix(1, 3);
    for (int i = 0; i < 3; ++i) {
      TP_THROW_UNLESS(c(0, i) >= 0 && c(0, i) <= 1, node[key].Location()
                                                        << ": colour components must be in [0, 1]");
      (*out)[i] = static_cast<float>(c(0, i));
    }
  };
  color("color", &t.color);
  color("color2", &t.color2);
  t.scale = static_cast<float>(node.GetDouble("scale", t.scale));
  TP_THROW_UNLESS(t.scale > 0, node["scale"].Location() << ": must be positive, got " << t.scale);
  t.octaves = node.GetInt("octaves", t.octaves);
  TP_THROW_UNLESS(t.octaves >= 1 && t.octaves <= 12, node["octaves"].Location()
                                                         << ": must be in 1..12");
  t.contrast = static_cast<float>(node.GetDouble("contrast", t.contrast));
  t.seed = static_cast<uint32_t>(node.GetInt("seed", static_cast<int>(t.seed)));
  return t;
}

}  // namespace tp
