// Direction sets for per-vertex Monte-Carlo integration over the hemisphere.
//
// A Hammersley point set of k points in [0,1)^2, shifted per vertex by a Cranley-Patterson
// rotation (a hash of the vertex, so neighbours do not share a pattern and a vertex that appears
// in several nodes gets the same directions everywhere), mapped to cosine-weighted directions
// (Malley's method). With cosine-weighted directions the AO estimator is the plain mean of the
// visibility, and the error falls close to k^-0.75 instead of iid k^-0.5 (BAKE-NOTES).
#pragma once

#include <array>
#include <cstdint>

#include "mesh/mesh.h"

namespace patina::bake::lighting {

// The i-th point of a k-point Hammersley set shifted by (shift_u, shift_v) modulo 1; i < k.
std::array<float, 2> hammersleyPoint(std::uint32_t i, std::uint32_t k, float shift_u, float shift_v);

// Cosine-weighted unit direction about +z for (u, v) in [0,1)^2: pdf = cos(theta)/pi, z >= 0.
Vec3f cosineHemisphereDirection(float u, float v);

// Uniform unit direction on the whole sphere for (u, v) in [0,1)^2: pdf = 1/(4 pi).
Vec3f uniformSphereDirection(float u, float v);

// Two unit tangents t, b with (t, b, n) right-handed and orthonormal; `n` must be unit length
// (Duff et al. 2017, "Building an orthonormal basis, revisited").
void orthonormalBasis(const Vec3f& n, Vec3f& t, Vec3f& b);

// A 64-bit hash of a vertex (its position and normal bits) and a seed: the Cranley-Patterson
// shift is derived from it. Equal inputs give equal shifts on every platform.
std::uint64_t vertexHash(const Vec3f& position, const Vec3f& normal, std::uint64_t seed);
// The same from a stable vertex id (e.g. the full-resolution vertex index).
std::uint64_t vertexIdHash(std::uint64_t id, std::uint64_t seed);
// Two shifts in [0,1) from a hash.
std::array<float, 2> shiftsFromHash(std::uint64_t hash);

}  // namespace patina::bake::lighting
