// Procedural textures for the synthetic world: nothing is downloaded, everything is a function of
// surface coordinates (u, v) in metres and a seed, so renders are deterministic.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

namespace tp {

struct YamlNode;

enum class TextureType {
  kSolid,    // color
  kChecker,  // squares of side `scale` alternating color / color2
  kNoise,    // fractal value noise blending color and color2, feature size `scale`
  kWood,     // rings along u with noise, period `scale`
  kBrick,    // bricks `scale` wide, half as high, mortar color2
};

struct Texture {
  TextureType type = TextureType::kSolid;
  Eigen::Vector3f color{0.5f, 0.5f, 0.5f};   // RGB in [0, 1]
  Eigen::Vector3f color2{0.2f, 0.2f, 0.2f};  // RGB in [0, 1]
  float scale = 0.05f;                       // metres, the texture's feature size
  int octaves = 4;                           // noise octaves
  float contrast = 1.0f;  // 0 = flat colour, 1 = full blend between color and color2
  uint32_t seed = 1;

  // RGB in [0, 1] at surface coordinates (u, v) in metres.
  Eigen::Vector3f Evaluate(float u, float v) const;
};

// Parses {type, color, color2, scale, octaves, contrast, seed}; throws InputError naming the field.
Texture ParseTexture(const YamlNode& node);

// Deterministic hash-based value noise in [0, 1], smooth in (x, y).
float ValueNoise(float x, float y, uint32_t seed);
float FractalNoise(float x, float y, int octaves, uint32_t seed);

}  // namespace tp
