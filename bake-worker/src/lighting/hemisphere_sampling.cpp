#include "lighting/hemisphere_sampling.h"

#include <cmath>
#include <cstring>
#include <numbers>

namespace patina::bake::lighting {
namespace {

float radicalInverse2(std::uint32_t bits) {
  bits = (bits << 16u) | (bits >> 16u);
  bits = ((bits & 0x55555555u) << 1u) | ((bits & 0xAAAAAAAAu) >> 1u);
  bits = ((bits & 0x33333333u) << 2u) | ((bits & 0xCCCCCCCCu) >> 2u);
  bits = ((bits & 0x0F0F0F0Fu) << 4u) | ((bits & 0xF0F0F0F0u) >> 4u);
  bits = ((bits & 0x00FF00FFu) << 8u) | ((bits & 0xFF00FF00u) >> 8u);
  return float(double(bits) * 2.3283064365386963e-10);  // / 2^32
}

float wrap01(float x) {
  x -= std::floor(x);
  return x >= 1.0f ? 0.0f : x;  // floor rounding can leave exactly 1
}

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace

std::array<float, 2> hammersleyPoint(std::uint32_t i, std::uint32_t k, float shift_u, float shift_v) {
  const float u = (float(i) + 0.5f) / float(k);
  return {wrap01(u + shift_u), wrap01(radicalInverse2(i) + shift_v)};
}

Vec3f cosineHemisphereDirection(float u, float v) {
  const float r = std::sqrt(v);
  const float phi = 2.0f * std::numbers::pi_v<float> * u;
  const float z = std::sqrt(std::max(0.0f, 1.0f - v));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

Vec3f uniformSphereDirection(float u, float v) {
  const float z = 1.0f - 2.0f * v;
  const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
  const float phi = 2.0f * std::numbers::pi_v<float> * u;
  return {r * std::cos(phi), r * std::sin(phi), z};
}

void orthonormalBasis(const Vec3f& n, Vec3f& t, Vec3f& b) {
  const float sign = std::copysign(1.0f, n[2]);
  const float a = -1.0f / (sign + n[2]);
  const float c = n[0] * n[1] * a;
  t = {1.0f + sign * n[0] * n[0] * a, sign * c, -sign * n[0]};
  b = {c, sign + n[1] * n[1] * a, -n[1]};
}

std::uint64_t vertexHash(const Vec3f& position, const Vec3f& normal, std::uint64_t seed) {
  std::uint64_t h = splitmix64(seed);
  for (const float f : {position[0], position[1], position[2], normal[0], normal[1], normal[2]}) {
    std::uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    h = splitmix64(h ^ bits);
  }
  return h;
}

std::uint64_t vertexIdHash(std::uint64_t id, std::uint64_t seed) {
  return splitmix64(splitmix64(seed) ^ splitmix64(id + 0x632BE59BD9B4E019ull));
}

std::array<float, 2> shiftsFromHash(std::uint64_t hash) {
  const auto hi = std::uint32_t(hash >> 40);  // 24 bits each: exact in float
  const auto lo = std::uint32_t(hash & 0xFFFFFFu);
  return {float(hi) / 16777216.0f, float(lo) / 16777216.0f};
}

}  // namespace patina::bake::lighting
